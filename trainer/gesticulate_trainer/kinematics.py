"""Forward kinematics: joint positions from local rotations, for evaluation, plots and losses.

A joint's world rotation is its parent's world rotation times its local rotation; its position
is the parent's position plus the parent's world rotation applied to the joint's rest offset.
End sites (head top, middle finger tips) are positioned the same way from their joint.

The model skeleton's points are computed in torch (`model_points_torch`), so a training loss can
take gradients through them; `model_points_cm` runs the same code in float64 for numpy callers.
"""

from __future__ import annotations

import numpy as np
import torch

from gesticulate_trainer import skeleton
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


def rotvec_to_matrix_torch(rotvec: torch.Tensor) -> torch.Tensor:
    """Matrices (..., 3, 3) of rotation vectors (..., 3) by Rodrigues' formula, with Taylor
    expansions near zero so that gradients stay finite at the rest pose."""
    angle_sq = (rotvec * rotvec).sum(dim=-1, keepdim=True)[..., None]
    small = angle_sq < 1e-8
    safe_sq = torch.where(small, torch.ones_like(angle_sq), angle_sq)
    angle = safe_sq.sqrt()
    sin_over = torch.where(small, 1.0 - angle_sq / 6.0, torch.sin(angle) / angle)
    cos_term = torch.where(small, 0.5 - angle_sq / 24.0, (1.0 - torch.cos(angle)) / safe_sq)
    x, y, z = rotvec.unbind(dim=-1)
    zero = torch.zeros_like(x)
    skew = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=-1)
    skew = skew.reshape(*rotvec.shape[:-1], 3, 3)
    eye = torch.eye(3, dtype=rotvec.dtype, device=rotvec.device)
    return eye + sin_over * skew + cos_term * (skew @ skew)


def model_points_torch(rotvecs: torch.Tensor) -> torch.Tensor:
    """Positions (..., 16, 3) in cm of MODEL_POINT_NAMES for (..., 12, 3) or (..., 36) motion
    (rotation vectors of the model joints); differentiable. The root (Hips) stays at its rest
    position with no rotation."""
    lead = rotvecs.shape[:-2] if rotvecs.shape[-1] == 3 else rotvecs.shape[:-1]
    local = rotvec_to_matrix_torch(rotvecs.reshape(*lead, skeleton.JOINT_COUNT, 3))
    offsets = torch.as_tensor(skeleton.offsets_cm(), dtype=rotvecs.dtype, device=rotvecs.device)
    pos: list[torch.Tensor] = [offsets[0].expand(*lead, 3)]
    world: list[torch.Tensor] = [torch.eye(3, dtype=rotvecs.dtype, device=rotvecs.device)]
    for j, joint in enumerate(skeleton.SKELETON[1:], start=1):
        parent_world = world[joint.parent]
        pos.append(pos[joint.parent] + (parent_world @ offsets[j, :, None])[..., 0])
        world.append(parent_world @ local[..., j - 1, :, :])
    for name in ("Head", "LeftHand", "RightHand"):
        i = skeleton.SKELETON_INDEX[name]
        end = torch.as_tensor(
            skeleton.SKELETON[i].end_cm, dtype=rotvecs.dtype, device=rotvecs.device
        )
        pos.append(pos[i] + (world[i] @ end[:, None])[..., 0])
    return torch.stack(pos, dim=-2)


def model_points_cm(rotvecs: np.ndarray) -> np.ndarray:
    """Positions (frames, 16, 3) of MODEL_POINT_NAMES for (frames, 12, 3) or (frames, 36) motion
    (`model_points_torch` in float64). The root (Hips) stays at its rest position."""
    v = np.asarray(rotvecs, dtype=np.float64).reshape(len(rotvecs), skeleton.JOINT_COUNT, 3)
    with torch.no_grad():
        return model_points_torch(torch.from_numpy(v)).numpy()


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
