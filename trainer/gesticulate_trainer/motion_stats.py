"""Statistics of model motion against its speech: how fast it moves, whether it rests in silence
and moves in speech, and how well movement apexes line up with prosodic peaks.

They work on any 20 fps model motion (the synthetic corpus, a real corpus after `prepare`, or a
trained model's output), so the same numbers compare all three.

Definitions:
- effector speed: per frame, the fastest of the two middle-finger tips and the top of the head
  (cm/s, from forward kinematics; frame k's speed is the distance from frame k-1 to k over 50 ms);
- still frame: effector speed below `STILL_SPEED_CM_S`;
- voiced speech: frames with voiced_fraction >= 0.5 inside a phrase; silence: frames at least
  `SILENCE_MARGIN_S` away from any speech (so preparation, holds that outlast the words and
  retraction are not counted);
- apex: a local minimum of effector speed that comes within 0.4 s after a speed peak of at least
  `APEX_MIN_PEAK_CM_S`, and is at most half of it (the end of a stroke);
- stroke-to-peak offset: for each prosodic peak, the signed time to the nearest apex within
  +-0.5 s (apex minus peak). The chance level is the same measure on peaks moved to random times
  within speech.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from scipy.ndimage import binary_dilation
from scipy.signal import argrelmin

from gesticulate_trainer import kinematics
from gesticulate_trainer.skeleton import FPS
from gesticulate_trainer.synth.prosody import VOICED_COL, analyse

STILL_SPEED_CM_S = 5.0
SILENCE_MARGIN_S = 1.5
APEX_MIN_PEAK_CM_S = 30.0
APEX_WINDOW_S = 0.4
MATCH_WINDOW_S = 0.5


# The effector points of `kinematics.MODEL_POINT_NAMES`: the middle-finger tips and the head top.
EFFECTOR_POINTS = (kinematics.LEFT_HAND_TIP, kinematics.RIGHT_HAND_TIP, kinematics.HEAD_TOP)


def point_speeds(points_cm: torch.Tensor, fps: float, floor_cm2: float = 0.0) -> torch.Tensor:
    """(..., frames - 1, P) speed of each of the points (..., frames, P, 3), frame k's from
    frame k-1 to k. `floor_cm2` under the squared distance keeps the gradient finite where a
    point holds still (the training loss needs that; the measure uses 0)."""
    step = points_cm[..., 1:, :, :] - points_cm[..., :-1, :, :]
    return ((step * step).sum(dim=-1) + floor_cm2).sqrt() * fps


def effector_speeds_torch(rotvecs: torch.Tensor, floor_cm2: float = 0.0) -> torch.Tensor:
    """(..., frames - 1, 3) speed (cm/s) of each effector (`EFFECTOR_POINTS`, in that order) of
    motion (..., frames, 36); differentiable."""
    points = kinematics.model_points_torch(rotvecs)[..., list(EFFECTOR_POINTS), :]
    return point_speeds(points, FPS, floor_cm2)


def effector_speed_torch(rotvecs: torch.Tensor, floor_cm2: float = 0.0) -> torch.Tensor:
    """(..., frames - 1) effector speed (cm/s) of motion (..., frames, 36); differentiable."""
    return effector_speeds_torch(rotvecs, floor_cm2).amax(dim=-1)


def effector_speed_cm_s(rotvecs: np.ndarray) -> np.ndarray:
    """(frames,) speed of the fastest of hand tips and head top; frame 0 copies frame 1."""
    v = np.asarray(rotvecs, dtype=np.float64).reshape(len(rotvecs), -1)
    if len(v) < 2:
        return np.zeros(len(v))
    with torch.no_grad():
        speed = effector_speed_torch(torch.from_numpy(v)).numpy()
    return np.concatenate([speed[:1], speed])


def apex_frames(speed: np.ndarray) -> np.ndarray:
    """Frames where a stroke ends (see the module docstring)."""
    window = int(round(APEX_WINDOW_S * FPS))
    out = []
    for k in argrelmin(speed, order=1)[0]:
        before = speed[max(0, k - window) : k]
        if before.size and before.max() >= APEX_MIN_PEAK_CM_S and speed[k] <= 0.5 * before.max():
            out.append(k)
    return np.array(out, dtype=np.int64)


def _offsets_s(peaks: np.ndarray, apexes: np.ndarray) -> np.ndarray:
    if peaks.size == 0 or apexes.size == 0:
        return np.zeros(0)
    diff = (apexes[None, :] - peaks[:, None]) / FPS
    nearest = diff[np.arange(len(peaks)), np.argmin(np.abs(diff), axis=1)]
    return nearest[np.abs(nearest) <= MATCH_WINDOW_S]


@dataclass(frozen=True)
class MotionStats:
    frames: int
    speed_percentiles_cm_s: dict[str, float]
    still_fraction_voiced: float
    still_fraction_silence: float
    silence_frames: int
    mean_speed_voiced_cm_s: float
    mean_speed_silence_cm_s: float
    peaks: int
    apexes: int
    peaks_with_apex_fraction: float
    median_abs_offset_s: float
    within_100ms_fraction: float
    chance_within_100ms_fraction: float

    def to_json(self) -> dict:
        return asdict(self)

    def lines(self) -> list[str]:
        p = self.speed_percentiles_cm_s
        return [
            f"frames {self.frames} ({self.frames / FPS:.1f} s at {FPS} fps)",
            "effector speed cm/s: " + ", ".join(f"p{k} {v:.1f}" for k, v in p.items()),
            f"still frames (< {STILL_SPEED_CM_S} cm/s): {100 * self.still_fraction_voiced:.1f}% "
            f"of voiced speech, {100 * self.still_fraction_silence:.1f}% of silence "
            f"({self.silence_frames} frames >= {SILENCE_MARGIN_S} s from speech)",
            f"mean speed: voiced {self.mean_speed_voiced_cm_s:.1f} cm/s, "
            f"silence {self.mean_speed_silence_cm_s:.1f} cm/s",
            f"prosodic peaks {self.peaks}, movement apexes {self.apexes}; "
            f"{100 * self.peaks_with_apex_fraction:.1f}% of peaks have an apex within "
            f"+-{MATCH_WINDOW_S} s, median |offset| {1000 * self.median_abs_offset_s:.0f} ms, "
            f"{100 * self.within_100ms_fraction:.1f}% within 100 ms "
            f"(chance {100 * self.chance_within_100ms_fraction:.1f}%)",
        ]


@dataclass(frozen=True)
class FrameMeasures:
    """Per-frame measures of one file, which `summarise` pools over any number of files."""

    speed_cm_s: np.ndarray
    voiced: np.ndarray
    silence: np.ndarray
    peaks: int
    apexes: int
    offsets_s: np.ndarray
    chance_hits: float  # expected peaks within 100 ms of an apex at random peak times


def frame_measures(
    rotvecs: np.ndarray, features: np.ndarray, rng: np.random.Generator | None = None
) -> FrameMeasures:
    """Measures of (frames, 12, 3) 20 fps motion against its (frames', 3) model features.

    Both are cut to the shorter length.
    """
    n = min(len(rotvecs), len(features))
    rotvecs, features = rotvecs[:n], features[:n]
    rng = np.random.default_rng(0) if rng is None else rng
    speed = effector_speed_cm_s(rotvecs)
    prosody = analyse(features)
    speech = prosody.speech
    voiced = speech & (features[:, VOICED_COL] >= 0.5)
    margin = int(round(SILENCE_MARGIN_S * FPS))
    if speech.any():
        silence = ~binary_dilation(speech, structure=np.ones(2 * margin + 1))
    else:
        silence = np.ones(n, dtype=bool)
    peaks = prosody.peaks
    apexes = apex_frames(speed)
    speech_frames = np.flatnonzero(speech)
    chance = []
    for _ in range(20):
        if speech_frames.size == 0 or peaks.size == 0:
            break
        fake = np.sort(rng.choice(speech_frames, size=len(peaks)))
        chance.append(np.sum(np.abs(_offsets_s(fake, apexes)) <= 0.1))
    return FrameMeasures(
        speed_cm_s=speed,
        voiced=voiced,
        silence=silence,
        peaks=int(len(peaks)),
        apexes=int(len(apexes)),
        offsets_s=_offsets_s(peaks, apexes),
        chance_hits=float(np.mean(chance)) if chance else 0.0,
    )


def summarise(measures: list[FrameMeasures]) -> MotionStats:
    """Statistics pooled over files (frames, peaks and apexes of all files together)."""
    speed = np.concatenate([m.speed_cm_s for m in measures]) if measures else np.zeros(0)
    voiced = np.concatenate([m.voiced for m in measures]) if measures else np.zeros(0, bool)
    silence = np.concatenate([m.silence for m in measures]) if measures else np.zeros(0, bool)
    offsets = np.concatenate([m.offsets_s for m in measures]) if measures else np.zeros(0)
    peaks = sum(m.peaks for m in measures)
    still = speed < STILL_SPEED_CM_S
    nan = float("nan")

    def frac(mask: np.ndarray) -> float:
        return float(still[mask].mean()) if mask.any() else nan

    def mean(mask: np.ndarray) -> float:
        return float(speed[mask].mean()) if mask.any() else nan

    return MotionStats(
        frames=int(len(speed)),
        speed_percentiles_cm_s={
            str(q): float(np.percentile(speed, q)) if len(speed) else nan for q in (10, 50, 90, 99)
        },
        still_fraction_voiced=frac(voiced),
        still_fraction_silence=frac(silence),
        silence_frames=int(silence.sum()),
        mean_speed_voiced_cm_s=mean(voiced),
        mean_speed_silence_cm_s=mean(silence),
        peaks=int(peaks),
        apexes=int(sum(m.apexes for m in measures)),
        peaks_with_apex_fraction=float(len(offsets) / peaks) if peaks else nan,
        median_abs_offset_s=float(np.median(np.abs(offsets))) if offsets.size else nan,
        within_100ms_fraction=float(np.sum(np.abs(offsets) <= 0.1) / peaks) if peaks else nan,
        chance_within_100ms_fraction=(
            float(sum(m.chance_hits for m in measures) / peaks) if peaks else nan
        ),
    )


def motion_stats(
    rotvecs: np.ndarray, features: np.ndarray, rng: np.random.Generator | None = None
) -> MotionStats:
    """Statistics of one file's 20 fps motion against its model features."""
    return summarise([frame_measures(rotvecs, features, rng)])
