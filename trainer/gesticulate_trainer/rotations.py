"""Rotation maths on numpy arrays: Euler angles, matrices, quaternions and rotation vectors.

Conventions (the same as the Rust side and as BVH):
- Rotation matrices act on column vectors: a child's offset `v` in its parent's frame is
  `R @ v`.
- Euler angles come in degrees with a channel order such as "ZXY", read as BVH reads its
  channels: intrinsic rotations applied left to right, so "ZXY" means `Rz(a) @ Rx(b) @ Ry(c)`
  (scipy spells this `Rotation.from_euler("ZXY", ...)`, upper case for intrinsic).
- Quaternions are (w, x, y, z), unit length.
- Rotation vectors are axis * angle in radians, angle in [0, pi].

Every function takes arrays with any leading shape (`(..., 3)`, `(..., 4)`, `(..., 3, 3)`), so a
whole motion converts in one call. Motion is blended in quaternion space (`slerp`), never as
Euler angles (docs/DESIGN.md 4).
"""

from __future__ import annotations

import numpy as np

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_SMALL_ANGLE = 1e-8


def _check_order(order: str) -> tuple[int, int, int]:
    order = order.upper()
    if len(order) != 3 or sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"Euler order must be a permutation of XYZ, got {order!r}")
    return _AXIS_INDEX[order[0]], _AXIS_INDEX[order[1]], _AXIS_INDEX[order[2]]


def axis_matrix(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    """Elementary rotation matrices (..., 3, 3) about axis 0 (X), 1 (Y) or 2 (Z)."""
    angle_rad = np.asarray(angle_rad, dtype=np.float64)
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros((*angle_rad.shape, 3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def euler_to_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Matrices (..., 3, 3) of intrinsic Euler angles (..., 3) in degrees, channel order `order`."""
    axes = _check_order(order)
    rad = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    out = axis_matrix(axes[0], rad[..., 0])
    out = out @ axis_matrix(axes[1], rad[..., 1])
    return out @ axis_matrix(axes[2], rad[..., 2])


def matrix_to_euler(matrix: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (..., 3) in degrees of matrices (..., 3, 3); inverse of
    `euler_to_matrix`, with the middle angle in [-90, 90] degrees.

    For `R = Ra(a) Rb(b) Rc(c)` with distinct axes i, j, k, `sin(b) = s * R[i, k]` where s is +1
    for a cyclic order (XYZ, YZX, ZXY) and -1 otherwise; a and c follow from the row and column
    through that element. At gimbal lock (|b| = 90 degrees) c is set to 0.
    """
    i, j, k = _check_order(order)
    m = np.asarray(matrix, dtype=np.float64)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    sin_b = np.clip(sign * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sin_b)
    a = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    c = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    locked = np.abs(sin_b) > 1.0 - 1e-9
    if np.any(locked):
        # Only a +- c is defined; put it all in a (read from the leading 2x2 of Ra).
        a_locked = np.arctan2(sign * m[..., k, j], m[..., j, j])
        a = np.where(locked, a_locked, a)
        c = np.where(locked, 0.0, c)
    return np.rad2deg(np.stack([a, b, c], axis=-1))


def quat_multiply(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Hamilton product q1 * q2 (apply q2 first, then q1)."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(q1, dtype=np.float64), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(q2, dtype=np.float64), -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(matrix: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4), w >= 0, of rotation matrices (..., 3, 3).

    Uses the largest of the four "diagonal" candidates (Shepperd's method), which stays accurate
    for every angle including 180 degrees.
    """
    m = np.asarray(matrix, dtype=np.float64)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    best = np.argmax(cand, axis=-1)
    q = np.empty((*m.shape[:-2], 4))
    # Case w largest.
    s = np.sqrt(np.maximum(1.0 + tr, 1e-30)) * 2.0
    qw = np.stack(
        [
            0.25 * s,
            (m[..., 2, 1] - m[..., 1, 2]) / s,
            (m[..., 0, 2] - m[..., 2, 0]) / s,
            (m[..., 1, 0] - m[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    q[...] = qw
    for axis in range(3):
        i, j, k = axis, (axis + 1) % 3, (axis + 2) % 3
        s = np.sqrt(np.maximum(1.0 + m[..., i, i] - m[..., j, j] - m[..., k, k], 1e-30)) * 2.0
        comp = np.empty((*m.shape[:-2], 4))
        comp[..., 0] = (m[..., k, j] - m[..., j, k]) / s
        comp[..., 1 + i] = 0.25 * s
        comp[..., 1 + j] = (m[..., j, i] + m[..., i, j]) / s
        comp[..., 1 + k] = (m[..., k, i] + m[..., i, k]) / s
        q = np.where((best == axis + 1)[..., None], comp, q)
    q = np.where(q[..., :1] < 0.0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (..., 3)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half) / angle, with its Taylor expansion near zero.
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    scale = np.where(small, 0.5 - angle * angle / 48.0, np.sin(half) / safe)
    return np.concatenate([np.cos(half), v * scale], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3), angle in [0, pi], of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., :1] < 0.0, -q, q)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    xyz = q[..., 1:]
    sin_half = np.linalg.norm(xyz, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., :1])
    small = sin_half < _SMALL_ANGLE
    scale = np.where(small, 2.0, angle / np.where(small, 1.0, sin_half))
    return xyz * scale


def rotvec_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) of rotation vectors (..., 3)."""
    return quat_to_matrix(rotvec_to_quat(rotvec))


def matrix_to_rotvec(matrix: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of matrices (..., 3, 3)."""
    return quat_to_rotvec(matrix_to_quat(matrix))


def euler_to_rotvec(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Rotation vectors (..., 3) of intrinsic Euler angles in degrees."""
    return matrix_to_rotvec(euler_to_matrix(angles_deg, order))


def rotvec_to_euler(rotvec: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (..., 3) in degrees of rotation vectors."""
    return matrix_to_euler(rotvec_to_matrix(rotvec), order)


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions, along the shorter arc.

    `t` broadcasts against the leading shape of the quaternions (a trailing axis is added).
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(near, t, np.sin(t * theta) / safe)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def geodesic_angle_rad(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Angle (...) in radians of the rotation between two quaternion arrays."""
    dot = np.abs(np.sum(np.asarray(q0) * np.asarray(q1), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
