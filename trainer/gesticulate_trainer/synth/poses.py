"""Anatomical pose parameters (degrees) and their conversion to the model's rotation vectors.

The generator plans motion in a small space of named, anatomically meaningful angles (arm raise
and direction, humeral twist, elbow flexion, nods, torso lean) because gesture rules are easy to
state there. Every frame's parameters are turned into joint rotations here; from then on the
motion is rotations only (docs/DESIGN.md 4). Interpolating these parameters is not interpolating BVH
Euler channels: each parameter is one anatomical degree of freedom with a smooth map to rotation.

Directions follow the skeleton: the figure faces -Z, up is +Y, its left is -X. Arm poses are
written for the left arm; the right arm uses the mirror image (reflection x -> -x), which maps a
rotation vector (x, y, z) to (x, -y, -z).
"""

from __future__ import annotations

import numpy as np

from gesticulate_trainer import rotations, skeleton

TORSO_PARAMS = ("spine_lean", "spine_twist", "spine_side")
HEAD_PARAMS = ("head_pitch", "head_yaw", "head_roll")
ARM_PARAMS = ("raise", "front", "twist", "elbow", "pronation", "wrist", "shrug")
PARAM_NAMES: tuple[str, ...] = (
    *TORSO_PARAMS,
    *HEAD_PARAMS,
    *(f"L_{p}" for p in ARM_PARAMS),
    *(f"R_{p}" for p in ARM_PARAMS),
)
PARAM_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}
PARAM_COUNT = len(PARAM_NAMES)

# Arms hanging relaxed at the sides, elbows slightly bent: the pose of silence.
REST_ARM = {"raise": 8.0, "front": 12.0, "twist": 15.0, "elbow": 14.0, "wrist": 4.0}

_J = skeleton.model_joint_index


def params(**values: float) -> np.ndarray:
    """A parameter vector from keyword values (`L_elbow=80`), zero elsewhere."""
    out = np.zeros(PARAM_COUNT)
    for name, value in values.items():
        out[PARAM_INDEX[name]] = value
    return out


def arm_params(side: str, **values: float) -> np.ndarray:
    """A parameter vector setting one arm ("L" or "R") from ARM_PARAMS keywords."""
    return params(**{f"{side}_{k}": v for k, v in values.items()})


def rest_params() -> np.ndarray:
    """The rest pose: torso and head upright, both arms relaxed at the sides."""
    return arm_params("L", **REST_ARM) + arm_params("R", **REST_ARM)


def _rotvec_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest rotation vectors (..., 3) turning unit vector a into unit vectors b (..., 3)."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=-1, keepdims=True)
    cos = np.sum(a * b, axis=-1, keepdims=True)
    angle = np.arctan2(sin, cos)
    return axis / np.maximum(sin, 1e-12) * angle


def _compose(*rotvecs: np.ndarray) -> np.ndarray:
    q = rotations.rotvec_to_quat(rotvecs[0])
    for v in rotvecs[1:]:
        q = rotations.quat_multiply(q, rotations.rotvec_to_quat(v))
    return rotations.quat_to_rotvec(q)


def _axis(axis: int, angle_deg: np.ndarray) -> np.ndarray:
    out = np.zeros((*np.shape(angle_deg), 3))
    out[..., axis] = np.deg2rad(angle_deg)
    return out


def _left_arm(p: np.ndarray) -> dict[str, np.ndarray]:
    """Local rotation vectors of the left arm chain from (..., 7) ARM_PARAMS values."""
    raise_deg, front, twist, elbow, pronation, wrist, shrug = np.moveaxis(p, -1, 0)
    r, f = np.deg2rad(raise_deg), np.deg2rad(front)
    # Upper-arm direction: `raise` from hanging (0) to horizontal (90); `front` turns it from
    # sideways (0) to forward (90, towards -Z).
    direction = np.stack([-np.sin(r) * np.cos(f), -np.cos(r), -np.sin(r) * np.sin(f)], axis=-1)
    rest_dir = np.broadcast_to(np.array(skeleton.LEFT), direction.shape)
    swing = _rotvec_between(rest_dir, direction)
    # Internal (medial) humeral rotation is a turn about the bone's own axis, local -X.
    arm = _compose(swing, _axis(0, -twist))
    # The elbow hinge is the upper arm's local Y; flexion brings the forearm forward (-Z when
    # hanging). Pronation turns the forearm about its axis.
    forearm = _compose(_axis(1, -elbow), _axis(0, -pronation))
    hand = _axis(1, -wrist)
    shoulder = _axis(2, -shrug)  # lifts the clavicle
    return {"Shoulder": shoulder, "Arm": arm, "ForeArm": forearm, "Hand": hand}


def _mirror(rotvec: np.ndarray) -> np.ndarray:
    return rotvec * np.array([1.0, -1.0, -1.0])


def params_to_rotvecs(p: np.ndarray) -> np.ndarray:
    """Model motion (frames, 12, 3) from parameter frames (frames, PARAM_COUNT)."""
    p = np.atleast_2d(np.asarray(p, dtype=np.float64))
    out = np.zeros((len(p), skeleton.JOINT_COUNT, 3))
    col = PARAM_INDEX
    lean, twist, side = p[:, col["spine_lean"]], p[:, col["spine_twist"]], p[:, col["spine_side"]]
    # Forward lean turns +Y towards -Z: a negative turn about X. Twist towards the figure's
    # left (-X) is positive about Y; side bend to the left is positive about Z.
    torso = np.stack([-np.deg2rad(lean), np.deg2rad(twist), np.deg2rad(side)], axis=-1)
    out[:, _J("Spine")] = 0.4 * torso
    out[:, _J("Spine1")] = 0.6 * torso
    pitch, yaw, roll = p[:, col["head_pitch"]], p[:, col["head_yaw"]], p[:, col["head_roll"]]
    # A nod (positive pitch) tips the face down.
    head = np.stack([-np.deg2rad(pitch), np.deg2rad(yaw), np.deg2rad(roll)], axis=-1)
    out[:, _J("Neck")] = 0.4 * head
    out[:, _J("Head")] = 0.6 * head
    for side_name, prefix, mirror in (("Left", "L", False), ("Right", "R", True)):
        arm = p[:, [col[f"{prefix}_{k}"] for k in ARM_PARAMS]]
        for part, rotvec in _left_arm(arm).items():
            out[:, _J(f"{side_name}{part}")] = _mirror(rotvec) if mirror else rotvec
    return out
