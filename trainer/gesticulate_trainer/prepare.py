"""`prepare`: turn a folder of BVH + WAV pairs into the trainer's dataset.

Input: `gesture<ID>.bvh` + `audio<ID>.wav` (the Takeuchi et al. 2017 layout, which the synthetic
corpus also uses) or any same-named `<name>.bvh` + `<name>.wav` pairs. An optional
`gesture<ID>.json` / `<name>.json` (written by `synth-corpus`) adds gesture-family labels and the
utterance a take belongs to.

For each pair: the 12 model joints' rotations relative to the rest pose are read from the BVH,
resampled to 20 fps by slerp (`resample`), and paired with the 20 fps features of the WAV from
the Rust extractor (`features.model_features`). Feature frame k and motion frame k both sit at
k * 0.05 s. The extractor returns ceil(duration / 50 ms) frames, so the two are cut to the
shorter length; audio shorter than the motion by more than one frame is an error (a truncated or
mismatched recording), extra audio after the motion ends is dropped (with a warning in the
summary when it is more than 2 s and 10% of the audio, which usually means a wrong frame time).

Split (by file, deterministic): files are grouped by utterance (from the labels; otherwise each
file is its own group), so takes of the same speech never straddle splits. Group names are
sorted, shuffled with `numpy.random.default_rng(split_seed)`, and the first
round(test_fraction * groups) go to test, the next round(dev_fraction * groups) to dev, the rest
to train; with 3 or more groups, dev and test get at least one group each.

Output folder:
- `train.npz`, `dev.npz`, `test.npz`: `audio` (frames, 3) and `motion` (frames, 36) float32, the
  files concatenated; `offsets` (files + 1,) the first frame of each file; `file_ids`; `labels`
  (frames,) int16 family ids, -1 where the corpus has no labels;
- `stats.json`: per-dimension mean and std over the train frames, audio and motion separately
  (std below 1e-4, a dimension that never changes, is stored as 1), and `motion_constant`, the
  indices of those constant motion dimensions (the generator outputs their mean exactly);
- `dataset.json`: format version, feature and joint names, fps, the split rule and its lists;
- `summary.json`: files, frames and hours per split (also printed).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from gesticulate_trainer import bvh, resample, skeleton
from gesticulate_trainer.features import MODEL_FEATURE_NAMES, FeatureExtractionError
from gesticulate_trainer.features import model_features as _model_features

DATASET_FORMAT_VERSION = 1
SPLITS = ("train", "dev", "test")
STD_FLOOR = 1e-4
FAMILY_NAMES_UNKNOWN = -1
MAX_SILENT_AUDIO_TAIL_S = 2.0

# Where audio features come from (the Rust extractor; tests may count calls through it).
FeaturesFn = Callable[[Path], np.ndarray]


class PrepareError(ValueError):
    """A corpus file is missing, unreadable or inconsistent; the message names it."""


@dataclass(frozen=True)
class Pair:
    """One corpus item: its id, motion file, audio file and optional labels file."""

    file_id: str
    bvh: Path
    wav: Path
    labels: Path | None

    @property
    def group(self) -> str:
        """The utterance the item belongs to (its own id when unknown)."""
        if self.labels is not None:
            try:
                return str(json.loads(self.labels.read_text())["utterance"])
            except (OSError, ValueError, KeyError):
                pass
        return self.file_id


def _partner_wav(path: Path) -> tuple[str, Path, Path | None]:
    stem = path.stem
    if stem.startswith("gesture") and (path.parent / f"audio{stem[7:]}.wav").is_file():
        file_id = stem[7:]
        wav = path.parent / f"audio{file_id}.wav"
    else:
        file_id = stem
        wav = path.with_suffix(".wav")
    labels = path.with_suffix(".json")
    return file_id, wav, labels if labels.is_file() else None


def find_pairs(folder: Path) -> list[Pair]:
    """The BVH + WAV pairs of a corpus folder; every unpaired file is an error."""
    if not folder.is_dir():
        raise PrepareError(f"{folder}: not a folder")
    pairs: list[Pair] = []
    problems: list[str] = []
    used_wavs: set[Path] = set()
    for path in sorted(folder.glob("*.bvh")):
        file_id, wav, labels = _partner_wav(path)
        if not wav.is_file():
            takeuchi = f"audio{path.stem[7:]}.wav or " if path.stem.startswith("gesture") else ""
            problems.append(f"{path}: missing pair, no {takeuchi}{path.stem}.wav")
            continue
        used_wavs.add(wav)
        pairs.append(Pair(file_id, path, wav, labels))
    for wav in sorted(folder.glob("*.wav")):
        if wav not in used_wavs:
            problems.append(f"{wav}: missing pair, no BVH file for this audio")
    if problems:
        more = f" (and {len(problems) - 10} more)" if len(problems) > 10 else ""
        raise PrepareError("; ".join(problems[:10]) + more)
    if not pairs:
        raise PrepareError(f"{folder}: no .bvh + .wav pairs")
    ids = [p.file_id for p in pairs]
    if len(set(ids)) != len(ids):
        raise PrepareError(f"{folder}: two files share an id (e.g. gesture1.bvh and 1.bvh)")
    return pairs


def frame_labels(labels_path: Path, frames: int) -> np.ndarray:
    """Family id per 20 fps frame from a synth-corpus labels file (-1 outside any unit)."""
    data = json.loads(labels_path.read_text())
    out = np.zeros(frames, dtype=np.int16)
    t = np.arange(frames) / skeleton.FPS
    for unit in data.get("units", []):
        out[(t >= unit["start_s"]) & (t < unit["end_s"])] = int(unit["family_id"])
    return out


def load_pair(
    pair: Pair,
    features_fn: FeaturesFn = _model_features,
    warn: Callable[[str], None] = lambda message: None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(audio (n, 3), motion (n, 36), labels (n,)) of one pair at 20 fps, aligned.

    Audio running on well past the motion's end is dropped with a call to `warn`.
    """
    clip = bvh.read_bvh(pair.bvh)
    if clip.frame_count < 2:
        raise PrepareError(f"{pair.bvh}: has {clip.frame_count} frames, need at least 2")
    rotvecs = bvh.model_rotvecs(clip)
    motion = resample.resample_rotvecs(rotvecs, clip.fps, skeleton.FPS)
    try:
        audio = features_fn(pair.wav)
    except FeatureExtractionError as error:
        raise PrepareError(str(error)) from None
    if len(audio) < len(motion) - 1:
        raise PrepareError(
            f"{pair.wav}: audio shorter than motion: {len(audio) / skeleton.FPS:.2f} s of audio "
            f"for {len(motion) / skeleton.FPS:.2f} s of motion in {pair.bvh.name}"
        )
    n = min(len(audio), len(motion))
    dropped_s = (len(audio) - n) / skeleton.FPS
    if dropped_s > max(MAX_SILENT_AUDIO_TAIL_S, 0.1 * len(audio) / skeleton.FPS):
        warn(
            f"{pair.bvh}: motion covers {len(motion) / skeleton.FPS:.2f} s of the "
            f"{len(audio) / skeleton.FPS:.2f} s in {pair.wav.name} (wrong frame time?); "
            "the rest of the audio is dropped"
        )
    motion = motion[:n].reshape(n, skeleton.POSE_DIM).astype(np.float32)
    audio = np.asarray(audio[:n], dtype=np.float32)
    if pair.labels is not None:
        try:
            labels = frame_labels(pair.labels, n)
        except (OSError, ValueError, KeyError) as error:
            raise PrepareError(f"{pair.labels}: unreadable labels: {error}") from None
    else:
        labels = np.full(n, FAMILY_NAMES_UNKNOWN, dtype=np.int16)
    return audio, motion, labels


