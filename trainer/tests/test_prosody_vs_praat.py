"""The Rust extractor's F0 agrees with Praat (parselmouth) on real speech.

Praat's default autocorrelation pitch ("To Pitch (ac)", 10 ms step, 75-600 Hz) is the reference.
On frames both call voiced, F0 must agree within 1 semitone on >= 95% of frames pooled over all
clips (>= 90% on every clip); voicing decisions must agree on >= 90% of frames pooled (>= 85% on
every clip). The figures are printed per clip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from gesticulate_trainer.features import pitch_track

parselmouth = pytest.importorskip("parselmouth")

F0_TOLERANCE_ST = 1.0
POOLED_F0_AGREEMENT = 0.95
CLIP_F0_AGREEMENT = 0.90
POOLED_VOICING_AGREEMENT = 0.90
CLIP_VOICING_AGREEMENT = 0.85


@dataclass
class Agreement:
    clip: str
    frames: int
    both_voiced: int
    f0_within: int
    voicing_same: int

    @property
    def f0_fraction(self) -> float:
        return self.f0_within / max(self.both_voiced, 1)

    @property
    def voicing_fraction(self) -> float:
        return self.voicing_same / max(self.frames, 1)


def compare(wav: Path) -> Agreement:
    sound = parselmouth.Sound(str(wav))
    pitch = sound.to_pitch_ac(time_step=0.01, pitch_floor=75.0, pitch_ceiling=600.0)
    praat_t = pitch.xs()
    praat_f0 = pitch.selected_array["frequency"]
    ours = pitch_track(wav)
    # Our frame i is centred at i * 10 ms; take the frame nearest to each Praat frame.
    idx = np.clip(np.rint(praat_t / 0.01).astype(int), 0, len(ours.f0_hz) - 1)
    ours_f0 = ours.f0_hz[idx]
    praat_voiced = praat_f0 > 0
    ours_voiced = ~np.isnan(ours_f0)
    both = praat_voiced & ours_voiced
    error_st = np.abs(12.0 * np.log2(ours_f0[both] / praat_f0[both]))
    return Agreement(
        clip=wav.name,
        frames=len(praat_t),
        both_voiced=int(both.sum()),
        f0_within=int((error_st < F0_TOLERANCE_ST).sum()),
        voicing_same=int((praat_voiced == ours_voiced).sum()),
    )


def test_f0_and_voicing_agree_with_praat(
    capsys: pytest.CaptureFixture[str], shared_asset: Callable[[str], Path]
) -> None:
    speech = shared_asset("speech")
    clips = sorted(speech.glob("*.wav"))
    if not clips:
        pytest.fail(f"no speech clips in {speech}")
    results = [compare(wav) for wav in clips]
    with capsys.disabled():
        print("\nF0 vs Praat: clip, frames, F0 within 1 st (both voiced), voicing agreement")
        for r in results:
            print(
                f"  {r.clip:24s} {r.frames:5d}  F0 {100 * r.f0_fraction:5.1f}%"
                f"  voicing {100 * r.voicing_fraction:5.1f}%"
            )
        pooled_f0 = sum(r.f0_within for r in results) / sum(r.both_voiced for r in results)
        pooled_voicing = sum(r.voicing_same for r in results) / sum(r.frames for r in results)
        print(f"  pooled: F0 {100 * pooled_f0:5.1f}%  voicing {100 * pooled_voicing:5.1f}%")
    assert pooled_f0 >= POOLED_F0_AGREEMENT
    assert pooled_voicing >= POOLED_VOICING_AGREEMENT
    for r in results:
        assert r.f0_fraction >= CLIP_F0_AGREEMENT, r
        assert r.voicing_fraction >= CLIP_VOICING_AGREEMENT, r
