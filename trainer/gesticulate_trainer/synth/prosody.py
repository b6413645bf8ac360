"""Where the speech is and where it is prominent, from the 20 fps model features.

The gesture generator needs three things from an utterance: which frames are speech, how they
group into phrases (stretches of speech between pauses), and the prosodic peaks where strokes
land. All three come from the model features (`power_db`, `f0_semitone`, `voiced_fraction`) the
Rust extractor computes, so the gestures are aligned to exactly what the model will see.

Levels are relative to each recording (a noise floor and a speech level from percentiles of its
power), because real clips and espeak-ng differ by tens of dB.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_closing, binary_opening, uniform_filter1d
from scipy.signal import find_peaks

from gesticulate_trainer.skeleton import FPS

POWER_COL, F0_COL, VOICED_COL = 0, 1, 2
MIN_PAUSE_S = 0.4  # silences at least this long separate phrases
MIN_PHRASE_S = 0.2
MIN_PEAK_GAP_S = 0.3  # at most about three strokes a second
PEAK_PROMINENCE = 0.25  # in units of the recording's speech-to-floor power range


@dataclass(frozen=True)
class Phrase:
    """A stretch of speech: frames [start, end) at 20 fps, and its prosodic peaks (frames)."""

    start: int
    end: int
    peaks: tuple[int, ...]

    @property
    def start_s(self) -> float:
        return self.start / FPS

    @property
    def end_s(self) -> float:
        return self.end / FPS


@dataclass(frozen=True)
class Prosody:
    """Speech activity (bool per frame), prominence (float per frame) and phrases."""

    speech: np.ndarray
    prominence: np.ndarray
    phrases: tuple[Phrase, ...]

    @property
    def peaks(self) -> np.ndarray:
        return np.array([p for ph in self.phrases for p in ph.peaks], dtype=np.int64)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of the True runs of a boolean array."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def analyse(features: np.ndarray) -> Prosody:
    """Speech activity, prominence and phrases of (frames, 3) model features."""
    power = features[:, POWER_COL]
    voiced = features[:, VOICED_COL]
    floor_db = float(np.percentile(power, 10))
    level_db = float(np.percentile(power, 95))
    span_db = max(level_db - floor_db, 6.0)
    loud = (power - floor_db) / span_db
    # Speech: voiced frames, or unvoiced ones clearly above the floor (fricatives, plosives).
    active = (voiced > 0.0) & (loud > 0.15) | (loud > 0.45)
    pause = int(round(MIN_PAUSE_S * FPS))
    active = binary_closing(np.pad(active, pause), structure=np.ones(pause))[pause:-pause]
    active = binary_opening(active, structure=np.ones(int(round(MIN_PHRASE_S * FPS))))
    # Prominence: loudness plus pitch above the speaker's median, where voiced.
    f0 = features[:, F0_COL]
    voiced_f0 = f0[voiced > 0]
    if voiced_f0.size:
        median = float(np.median(voiced_f0))
        spread = max(float(np.std(voiced_f0)), 1.0)
        pitch_up = np.clip((f0 - median) / spread, 0.0, 3.0) * (voiced > 0)
    else:
        pitch_up = np.zeros_like(f0)
    prominence = uniform_filter1d(np.clip(loud, 0.0, 1.5) + 0.3 * pitch_up, size=3)
    prominence = np.where(active, prominence, 0.0)
    peaks, _ = find_peaks(
        prominence,
        distance=int(round(MIN_PEAK_GAP_S * FPS)),
        prominence=PEAK_PROMINENCE,
    )
    peaks = peaks[voiced[peaks] > 0.0]
    phrases = []
    for start, end in _runs(active):
        inside = tuple(int(p) for p in peaks if start <= p < end)
        phrases.append(Phrase(start, end, inside))
    return Prosody(active, prominence, tuple(phrases))
