"""Audio features from the project's one extractor: the Rust `gesticulate features` command.

The trainer never computes prosody itself; it runs the same Rust code the browser runs, so
training and inference see identical features.
"""

from __future__ import annotations

import csv
import io
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
MODEL_FEATURE_NAMES = ("power_db", "f0_semitone", "voiced_fraction")


class FeatureExtractionError(RuntimeError):
    """The Rust extractor could not be found or failed on a file."""


def find_gesticulate_binary() -> Path:
    """Locates the `gesticulate` program: $GESTICULATE_BIN, the workspace build, then PATH."""
    env = os.environ.get("GESTICULATE_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            raise FeatureExtractionError(f"GESTICULATE_BIN points to {path}, which does not exist")
        return path
    for profile in ("release", "debug"):
        candidate = REPO_ROOT / "target" / profile / "gesticulate"
        if candidate.is_file():
            return candidate
    found = shutil.which("gesticulate")
    if found:
        return Path(found)
    raise FeatureExtractionError(
        "the `gesticulate` program was not found: build it with "
        "`cargo build --release -p gesticulate` or set GESTICULATE_BIN"
    )


@dataclass(frozen=True)
class PitchTrack:
    """10 ms frames: times, power (dB) and F0 (Hz, NaN when unvoiced)."""

    time_s: np.ndarray
    power_db: np.ndarray
    f0_hz: np.ndarray

    @property
    def voiced(self) -> np.ndarray:
        return ~np.isnan(self.f0_hz)


def _run(wav: Path, rate: int, extra: list[str] | None = None) -> str:
    binary = find_gesticulate_binary()
    cmd = [str(binary), "features", str(wav), "--rate", str(rate), "--out", "-", *(extra or [])]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise FeatureExtractionError(f"{wav}: {result.stderr.strip()}")
    return result.stdout


def pitch_track(wav: Path) -> PitchTrack:
    """The 10 ms frames of a WAV file."""
    rows = list(csv.DictReader(io.StringIO(_run(wav, 100))))
    return PitchTrack(
        time_s=np.array([float(r["time_s"]) for r in rows]),
        power_db=np.array([float(r["power_db"]) for r in rows]),
        f0_hz=np.array([float(r["f0_hz"]) if r["f0_hz"] else np.nan for r in rows]),
    )


def model_features(wav: Path, initial_f0_semitone: float | None = None) -> np.ndarray:
    """The 20 fps model frames of a WAV file, shape (frames, 3), columns MODEL_FEATURE_NAMES."""
    extra = (
        [] if initial_f0_semitone is None else ["--initial-f0-semitone", str(initial_f0_semitone)]
    )
    text = _run(wav, 20, extra)
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    expected = ["time_s", *MODEL_FEATURE_NAMES]
    if header != expected:
        raise FeatureExtractionError(f"{wav}: unexpected feature header {header}, want {expected}")
    data = np.array([[float(v) for v in row[1:]] for row in reader], dtype=np.float32)
    return data.reshape(-1, len(MODEL_FEATURE_NAMES))
