"""Forward kinematics: joint positions from local rotations, for evaluation and plots.

A joint's world rotation is its parent's world rotation times its local rotation; its position
is the parent's position plus the parent's world rotation applied to the joint's rest offset.
End sites (head top, middle finger tips) are positioned the same way from their joint.
"""

from __future__ import annotations

import numpy as np

from gesticulate_trainer import rotations, skeleton
from gesticulate_trainer.bvh import Bvh

# Points returned by `model_points_cm`: the 13 skeleton joints, then the three end sites.
MODEL_POINT_NAMES: tuple[str, ...] = (
    *(j.name for j in skeleton.SKELETON),
    "HeadTop",
    "LeftHandTip",
    "RightHandTip",
)
HEAD_TOP = MODEL_POINT_NAMES.index("HeadTop")
LEFT_HAND_TIP = MODEL_POINT_NAMES.index("LeftHandTip")
RIGHT_HAND_TIP = MODEL_POINT_NAMES.index("RightHandTip")


def forward_kinematics(
    parents: np.ndarray,
    offsets_cm: np.ndarray,
    local_matrices: np.ndarray,
    root_position_cm: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World positions (frames, J, 3) and rotations (frames, J, 3, 3).

    `parents[j] < j` for every non-root joint; `local_matrices` is (frames, J, 3, 3); the root
    sits at `root_position_cm` (frames, 3), or at its rest offset when None.
    """
    frames, count = local_matrices.shape[:2]
    pos = np.zeros((frames, count, 3))
    world = np.zeros((frames, count, 3, 3))
    for j in range(count):
        p = parents[j]
        if p < 0:
            world[:, j] = local_matrices[:, j]
            pos[:, j] = offsets_cm[j] if root_position_cm is None else root_position_cm
        else:
            world[:, j] = world[:, p] @ local_matrices[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ offsets_cm[j]
    return pos, world


def model_points_cm(rotvecs: np.ndarray) -> np.ndarray:
    """Positions (frames, 16, 3) of MODEL_POINT_NAMES for (frames, 12, 3) or (frames, 36) motion.

    The root (Hips) stays at its rest position with no rotation.
    """
    rotvecs = np.asarray(rotvecs, dtype=np.float64).reshape(len(rotvecs), skeleton.JOINT_COUNT, 3)
    local = np.tile(np.eye(3), (len(rotvecs), len(skeleton.SKELETON), 1, 1))
    local[:, 1:] = rotations.rotvec_to_matrix(rotvecs)
    pos, world = forward_kinematics(skeleton.parents(), skeleton.offsets_cm(), local)
    ends = []
    for name in ("Head", "LeftHand", "RightHand"):
        i = skeleton.SKELETON_INDEX[name]
        end = np.asarray(skeleton.SKELETON[i].end_cm)
        ends.append(pos[:, i] + world[:, i] @ end)
    return np.concatenate([pos, np.stack(ends, axis=1)], axis=1)


def model_bones() -> list[tuple[int, int]]:
    """(parent, child) point pairs of `model_points_cm`, for drawing stick figures."""
    bones = [(j.parent, i) for i, j in enumerate(skeleton.SKELETON) if j.parent >= 0]
    bones += [
        (skeleton.SKELETON_INDEX["Head"], HEAD_TOP),
        (skeleton.SKELETON_INDEX["LeftHand"], LEFT_HAND_TIP),
        (skeleton.SKELETON_INDEX["RightHand"], RIGHT_HAND_TIP),
    ]
    return bones


def bvh_points_cm(bvh: Bvh) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Positions (frames, points, 3) of every joint and end site of a BVH, with its bones."""
    parents = np.array([j.parent for j in bvh.joints])
    offsets = np.array([j.offset_cm for j in bvh.joints])
    pos, world = forward_kinematics(parents, offsets, bvh.local_matrices(), bvh.root_positions_cm())
    bones = [(int(p), i) for i, p in enumerate(parents) if p >= 0]
    ends = []
    for i, joint in enumerate(bvh.joints):
        for end in joint.end_offsets_cm:
            bones.append((i, len(bvh.joints) + len(ends)))
            ends.append(pos[:, i] + world[:, i] @ end)
    if ends:
        pos = np.concatenate([pos, np.stack(ends, axis=1)], axis=1)
    return pos, bones
