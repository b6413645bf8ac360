"""Prosody augmentation of training windows (not in the paper).

The synthetic corpus speaks through espeak-ng at one recording level with a faint noise floor;
real speech (a microphone, an old recording) is quieter or louder, noisier in its pauses and
wider in pitch. Each training window's raw features are moved as a whole, with the motion kept,
so that the generator learns that a take's level, noise floor and pitch register do not change
which gestures fit it:

- a gain: `power_db` plus a uniform draw within +-`gain_db`;
- a noise floor: `power_db` summed (as power) with a floor drawn uniformly between
  `FLOOR_MIN_DB` and `noise_floor_db` (negative dBFS; 0 is off), for half of the windows;
- a pitch register: `f0_semitone` shifted by a uniform draw within +-`f0_shift_semitones`,
  and its deviations from the window's mean scaled by a log-uniform draw within
  [1 / `f0_spread`, `f0_spread`].

`voiced_fraction` is left alone: the speed loss groups frames by it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

FLOOR_MIN_DB = -80.0
POWER_COL, F0_COL = 0, 1


@dataclass(frozen=True)
class ProsodyAugment:
    gain_db: float = 0.0
    noise_floor_db: float = 0.0
    f0_shift_semitones: float = 0.0
    f0_spread: float = 1.0

    @property
    def active(self) -> bool:
        return (
            self.gain_db > 0
            or self.noise_floor_db < 0
            or self.f0_shift_semitones > 0
            or self.f0_spread > 1
        )

    def apply(self, raw: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
        """`raw` (windows, frames, features) in the extractor's units, moved window by window
        with draws from `rng` (a fixed number of them per window, whichever are active)."""
        n = raw.shape[0]
        draws = torch.from_numpy(rng.random((n, 5)).astype(np.float32))
        out = raw.clone()
        power = out[:, :, POWER_COL]
        power += (2 * draws[:, :1] - 1) * self.gain_db
        if self.noise_floor_db < 0:
            floor = FLOOR_MIN_DB + draws[:, 1:2] * (self.noise_floor_db - FLOOR_MIN_DB)
            floored = 10 * torch.log10(10 ** (power / 10) + 10 ** (floor / 10))
            power.copy_(torch.where(draws[:, 2:3] < 0.5, floored, power))
        if raw.shape[2] > F0_COL:
            f0 = out[:, :, F0_COL]
            centre = f0.mean(dim=1, keepdim=True)
            spread = self.f0_spread ** (2 * draws[:, 3:4] - 1)
            shift = (2 * draws[:, 4:5] - 1) * self.f0_shift_semitones
            f0.copy_(centre + (f0 - centre) * spread + shift)
        return out
