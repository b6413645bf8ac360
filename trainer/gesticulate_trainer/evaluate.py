"""Evaluation: the paper's KDE protocol and mode-coverage metrics, with a markdown report.

KDE (the paper's Tables 1 and 3): for each model, motion is synthesised for every file of the
split (chunked, as the product does it) `generations` times with different noise; a Gaussian
KDE is fitted on the generated frames (bandwidth by 3-fold CV, see `kde`) and the mean
log-likelihood of the ground-truth frames under it is the score, reported as mean and standard
error over the generations. Three spaces:
- rotations: the 36-D rotation vectors, radians;
- positions: forward-kinematics positions of the 14 points that move (every model joint but
  Spine, plus the head top and the two middle-finger tips; the root is fixed), centimetres;
- velocities: frame-to-frame differences of those positions times the frame rate, cm/s.
The upper reference is the ground truth fitted on itself: as the authors do (its own kernel
included, which flatters it) and leave-one-out (without). Both still let each frame's temporal
neighbours, nearly identical to it, vouch for it; a third reference fits the KDE on the
training split's ground truth instead, which is what a model that reproduced its training data
exactly would score.

Mode coverage (meaningful on the synthetic corpus, whose gestures include holds while talking):
- still-while-voiced: fraction of voiced-speech frames whose effector speed is below
  `motion_stats.STILL_SPEED_CM_S` (definitions in `motion_stats`);
- speed-histogram distance: total variation between the effector-speed histograms of the model
  and of the ground truth (0 same, 1 disjoint), plus the 1-D Wasserstein distance in cm/s;
- diversity: mean distance (cm) between hand-tip positions of two generations for the same
  audio, averaged over frames and both hands; for the ground truth, between takes with
  identical audio (the synthetic corpus has several per utterance);
- gesture classes (when the training split has family labels, as the synthetic corpus does):
  the share of 1.5 s windows that `gesture_modes`' classifier, fitted on the training split,
  assigns to each gesture class, and the total variation between a model's shares and the
  ground truth's.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.stats import wasserstein_distance

from gesticulate_trainer import gesture_modes, kde, kinematics, motion_stats
from gesticulate_trainer.config import Config
from gesticulate_trainer.dataset import Split, Stats
from gesticulate_trainer.export import NormStats
from gesticulate_trainer.model import Generator
from gesticulate_trainer.skeleton import FPS, SKELETON_INDEX
from gesticulate_trainer.synth.prosody import VOICED_COL, analyse
from gesticulate_trainer.synthesis import lowpass, synthesize

SPACES = ("rotations", "positions", "velocities")
SPACE_UNITS = {"rotations": "rad", "positions": "cm", "velocities": "cm/s"}
# Points of kinematics.model_points_cm that move: all but the root and Spine (the root never
# rotates, so Spine's position is fixed too).
MOVING_POINTS = tuple(
    i
    for i, name in enumerate(kinematics.MODEL_POINT_NAMES)
    if i not in (SKELETON_INDEX["Hips"], SKELETON_INDEX["Spine"])
)
HAND_TIPS = (kinematics.LEFT_HAND_TIP, kinematics.RIGHT_HAND_TIP)
SPEED_BINS_CM_S = np.linspace(0.0, 300.0, 61)


@dataclass(frozen=True)
class Model:
    """A generator to evaluate, with the statistics it was trained with."""

    label: str
    generator: Generator
    stats: NormStats
    deterministic: bool  # z = 0 (the L1/MSE baseline)


# -- generation -------------------------------------------------------------------------------


def generate_split(
    model: Model,
    split: Split,
    seed: int,
    lowpass_hz: float = 0.0,
    files: int = 0,
    device: torch.device | str = "cpu",
) -> list[np.ndarray]:
    """Motion (frames, 36) in radians for each file of the split (the first `files` if > 0)."""
    gen = model.generator
    f = gen.config.audio_dim
    a_mean = np.asarray(model.stats.audio_mean, dtype=np.float32)
    a_std = np.asarray(model.stats.audio_std, dtype=np.float32)
    m_mean = np.asarray(model.stats.motion_mean, dtype=np.float32)
    m_std = np.asarray(model.stats.motion_std, dtype=np.float32)
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    audio = [(split.file(i)[0][:, :f] - a_mean) / a_std for i in range(count)]
    noise = torch.Generator().manual_seed(seed)
    out = synthesize(gen.to(device), audio, noise, zero_noise=model.deterministic, device=device)
    return [lowpass(m * m_std + m_mean, lowpass_hz) for m in out]


def ground_truth(split: Split, files: int = 0) -> list[np.ndarray]:
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    return [split.file(i)[1] for i in range(count)]


# -- feature spaces ---------------------------------------------------------------------------


def spaces(motions: list[np.ndarray]) -> dict[str, np.ndarray]:
    """The three KDE spaces of a list of (frames, 36) motions, frames concatenated."""
    rot, pos, vel = [], [], []
    for m in motions:
        p = kinematics.model_points_cm(m)[:, MOVING_POINTS].reshape(len(m), -1)
        rot.append(np.asarray(m, dtype=np.float64))
        pos.append(p)
        vel.append(np.diff(p, axis=0) * FPS)
    return {
        "rotations": np.concatenate(rot),
        "positions": np.concatenate(pos),
        "velocities": np.concatenate(vel),
    }


def _kde(fit: np.ndarray, query: np.ndarray, config: Config, loo: bool = False) -> kde.KdeScore:
    e = config.eval
    fit = kde.even_subsample(fit, e.kde_max_frames)
    query = fit if loo else kde.even_subsample(query, e.kde_max_frames)
    return kde.kde_score(
        fit,
        query,
        e.kde_grid_min,
        e.kde_grid_max,
        e.kde_grid_points,
        e.kde_folds,
        e.kde_max_widen,
        leave_one_out=loo,
    )


# -- mode coverage ----------------------------------------------------------------------------


def voiced_masks(split: Split, files: int = 0) -> list[np.ndarray]:
    """Voiced-speech frames of each file (inside speech and voiced_fraction >= 0.5)."""
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    out = []
    for i in range(count):
        features = split.file(i)[0]
        out.append(analyse(features).speech & (features[:, VOICED_COL] >= 0.5))
    return out


def speeds(motions: list[np.ndarray]) -> list[np.ndarray]:
    return [motion_stats.effector_speed_cm_s(m) for m in motions]


def still_fraction(speed: list[np.ndarray], masks: list[np.ndarray]) -> float:
    still = sum(
        int((s[m] < motion_stats.STILL_SPEED_CM_S).sum()) for s, m in zip(speed, masks, strict=True)
    )
    total = sum(int(m.sum()) for m in masks)
    return still / total if total else float("nan")


def speed_histogram(speed: list[np.ndarray]) -> np.ndarray:
    """Normalised histogram over SPEED_BINS_CM_S (the last bin takes everything faster)."""
    s = np.clip(np.concatenate(speed), 0.0, SPEED_BINS_CM_S[-1] - 1e-9)
    hist, _ = np.histogram(s, SPEED_BINS_CM_S)
    return hist / max(hist.sum(), 1)


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    return float(0.5 * np.abs(p - q).sum())


def _tip_distance_cm(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    pa = kinematics.model_points_cm(a[:n])[:, HAND_TIPS]
    pb = kinematics.model_points_cm(b[:n])[:, HAND_TIPS]
    return float(np.linalg.norm(pa - pb, axis=-1).mean())


def diversity_across_seeds(generations: list[list[np.ndarray]]) -> float:
    """Mean hand-tip distance (cm) between pairs of generations of the same files."""
    values = [
        _tip_distance_cm(x, y)
        for ga, gb in itertools.combinations(generations, 2)
        for x, y in zip(ga, gb, strict=True)
    ]
    return float(np.mean(values)) if values else float("nan")


def ground_truth_diversity(split: Split, files: int = 0) -> float:
    """Mean hand-tip distance (cm) between takes of the split with identical audio."""
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    groups: dict[bytes, list[int]] = {}
    for i in range(count):
        groups.setdefault(split.file(i)[0].tobytes(), []).append(i)
    values = [
        _tip_distance_cm(split.file(a)[1], split.file(b)[1])
        for members in groups.values()
        for a, b in itertools.combinations(members, 2)
    ]
    return float(np.mean(values)) if values else float("nan")


# -- the periodic dev score during training --------------------------------------------------


def dev_scores(
    generator: Generator, dev: Split, stats: Stats, config: Config, device: torch.device
) -> dict[str, float]:
    """KDE on rotations and still-while-voiced of one generation on the dev split."""
    if not dev.file_ids:
        return {}
    f = generator.config.audio_dim
    model = Model(
        "dev",
        generator,
        NormStats(
            stats.audio_mean[:f].tolist(),
            stats.audio_std[:f].tolist(),
            stats.motion_mean.tolist(),
            stats.motion_std.tolist(),
        ),
        deterministic=config.train.objective != "wgan",
    )
    files = config.eval.dev_max_files
    generated = generate_split(model, dev, config.eval.seed, config.eval.lowpass_hz, files, device)
    truth = ground_truth(dev, files)
    score = _kde(np.concatenate(generated), np.concatenate(truth), config)
    masks = voiced_masks(dev, files)
    return {
        "dev_kde_rotations": score.mean,
        "dev_still_voiced": still_fraction(speeds(generated), masks),
        "dev_still_voiced_gt": still_fraction(speeds(truth), masks),
    }


# -- the full evaluation ----------------------------------------------------------------------


def _mean_sem(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    sem = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else float("nan")
    return {"mean": float(v.mean()), "sem": sem, "values": [float(x) for x in v]}


def evaluate_models(
    models: list[Model],
    split: Split,
    config: Config,
    device: torch.device | str = "cpu",
    progress: bool = False,
    train_split: Split | None = None,
) -> dict[str, Any]:
    """All metrics for the ground truth and each model on one split (and the train-split
    reference when `train_split` is given); also returns the raw speeds needed for the plots
    under the key "_plots"."""
    e = config.eval
    truth = ground_truth(split)
    truth_spaces = spaces(truth)
    masks = voiced_masks(split)
    truth_speed = speeds(truth)
    truth_hist = speed_histogram(truth_speed)
    results: dict[str, Any] = {
        "frames": int(sum(len(m) for m in truth)),
        "files": len(truth),
        "ground_truth": {
            "kde_self": {
                s: _kde(truth_spaces[s], truth_spaces[s], config).to_json() for s in SPACES
            },
            "kde_leave_one_out": {
                s: _kde(truth_spaces[s], truth_spaces[s], config, loo=True).to_json()
                for s in SPACES
            },
            "still_voiced": still_fraction(truth_speed, masks),
            "diversity_cm": ground_truth_diversity(split),
        },
        "models": {},
    }
    if train_split is not None and train_split.file_ids:
        train_spaces = spaces(ground_truth(train_split))
        results["ground_truth"]["kde_train_split"] = {
            s: _kde(train_spaces[s], truth_spaces[s], config).to_json() for s in SPACES
        }
    classifier = _mode_classifier(train_split)
    truth_classes = None
    if classifier is not None:
        truth_classes = gesture_modes.mode_histogram(classifier, truth)
        results["ground_truth"]["gesture_classes"] = truth_classes
    plots: dict[str, Any] = {"truth_speed": truth_speed, "models": {}}
    for model in models:
        generations = []
        per_space: dict[str, list[float]] = {s: [] for s in SPACES}
        bandwidths: dict[str, list[float]] = {s: [] for s in SPACES}
        still, tv, w1, class_tv = [], [], [], []
        classes: dict[str, list[float]] = {}
        for g in range(e.generations):
            if progress:
                print(f"  {model.label}: generation {g + 1}/{e.generations}")
            gen = generate_split(model, split, e.seed + g, e.lowpass_hz, 0, device)
            generations.append(gen)
            gen_spaces = spaces(gen)
            for s in SPACES:
                score = _kde(gen_spaces[s], truth_spaces[s], config)
                per_space[s].append(score.mean)
                bandwidths[s].append(score.search.bandwidth)
            sp = speeds(gen)
            still.append(still_fraction(sp, masks))
            tv.append(total_variation(speed_histogram(sp), truth_hist))
            w1.append(wasserstein_distance(np.concatenate(sp), np.concatenate(truth_speed)))
            if classifier is not None and truth_classes is not None:
                shares = gesture_modes.mode_histogram(classifier, gen)
                for c, v in shares.items():
                    classes.setdefault(c, []).append(v)
                class_tv.append(0.5 * sum(abs(shares[c] - truth_classes[c]) for c in shares))
            if g == 0:
                plots["models"][model.label] = sp
        results["models"][model.label] = {
            "deterministic": model.deterministic,
            "kde": {s: {**_mean_sem(per_space[s]), "bandwidths": bandwidths[s]} for s in SPACES},
            "still_voiced": _mean_sem(still),
            "speed_hist_tv": _mean_sem(tv),
            "speed_w1_cm_s": _mean_sem(w1),
            "diversity_cm": diversity_across_seeds(generations),
        }
        if classes:
            results["models"][model.label]["gesture_classes"] = {
                c: float(np.mean(v)) for c, v in classes.items()
            }
            results["models"][model.label]["gesture_class_tv"] = _mean_sem(class_tv)
    results["_plots"] = plots
    return results


def _mode_classifier(train_split: Split | None) -> gesture_modes.ModeClassifier | None:
    """The gesture-class classifier fitted on labelled training data, or None without labels."""
    if train_split is None or not (train_split.labels >= 0).any():
        return None
    try:
        return gesture_modes.fit_on_split(train_split)
    except (ValueError, np.linalg.LinAlgError):
        return None  # too few labelled windows to fit


# -- the report -------------------------------------------------------------------------------


def _fmt(stat: dict[str, float], digits: int = 2, scale: float = 1.0) -> str:
    mean, sem = stat["mean"] * scale, stat["sem"] * scale
    if math.isnan(sem):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {sem:.{digits}f}"


def report_markdown(results: dict[str, Any], title: str, split_name: str) -> str:
    gt = results["ground_truth"]
    models = results["models"]
    lines = [
        f"# {title}",
        "",
        f"Split `{split_name}`: {results['files']} files, {results['frames']} frames "
        f"({results['frames'] / FPS / 60:.1f} min at {FPS} fps). Model rows: mean ± standard "
        "error over generations with different noise.",
        "",
        "## KDE log-likelihood of the ground truth (nats per frame, higher is better)",
        "",
        "| | " + " | ".join(f"{s} ({SPACE_UNITS[s]})" for s in SPACES) + " |",
        "|---|" + "---|" * len(SPACES),
        "| ground truth on itself | "
        + " | ".join(f"{gt['kde_self'][s]['mean']:.2f}" for s in SPACES)
        + " |",
        "| ground truth, leave-one-out | "
        + " | ".join(f"{gt['kde_leave_one_out'][s]['mean']:.2f}" for s in SPACES)
        + " |",
    ]
    if "kde_train_split" in gt:
        lines.append(
            "| ground truth of the train split | "
            + " | ".join(f"{gt['kde_train_split'][s]['mean']:.2f}" for s in SPACES)
            + " |"
        )
    for label, m in models.items():
        lines.append(f"| {label} | " + " | ".join(_fmt(m["kde"][s]) for s in SPACES) + " |")
    for label, m in models.items():
        lines.append(
            f"| gap GT on itself - {label} | "
            + " | ".join(f"{gt['kde_self'][s]['mean'] - m['kde'][s]['mean']:.2f}" for s in SPACES)
            + " |"
        )
    lines += [
        "",
        "Bandwidths (CV on generated frames): "
        + "; ".join(
            f"{label}: "
            + ", ".join(f"{s} {np.mean(m['kde'][s]['bandwidths']):.3g}" for s in SPACES)
            for label, m in models.items()
        ),
        "",
        "## Mode coverage",
        "",
        "| | still while voiced (%) | speed histogram TV | speed W1 (cm/s) | diversity (cm) |",
        "|---|---|---|---|---|",
        f"| ground truth | {100 * gt['still_voiced']:.1f} | 0 | 0 | {gt['diversity_cm']:.2f} |",
    ]
    for label, m in models.items():
        lines.append(
            f"| {label} | {_fmt(m['still_voiced'], 1, 100.0)} | {_fmt(m['speed_hist_tv'], 3)} | "
            f"{_fmt(m['speed_w1_cm_s'], 1)} | {m['diversity_cm']:.2f} |"
        )
    if "gesture_classes" in gt:
        names = list(gt["gesture_classes"])
        lines += [
            "",
            "## Gesture classes (share of 1.5 s windows, classifier fitted on the train split)",
            "",
            "| | " + " | ".join(names) + " | TV to ground truth |",
            "|---|" + "---|" * (len(names) + 1),
            "| ground truth | "
            + " | ".join(f"{100 * gt['gesture_classes'][c]:.1f}%" for c in names)
            + " | 0 |",
        ]
        for label, m in models.items():
            if "gesture_classes" in m:
                lines.append(
                    f"| {label} | "
                    + " | ".join(f"{100 * m['gesture_classes'][c]:.1f}%" for c in names)
                    + f" | {_fmt(m['gesture_class_tv'], 3)} |"
                )
    lines += [
        "",
        f"Still: effector speed below {motion_stats.STILL_SPEED_CM_S} cm/s. Diversity: hand-tip "
        "distance between two generations for the same audio (ground truth: between takes of "
        "the same utterance).",
        "",
        "![Effector speed distribution](fig4_speed_histogram.png)",
        "",
        "![Effector speed over time](fig5_speed_over_time.png)",
        "",
    ]
    return "\n".join(lines)


def plot_figures(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Fig. 4-like speed histograms and a Fig. 5-like speed-over-time plot of the first file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plots = results["_plots"]
    paths = []
    centres = 0.5 * (SPEED_BINS_CM_S[1:] + SPEED_BINS_CM_S[:-1])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(centres, speed_histogram(plots["truth_speed"]), "k-", lw=2, label="ground truth")
    for label, sp in plots["models"].items():
        ax.plot(centres, speed_histogram(sp), lw=1.5, label=label)
    ax.set_xlabel("effector speed (cm/s)")
    ax.set_ylabel("fraction of frames")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("Speed distribution")
    fig.tight_layout()
    paths.append(out_dir / "fig4_speed_histogram.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.5))
    t = np.arange(len(plots["truth_speed"][0])) / FPS
    ax.plot(t, plots["truth_speed"][0], "k-", lw=2, label="ground truth")
    for label, sp in plots["models"].items():
        ax.plot(t, sp[0], lw=1.2, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("effector speed (cm/s)")
    ax.legend()
    ax.set_title("Per-frame speed, first file of the split")
    fig.tight_layout()
    paths.append(out_dir / "fig5_speed_over_time.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def write_report(results: dict[str, Any], out_dir: Path, title: str, split_name: str) -> Path:
    """Writes results.json, report.md and the two figures into `out_dir`; returns report.md."""
    out_dir.mkdir(parents=True, exist_ok=True)
    clean = {k: v for k, v in results.items() if k != "_plots"}
    (out_dir / "results.json").write_text(json.dumps(clean, indent=1) + "\n")
    plot_figures(results, out_dir)
    path = out_dir / "report.md"
    path.write_text(report_markdown(results, title, split_name))
    return path
