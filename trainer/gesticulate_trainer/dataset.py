"""Reading a prepared dataset (the output of `prepare`; its docstring describes the files)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class DatasetError(ValueError):
    """A dataset folder is missing a file or has an unexpected format; the message names it."""


@dataclass(frozen=True)
class Split:
    """One split: concatenated 20 fps frames and where each file starts."""

    audio: np.ndarray  # (frames, features) float32
    motion: np.ndarray  # (frames, 36) float32
    labels: np.ndarray  # (frames,) int16, -1 when unknown
    offsets: np.ndarray  # (files + 1,) int64
    file_ids: tuple[str, ...]

    @property
    def frames(self) -> int:
        return int(len(self.audio))

    def file(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(audio, motion) of file `index`."""
        a, b = int(self.offsets[index]), int(self.offsets[index + 1])
        return self.audio[a:b], self.motion[a:b]

    def file_labels(self, index: int) -> np.ndarray:
        """The per-frame gesture-family labels of file `index` (-1 where unknown)."""
        return self.labels[int(self.offsets[index]) : int(self.offsets[index + 1])]

    def windows(self, length: int, hop: int) -> Iterator[tuple[int, int]]:
        """(start, end) frame ranges of `length` frames every `hop` frames, never crossing files."""
        for i in range(len(self.file_ids)):
            a, b = int(self.offsets[i]), int(self.offsets[i + 1])
            for start in range(a, b - length + 1, hop):
                yield start, start + length


@dataclass(frozen=True)
class Stats:
    """Normalisation statistics of the train split."""

    audio_mean: np.ndarray
    audio_std: np.ndarray
    motion_mean: np.ndarray
    motion_std: np.ndarray
    audio_feature_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    # Motion dimensions that never change in the train split (std < 1e-4, stored as 1): the
    # generator outputs 0 there in normalised units, i.e. exactly the mean.
    motion_constant: tuple[int, ...] = ()


def load_split(folder: Path, name: str) -> Split:
    path = Path(folder) / f"{name}.npz"
    if not path.is_file():
        raise DatasetError(f"{path}: missing (run `gesticulate-train prepare` first)")
    with np.load(path) as data:
        try:
            return Split(
                audio=data["audio"],
                motion=data["motion"],
                labels=data["labels"],
                offsets=data["offsets"],
                file_ids=tuple(str(x) for x in data["file_ids"]),
            )
        except KeyError as error:
            raise DatasetError(f"{path}: no array {error}") from None


def load_stats(folder: Path) -> Stats:
    path = Path(folder) / "stats.json"
    try:
        data = json.loads(path.read_text())
    except OSError:
        raise DatasetError(f"{path}: missing (run `gesticulate-train prepare` first)") from None
    except ValueError as error:
        raise DatasetError(f"{path}: not JSON: {error}") from None
    return Stats(
        audio_mean=np.asarray(data["audio_mean"], dtype=np.float32),
        audio_std=np.asarray(data["audio_std"], dtype=np.float32),
        motion_mean=np.asarray(data["motion_mean"], dtype=np.float32),
        motion_std=np.asarray(data["motion_std"], dtype=np.float32),
        audio_feature_names=tuple(data["audio_feature_names"]),
        joint_names=tuple(data["joint_names"]),
        # Datasets prepared before `motion_constant` existed: their constant dims are the ones
        # whose std was stored as exactly 1.
        motion_constant=tuple(
            int(i)
            for i in data.get(
                "motion_constant",
                [i for i, v in enumerate(data["motion_std"]) if v == 1.0],
            )
        ),
    )
