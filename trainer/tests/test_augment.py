"""Prosody augmentation: each window moved as a whole, within its bounds, voicing untouched."""

import numpy as np
import torch

from gesticulate_trainer.augment import FLOOR_MIN_DB, ProsodyAugment
from gesticulate_trainer.dataset import Split, Stats
from gesticulate_trainer.train import WindowSampler


def windows(n: int = 64, frames: int = 34) -> torch.Tensor:
    rng = np.random.default_rng(3)
    power = rng.uniform(-70.0, -10.0, (n, frames))
    f0 = rng.uniform(40.0, 50.0, (n, frames))
    voiced = rng.random((n, frames))
    return torch.from_numpy(np.stack([power, f0, voiced], axis=-1).astype(np.float32))


def test_an_inactive_augment_changes_nothing_and_draws_are_reproducible():
    raw = windows()
    assert not ProsodyAugment().active
    torch.testing.assert_close(ProsodyAugment().apply(raw, np.random.default_rng(0)), raw)
    augment = ProsodyAugment(gain_db=6.0, noise_floor_db=-40.0, f0_shift_semitones=3.0)
    first = augment.apply(raw, np.random.default_rng(1))
    torch.testing.assert_close(augment.apply(raw, np.random.default_rng(1)), first)


def test_gain_and_pitch_move_each_window_as_a_whole_within_their_bounds():
    raw = windows()
    out = ProsodyAugment(gain_db=6.0, f0_shift_semitones=3.0, f0_spread=1.5).apply(
        raw, np.random.default_rng(2)
    )
    gain = out[:, :, 0] - raw[:, :, 0]
    # One gain per window, within +-6 dB, and not the same for all windows.
    torch.testing.assert_close(gain, gain[:, :1].expand_as(gain), rtol=0.0, atol=1e-4)
    assert gain.abs().max() <= 6.0 and gain[:, 0].std() > 1.0
    # The window's mean pitch moves by its shift; its deviations scale by one factor.
    shift = out[:, :, 1].mean(1) - raw[:, :, 1].mean(1)
    assert shift.abs().max() <= 3.0 + 1e-4 and shift.std() > 0.5
    spread = out[:, :, 1].std(1) / raw[:, :, 1].std(1)
    assert spread.min() >= 1 / 1.5 - 1e-4 and spread.max() <= 1.5 + 1e-4
    torch.testing.assert_close(out[:, :, 2], raw[:, :, 2], rtol=0.0, atol=0.0)


def test_a_noise_floor_raises_quiet_frames_of_half_the_windows_and_never_lowers_any():
    raw = windows(400)
    out = ProsodyAugment(noise_floor_db=-40.0).apply(raw, np.random.default_rng(4))
    lift = out[:, :, 0] - raw[:, :, 0]
    assert (lift >= 0).all()
    floored = lift.max(dim=1).values > 1e-3
    assert 0.4 < floored.float().mean() < 0.6
    # A floor of at most -40 dBFS leaves loud frames (above -20) almost where they were and
    # never lifts a frame above the louder of itself and -40 by more than 3 dB (two equal powers).
    loud = raw[:, :, 0] > -20.0
    assert lift[loud].max() < 0.05
    assert (out[:, :, 0] <= torch.maximum(raw[:, :, 0], torch.tensor(-40.0)) + 3.02).all()
    assert out[:, :, 0].min() >= raw[:, :, 0].min()
    assert FLOOR_MIN_DB < -40.0


def test_the_sampler_normalises_augmented_windows_and_leaves_motion_alone():
    frames = 300
    rng = np.random.default_rng(5)
    split = Split(
        audio=windows(1, frames)[0].numpy(),
        motion=rng.normal(size=(frames, 36)).astype(np.float32),
        labels=np.full(frames, -1, dtype=np.int16),
        offsets=np.array([0, frames]),
        file_ids=("a",),
    )
    stats = Stats(
        audio_mean=np.array([-40.0, 45.0, 0.5]),
        audio_std=np.array([15.0, 4.0, 0.45]),
        motion_mean=np.zeros(36),
        motion_std=np.ones(36),
        audio_feature_names=("power_db", "f0_semitone", "voiced_fraction"),
        joint_names=(),
    )
    plain = WindowSampler(split, stats, 3, 34)
    moved = WindowSampler(split, stats, 3, 34, augment=ProsodyAugment(gain_db=6.0))
    a_plain, m_plain, _, _ = plain.batch(0, 5, 0, 16, 0.0, slice(None))
    a_moved, m_moved, _, _ = moved.batch(0, 5, 0, 16, 0.0, slice(None))
    torch.testing.assert_close(m_moved, m_plain, rtol=0.0, atol=0.0)
    torch.testing.assert_close(a_moved[:, :, 1:], a_plain[:, :, 1:], rtol=0.0, atol=1e-5)
    gain_db = (a_moved[:, :, 0] - a_plain[:, :, 0]) * 15.0
    assert 0 < gain_db.abs().max() <= 6.0 + 1e-3
