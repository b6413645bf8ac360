"""Resampling motion to the model's 20 fps by interpolating rotations in time.

Output frame k sits at exactly k / 20 s. Each joint's rotation there is the slerp between the two
source frames around that instant (weights by the time distance), so no output frame is shifted
in time. The authors' code instead dropped every 6th frame of 24 fps data, which keeps frames
that sit up to 42 ms away from the 20 fps grid the audio features use: a saw-tooth timing
jitter between motion and audio. Frame times are never rounded to source frames here.
"""

from __future__ import annotations

import numpy as np

from gesticulate_trainer import rotations, skeleton


def output_frame_count(src_frames: int, src_fps: float, dst_fps: float) -> int:
    """Frames at `dst_fps` within the source's span, 0 to (src_frames - 1) / src_fps seconds."""
    if src_frames <= 0:
        return 0
    span_s = (src_frames - 1) / src_fps
    # The small tolerance keeps a grid point that falls on the last source frame.
    return int(np.floor(span_s * dst_fps + 1e-6)) + 1


def source_positions(src_frames: int, src_fps: float, dst_fps: float) -> np.ndarray:
    """Fractional source-frame positions of the output frames (output k at k / dst_fps s)."""
    count = output_frame_count(src_frames, src_fps, dst_fps)
    pos = np.arange(count) * (src_fps / dst_fps)
    return np.clip(pos, 0.0, src_frames - 1)


def resample_quats(quats: np.ndarray, src_fps: float, dst_fps: float = skeleton.FPS) -> np.ndarray:
    """Resamples (frames, ..., 4) unit quaternions by slerp between neighbouring frames."""
    pos = source_positions(len(quats), src_fps, dst_fps)
    lo = np.minimum(np.floor(pos).astype(np.int64), max(len(quats) - 2, 0))
    hi = np.minimum(lo + 1, len(quats) - 1)
    frac = pos - lo
    frac = frac.reshape(-1, *([1] * (quats.ndim - 2)))
    return rotations.slerp(quats[lo], quats[hi], np.broadcast_to(frac, quats[lo].shape[:-1]))


def resample_rotvecs(
    rotvecs: np.ndarray, src_fps: float, dst_fps: float = skeleton.FPS
) -> np.ndarray:
    """Resamples (frames, ..., 3) rotation vectors; interpolation happens on quaternions."""
    if len(rotvecs) == 0:
        return np.asarray(rotvecs, dtype=np.float64).copy()
    quats = rotations.rotvec_to_quat(rotvecs)
    return rotations.quat_to_rotvec(resample_quats(quats, src_fps, dst_fps))


def resample_linear(
    values: np.ndarray, src_fps: float, dst_fps: float = skeleton.FPS
) -> np.ndarray:
    """Resamples (frames, ...) values that live in a vector space (positions) linearly."""
    pos = source_positions(len(values), src_fps, dst_fps)
    lo = np.minimum(np.floor(pos).astype(np.int64), max(len(values) - 2, 0))
    hi = np.minimum(lo + 1, len(values) - 1)
    frac = (pos - lo).reshape(-1, *([1] * (values.ndim - 1)))
    return values[lo] * (1.0 - frac) + values[hi] * frac
