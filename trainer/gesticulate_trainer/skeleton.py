"""The model's skeleton: 12 upper-body joints of the Takeuchi et al. 2017 gesture corpus.

The facts (names, parents, rest offsets in centimetres, ZXY Euler channels) are copied from the
corpus' BVH hierarchy and agree with the Rust side (`crates/gesture-model/src/skeleton.rs`). In
the rest pose every joint rotation is the identity: the figure stands upright along +Y with the
arms stretched sideways (a T-pose); the left arm extends along -X, the right arm along +X.

The figure faces -Z: in the full corpus hierarchy the toes (LeftToeBase, offset z = -8.7 cm)
and the thumbs point along -Z, and only a figure facing -Z has its left arm at -X in BVH's
right-handed frame. "Forward" matters to the synthetic gesture generator (hands move to -Z) and
to retargeting. The hands end at the tip of the middle finger (the BVH "End Site" of the finger
chain, summed into one offset), the head at the top of the head.

Motion is 36 numbers a frame: for each joint of `MODEL_JOINTS` in order, the rotation vector
(axis * angle, radians) of its local rotation relative to the rest pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FPS = 20
FRAME_TIME_S = 1.0 / FPS

MODEL_JOINTS: tuple[str, ...] = (
    "Spine",
    "Spine1",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
)
JOINT_COUNT = len(MODEL_JOINTS)
POSE_DIM = 3 * JOINT_COUNT

# The rotation channel order of every joint in the Takeuchi corpus.
TAKEUCHI_ROTATION_ORDER = "ZXY"

# Unit vectors of the figure's own directions in the BVH frame (see the module docstring).
FORWARD = (0.0, 0.0, -1.0)
UP = (0.0, 1.0, 0.0)
LEFT = (-1.0, 0.0, 0.0)


@dataclass(frozen=True)
class SkeletonJoint:
    """A joint: name, parent index (-1 for the root), rest offset and optional end offset (cm)."""

    name: str
    parent: int
    offset_cm: tuple[float, float, float]
    end_cm: tuple[float, float, float] | None = None


# Root first, then the model joints in model order (model joint j is SKELETON[j + 1]).
SKELETON: tuple[SkeletonJoint, ...] = (
    SkeletonJoint("Hips", -1, (0.0, 60.0, 0.0)),
    SkeletonJoint("Spine", 0, (0.0, 4.744019, 0.0)),
    SkeletonJoint("Spine1", 1, (0.0, 11.747704, 0.0)),
    SkeletonJoint("Neck", 2, (0.0, 11.699501, -1.06359)),
    SkeletonJoint("Head", 3, (0.0, 8.099556, 1.15708), end_cm=(0.0, 7.463501, 0.0)),
    SkeletonJoint("LeftShoulder", 2, (-2.32396, 10.457596, 0.333555)),
    SkeletonJoint("LeftArm", 5, (-7.10262, 0.0, 0.0)),
    SkeletonJoint("LeftForeArm", 6, (-15.3019, 0.0, 0.0)),
    # End: LeftHandMiddle1 + Middle2 + Middle3 + its End Site.
    SkeletonJoint("LeftHand", 7, (-17.165703, 0.0, 0.0), end_cm=(-13.936119, 0.0, -0.671109)),
    SkeletonJoint("RightShoulder", 2, (2.286459, 10.457596, 0.333558)),
    SkeletonJoint("RightArm", 9, (7.102619, 0.0, 0.0)),
    SkeletonJoint("RightForeArm", 10, (15.301899, 0.0, 0.0)),
    SkeletonJoint("RightHand", 11, (17.165699, 0.0, 0.0), end_cm=(13.93615, 0.0, -0.671109)),
)

ROOT_NAME = SKELETON[0].name
SKELETON_INDEX: dict[str, int] = {j.name: i for i, j in enumerate(SKELETON)}

assert tuple(j.name for j in SKELETON[1:]) == MODEL_JOINTS


def model_joint_index(name: str) -> int:
    """Index of a model joint in the 36-D pose vector (joint j occupies dims 3j..3j+2)."""
    return MODEL_JOINTS.index(name)


def parents() -> np.ndarray:
    """Parent index of every SKELETON joint (-1 for the root)."""
    return np.array([j.parent for j in SKELETON], dtype=np.int64)


def offsets_cm() -> np.ndarray:
    """Rest offsets (13, 3) of the SKELETON joints, in centimetres."""
    return np.array([j.offset_cm for j in SKELETON], dtype=np.float64)


def rest_positions_cm() -> np.ndarray:
    """Rest-pose world positions (13, 3) of the SKELETON joints, in centimetres."""
    out = np.zeros((len(SKELETON), 3))
    for i, joint in enumerate(SKELETON):
        out[i] = np.asarray(joint.offset_cm) + (out[joint.parent] if joint.parent >= 0 else 0.0)
    return out