def split_pairs(
    pairs: list[Pair], dev_fraction: float, test_fraction: float, seed: int
) -> dict[str, list[Pair]]:
    """Deterministic split by utterance group (see the module docstring)."""
    groups: dict[str, list[Pair]] = {}
    for pair in pairs:
        groups.setdefault(pair.group, []).append(pair)
    names = sorted(groups)
    order = [names[i] for i in np.random.default_rng(seed).permutation(len(names))]
    n_test = int(round(test_fraction * len(names)))
    n_dev = int(round(dev_fraction * len(names)))
    if len(names) >= 3:
        n_test = max(n_test, 1) if test_fraction > 0 else 0
        n_dev = max(n_dev, 1) if dev_fraction > 0 else 0
    chosen = {
        "test": order[:n_test],
        "dev": order[n_test : n_test + n_dev],
        "train": order[n_test + n_dev :],
    }
    return {
        split: sorted((p for g in chosen[split] for p in groups[g]), key=lambda p: p.file_id)
        for split in SPLITS
    }


def constant_dims(x: np.ndarray) -> list[int]:
    """Indices of the columns of `x` whose std is below STD_FLOOR (none for no rows)."""
    if not len(x):
        return []
    return [int(i) for i in np.flatnonzero(x.std(axis=0) < STD_FLOOR)]


