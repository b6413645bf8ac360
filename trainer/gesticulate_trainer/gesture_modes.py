"""Which gesture family a stretch of motion shows: a small classifier for measuring mode coverage.

The synthetic corpus labels every frame with the family of the gesture unit it belongs to
(`synth.gestures.FAMILIES`). A model's output has no labels, so to ask whether it reproduces all
families in the right proportions (the paper's mode-coverage claim) its motion has to be
classified. This module does that from kinematics alone:

- windows of `WINDOW_FRAMES` (1.5 s) every `HOP_FRAMES`, labelled with their majority family
  when at least 60% of the frames agree ("rest" and "still" are one class, `none`: both show only
  idle motion);
- per window, features of the finger tips and head top (position range per axis, mean and peak
  speed, mean position relative to rest), torso lean and turn, hand distance and the correlation
  of the two hands' speeds;
- linear discriminant analysis (class means, a pooled covariance with a small ridge), fitted on
  labelled windows and stored as JSON.

`mode_histogram` gives the share of windows per class for any list of motions, so the corpus and
a model can be compared class by class.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesticulate_trainer import kinematics, skeleton
from gesticulate_trainer.dataset import Split
from gesticulate_trainer.synth.gestures import FAMILIES

WINDOW_FRAMES = 30
HOP_FRAMES = 10
MIN_AGREEMENT = 0.6
CLASSES: tuple[str, ...] = ("none", "beat", "open", "deictic", "nod", "lean")
_CLASS_OF_FAMILY = {f: (0 if f in ("rest", "still") else CLASSES.index(f)) for f in FAMILIES}
RIDGE = 1e-3
FEATURE_COUNT = 33

_TIPS = (kinematics.LEFT_HAND_TIP, kinematics.RIGHT_HAND_TIP, kinematics.HEAD_TOP)
_REST_TIPS = kinematics.model_points_cm(np.zeros((1, skeleton.JOINT_COUNT, 3)))[0, list(_TIPS)]


def class_of_family_id(family_id: int) -> int:
    """Class index of a corpus family id (-1 stays -1: unknown)."""
    return -1 if family_id < 0 else _CLASS_OF_FAMILY[FAMILIES[family_id]]


def window_starts(frames: int) -> np.ndarray:
    return np.arange(0, max(frames - WINDOW_FRAMES + 1, 0), HOP_FRAMES)


def window_features(rotvecs: np.ndarray) -> np.ndarray:
    """Features (windows, F) of (frames, 12, 3) or (frames, 36) 20 fps motion."""
    rotvecs = np.asarray(rotvecs, dtype=np.float64).reshape(len(rotvecs), skeleton.JOINT_COUNT, 3)
    tips = kinematics.model_points_cm(rotvecs)[:, list(_TIPS)]  # (frames, 3, 3)
    vel = np.diff(tips, axis=0, prepend=tips[:1]) * skeleton.FPS
    speed = np.linalg.norm(vel, axis=-1)  # (frames, 3)
    torso = (
        rotvecs[:, skeleton.model_joint_index("Spine")]
        + rotvecs[:, skeleton.model_joint_index("Spine1")]
    )
    out = []
    for start in window_starts(len(rotvecs)):
        w = slice(start, start + WINDOW_FRAMES)
        t, s = tips[w], speed[w]
        hands = np.linalg.norm(t[:, 0] - t[:, 1], axis=-1)
        left, right = s[:, 0] - s[:, 0].mean(), s[:, 1] - s[:, 1].mean()
        denom = np.sqrt((left * left).sum() * (right * right).sum())
        corr = float((left * right).sum() / denom) if denom > 1e-9 else 0.0
        out.append(
            np.concatenate(
                [
                    np.ptp(t, axis=0).ravel(),
                    s.mean(axis=0),
                    s.max(axis=0),
                    (t.mean(axis=0) - _REST_TIPS).ravel(),
                    np.degrees(torso[w].mean(axis=0)),
                    np.degrees(np.ptp(torso[w], axis=0)),
                    [hands.mean(), np.ptp(hands), corr],
                ]
            )
        )
    return np.array(out).reshape(-1, FEATURE_COUNT)


def window_labels(frame_labels: np.ndarray) -> np.ndarray:
    """Class per window from per-frame family ids; -1 where no class has MIN_AGREEMENT."""
    classes = np.array([class_of_family_id(int(f)) for f in frame_labels])
    out = []
    for start in window_starts(len(classes)):
        w = classes[start : start + WINDOW_FRAMES]
        w = w[w >= 0]
        if len(w) < MIN_AGREEMENT * WINDOW_FRAMES:
            out.append(-1)
            continue
        counts = np.bincount(w, minlength=len(CLASSES))
        best = int(np.argmax(counts))
        out.append(best if counts[best] >= MIN_AGREEMENT * WINDOW_FRAMES else -1)
    return np.array(out, dtype=np.int64)


@dataclass
class ModeClassifier:
    """Linear discriminant analysis over standardised window features."""

    feature_mean: np.ndarray
    feature_std: np.ndarray
    weights: np.ndarray  # (classes, F)
    biases: np.ndarray  # (classes,)

    @classmethod
    def fit(cls, features: np.ndarray, labels: np.ndarray) -> ModeClassifier:
        keep = labels >= 0
        x, y = features[keep], labels[keep]
        mean, std = x.mean(axis=0), x.std(axis=0)
        std = np.where(std < 1e-6, 1.0, std)
        z = (x - mean) / std
        present = [c for c in range(len(CLASSES)) if np.any(y == c)]
        means = np.zeros((len(CLASSES), z.shape[1]))
        centred = []
        for c in present:
            means[c] = z[y == c].mean(axis=0)
            centred.append(z[y == c] - means[c])
        cov = np.cov(np.concatenate(centred), rowvar=False) + RIDGE * np.eye(z.shape[1])
        inv = np.linalg.inv(cov)
        priors = np.array([np.mean(y == c) for c in range(len(CLASSES))])
        weights = means @ inv
        biases = -0.5 * np.sum(weights * means, axis=1) + np.log(np.maximum(priors, 1e-12))
        biases[priors == 0] = -np.inf
        return cls(mean, std, weights, biases)

    def predict(self, features: np.ndarray) -> np.ndarray:
        if len(features) == 0:
            return np.zeros(0, dtype=np.int64)
        z = (features - self.feature_mean) / self.feature_std
        return np.argmax(z @ self.weights.T + self.biases, axis=1)

    def save(self, path: Path) -> None:
        data = {
            "classes": list(CLASSES),
            "window_frames": WINDOW_FRAMES,
            "hop_frames": HOP_FRAMES,
            "feature_mean": self.feature_mean.tolist(),
            "feature_std": self.feature_std.tolist(),
            "weights": self.weights.tolist(),
            "biases": [b if np.isfinite(b) else None for b in self.biases.tolist()],
        }
        Path(path).write_text(json.dumps(data))

    @classmethod
    def load(cls, path: Path) -> ModeClassifier:
        data = json.loads(Path(path).read_text())
        if tuple(data["classes"]) != CLASSES or data["window_frames"] != WINDOW_FRAMES:
            raise ValueError(f"{path}: classifier for other classes or windows")
        biases = np.array([-np.inf if b is None else b for b in data["biases"]])
        return cls(
            np.asarray(data["feature_mean"]),
            np.asarray(data["feature_std"]),
            np.asarray(data["weights"]),
            biases,
        )


def fit_on_split(split: Split) -> ModeClassifier:
    """A classifier fitted on a prepared dataset split (`dataset.Split`) with labels."""
    feats, labels = split_windows(split)
    return ModeClassifier.fit(feats, labels)


def split_windows(split: Split) -> tuple[np.ndarray, np.ndarray]:
    """Window features and classes of every file of a `dataset.Split`."""
    feats, labels = [], []
    for i in range(len(split.file_ids)):
        a, b = int(split.offsets[i]), int(split.offsets[i + 1])
        feats.append(window_features(split.motion[a:b]))
        labels.append(window_labels(split.labels[a:b]))
    return np.concatenate(feats), np.concatenate(labels)


def mode_histogram(classifier: ModeClassifier, motions: list[np.ndarray]) -> dict[str, float]:
    """Share of windows per class over a list of (frames, 36) motions."""
    predicted = np.concatenate([classifier.predict(window_features(m)) for m in motions])
    counts = np.bincount(predicted, minlength=len(CLASSES)).astype(np.float64)
    total = max(counts.sum(), 1.0)
    return {c: float(n / total) for c, n in zip(CLASSES, counts, strict=True)}
