"""Resampling to 20 fps interpolates rotations at exact frame times (no timing jitter)."""

import numpy as np
import pytest

from gesticulate_trainer import resample, rotations

OMEGA_RAD_S = 1.3  # a constant-speed rotation: its angle tells the time of a frame


def spinning_joint(fps: float, duration_s: float) -> np.ndarray:
    """(frames, 1, 3) rotation vectors of a joint turning about a fixed axis at OMEGA."""
    axis = np.array([0.3, 0.8, -0.52])
    axis /= np.linalg.norm(axis)
    t = np.arange(int(round(duration_s * fps)) + 1) / fps
    return (OMEGA_RAD_S * t)[:, None, None] * axis


def implied_times_s(rotvecs: np.ndarray) -> np.ndarray:
    return np.linalg.norm(rotvecs[:, 0], axis=-1) / OMEGA_RAD_S


def drop_every_sixth(frames: np.ndarray) -> np.ndarray:
    """The authors' 24 -> 20 fps conversion: discard frames 5, 11, 17, ..."""
    keep = np.arange(len(frames)) % 6 != 5
    return frames[keep]


@pytest.mark.parametrize("fps", [24, 30, 60, 100, 120])
def test_resampled_frames_sit_exactly_on_the_20_fps_grid(fps):
    src = spinning_joint(fps, 2.0)
    out = resample.resample_rotvecs(src, fps, 20)
    assert len(out) == 41
    jitter_s = implied_times_s(out) - np.arange(len(out)) / 20
    assert np.max(np.abs(jitter_s)) < 1e-6


def test_dropping_frames_has_sawtooth_jitter_that_slerp_does_not():
    src = spinning_joint(24, 2.0)  # angle stays below pi
    dropped = drop_every_sixth(src)
    dropped_jitter_s = implied_times_s(dropped) - np.arange(len(dropped)) / 20
    # Frame 4 of every group of 5 is kept from 24 fps frame 4 (166.7 ms) but labelled 200 ms.
    assert np.max(np.abs(dropped_jitter_s)) > 0.03
    ours = resample.resample_rotvecs(src, 24, 20)
    ours_jitter_s = implied_times_s(ours) - np.arange(len(ours)) / 20
    assert np.max(np.abs(ours_jitter_s)) < 1e-6


def test_same_rate_is_identity_and_geodesic_midpoint():
    rng = np.random.default_rng(2)
    src = rng.normal(scale=0.7, size=(10, 12, 3))
    np.testing.assert_allclose(
        rotations.rotvec_to_matrix(resample.resample_rotvecs(src, 20, 20)),
        rotations.rotvec_to_matrix(src),
        atol=1e-12,
    )
    # 40 -> 20 fps keeps every other frame; 40 -> 80 fps adds geodesic midpoints.
    up = resample.resample_rotvecs(src, 40, 80)
    assert len(up) == 19
    q = rotations.rotvec_to_quat(src)
    qm = rotations.rotvec_to_quat(up[1::2])
    d0 = rotations.geodesic_angle_rad(q[:-1], qm)
    d1 = rotations.geodesic_angle_rad(qm, q[1:])
    np.testing.assert_allclose(d0, d1, atol=1e-9)


def test_frame_counts_cover_the_source_span():
    assert resample.output_frame_count(25, 24, 20) == 21  # 1 s -> frames 0..20
    assert resample.output_frame_count(24, 24, 20) == 20  # 0.958 s -> frames 0..19
    assert resample.output_frame_count(1, 100, 20) == 1
    assert resample.output_frame_count(0, 100, 20) == 0


def test_linear_resampling_of_positions():
    t = np.arange(121) / 120
    pos = np.stack([t, 2 * t, -t], axis=1)
    out = resample.resample_linear(pos, 120, 20)
    np.testing.assert_allclose(out[:, 1], 2 * np.arange(21) / 20, atol=1e-12)