def _stats(x: np.ndarray) -> tuple[list[float], list[float]]:
    mean = x.mean(axis=0) if len(x) else np.zeros(x.shape[1])
    std = x.std(axis=0) if len(x) else np.ones(x.shape[1])
    std = np.where(std < STD_FLOOR, 1.0, std)
    return [float(v) for v in mean], [float(v) for v in std]


def prepare(
    input_dir: Path,
    out_dir: Path,
    dev_fraction: float = 0.1,
    test_fraction: float = 0.1,
    split_seed: int = 0,
    skip_bad: bool = False,
    progress: bool = True,
    features_fn: FeaturesFn = _model_features,
) -> dict:
    """Builds the dataset (see the module docstring); returns the summary."""
    pairs = find_pairs(input_dir)
    loaded: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    skipped: list[str] = []
    warnings: list[str] = []
    for pair in tqdm(pairs, desc="prepare", unit="file", disable=not progress):
        try:
            loaded[pair.file_id] = load_pair(pair, features_fn, warnings.append)
        except (PrepareError, bvh.BvhError) as error:
            if not skip_bad:
                raise PrepareError(str(error)) from None
            skipped.append(str(error))
    pairs = [p for p in pairs if p.file_id in loaded]
    if not pairs:
        raise PrepareError(f"{input_dir}: no usable pairs ({len(skipped)} skipped)")
    splits = split_pairs(pairs, dev_fraction, test_fraction, split_seed)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary: dict = {
        "input": str(input_dir),
        "skipped": skipped,
        "warnings": warnings,
        "splits": {},
    }
    train_audio = train_motion = None
    for split, members in splits.items():
        items = [loaded[p.file_id] for p in members]
        lengths = [len(a) for a, _, _ in items]
        audio = np.concatenate([a for a, _, _ in items]) if items else np.zeros((0, 3), np.float32)
        motion = (
            np.concatenate([m for _, m, _ in items])
            if items
            else np.zeros((0, skeleton.POSE_DIM), np.float32)
        )
        labels = np.concatenate([lab for _, _, lab in items]) if items else np.zeros(0, np.int16)
        np.savez(
            out_dir / f"{split}.npz",
            audio=audio,
            motion=motion,
            labels=labels,
            offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            file_ids=np.array([p.file_id for p in members], dtype=str),
        )
        if split == "train":
            train_audio, train_motion = audio, motion
        frames = int(sum(lengths))
        summary["splits"][split] = {
            "files": len(members),
            "frames": frames,
            "hours": round(frames / skeleton.FPS / 3600.0, 4),
        }
    assert train_audio is not None and train_motion is not None
    audio_mean, audio_std = _stats(train_audio)
    motion_mean, motion_std = _stats(train_motion)
    stats = {
        "audio_feature_names": list(MODEL_FEATURE_NAMES),
        "audio_mean": audio_mean,
        "audio_std": audio_std,
        "joint_names": list(skeleton.MODEL_JOINTS),
        "motion_mean": motion_mean,
        "motion_std": motion_std,
        "motion_constant": constant_dims(train_motion),
        "frames": int(len(train_audio)),
    }
    (out_dir / "stats.json").write_text(json.dumps(stats, indent=1))
    meta = {
        "format_version": DATASET_FORMAT_VERSION,
        "fps": skeleton.FPS,
        "audio_feature_names": list(MODEL_FEATURE_NAMES),
        "joint_names": list(skeleton.MODEL_JOINTS),
        "motion": "rotation vectors (axis * angle, radians) relative to the BVH rest pose",
        "split_rule": {
            "by": "utterance group (labels 'utterance', else file id)",
            "seed": split_seed,
            "dev_fraction": dev_fraction,
            "test_fraction": test_fraction,
        },
        "splits": {split: [p.file_id for p in members] for split, members in splits.items()},
    }
    (out_dir / "dataset.json").write_text(json.dumps(meta, indent=1))
    total = sum(s["frames"] for s in summary["splits"].values())
    summary["total"] = {
        "files": len(pairs),
        "frames": total,
        "hours": round(total / skeleton.FPS / 3600.0, 4),
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
