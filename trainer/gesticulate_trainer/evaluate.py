"""Evaluation: a fixed-bandwidth KDE against a re-sampled reference, the paper's KDE protocol,
and mode-coverage metrics (the report they fill is `report.py`).

The fair protocol (first column of the report; issue 13). The paper's protocol (below) is
unfair to every model: its "ground truth on itself" reference is mostly each frame's own kernel,
and choosing the bandwidth on each model's own frames rewards blur. Instead:
- the reference is the synthetic corpus' own gesture generator (`synth.gestures.generate`) run
  again on the split's audio features with other seeds (`reference_generations`: generation g
  of file i from numpy's default_rng([eval.reference_seed, g, i])), `eval.generations` times:
  a perfect model of the data process, scored exactly like a model;
- one bandwidth per space, chosen once by contiguous 3-fold CV on the reference's first
  generation (`FairReference`), is used for the reference and for every model;
- rotations are scored on the live dimensions only (those the dataset does not mark constant:
  a model that pins them is exact there by construction);
- the score of a generation is the mean log-likelihood of the ground-truth frames under a KDE of
  its frames at that bandwidth; the gap is the reference's mean minus the model's;
- the mode-coverage numbers of the reference are the floors a perfect model would reach (its
  speed-histogram and gesture-class TVs to the ground truth are not 0: the data process itself
  varies from seed to seed).
Without family labels (a real corpus has no gesture generator to re-sample), or with
`eval.reference = "ground_truth"`, the bandwidths come from CV on the split's ground truth and
there is no reference row.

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
- still in silence: the same for frames at least `motion_stats.SILENCE_MARGIN_S` from speech;
- median speed while voiced: the median effector speed (cm/s) over voiced-speech frames;
- gesture classes (when the training split has family labels, as the synthetic corpus does):
  the share of 1.5 s windows that `gesture_modes`' classifier, fitted on the training split,
  assigns to each gesture class, and the total variation between a model's shares and the
  ground truth's.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.ndimage import binary_dilation
from scipy.stats import wasserstein_distance

from gesticulate_trainer import gesture_modes, kde, kinematics, motion_stats
from gesticulate_trainer.checkpoint import generator_from_checkpoint, norm_stats
from gesticulate_trainer.config import Config
from gesticulate_trainer.dataset import Split, Stats
from gesticulate_trainer.export import NormStats
from gesticulate_trainer.model import Generator
from gesticulate_trainer.skeleton import FPS, SKELETON_INDEX
from gesticulate_trainer.synth import gestures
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


def model_from_checkpoint(
    state: dict[str, Any], config: Config, label: str, path: Path | str = "checkpoint"
) -> Model:
    """A checkpoint's generator as `eval` evaluates it: with noise when it was trained as the
    WGAN, with z = 0 when it is the L1/MSE baseline."""
    return Model(
        label,
        generator_from_checkpoint(state, path),
        norm_stats(state),
        deterministic=config.train.objective != "wgan",
    )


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


def reference_generations(
    split: Split, generations: int, seed: int, files: int = 0
) -> list[list[np.ndarray]]:
    """The synthetic corpus' gesture generator re-sampled on the split's audio features:
    `generations` lists of (frames, 36) float32 motions, generation g of file i drawn with
    numpy's default_rng([seed, g, i]) (the corpus draws with [corpus seed, utterance, take])."""
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    out = []
    for g in range(generations):
        motions = []
        for i in range(count):
            features = np.asarray(split.file(i)[0], dtype=np.float64)
            rng = np.random.default_rng([seed, g, i])
            motion = gestures.generate(features, rng, frames=len(features))
            motions.append(motion.rotvecs.reshape(len(features), -1).astype(np.float32))
        out.append(motions)
    return out


def has_reference(split: Split, config: Config) -> bool:
    """Whether the fair protocol re-samples the corpus generator (a labelled, synthetic split)."""
    return config.eval.reference == "auto" and bool((split.labels >= 0).any())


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


def live_dims(pose_dim: int, constant: tuple[int, ...] | list[int]) -> list[int]:
    return [d for d in range(pose_dim) if d not in set(constant)]


def fair_spaces(motions: list[np.ndarray], live: list[int]) -> dict[str, np.ndarray]:
    """The three spaces, rotations restricted to the live dimensions."""
    out = spaces(motions)
    out["rotations"] = out["rotations"][:, live]
    return out


@dataclass
class FairReference:
    """What the fixed-bandwidth protocol needs for one split, computed once: the ground truth's
    spaces, the live rotation dims, the bandwidth of each space and (when there is one) the
    re-sampled reference's generations."""

    truth: dict[str, np.ndarray]
    live: list[int]
    bandwidths: dict[str, float]
    generations: list[list[np.ndarray]]
    source: str  # "resampled corpus generator" or "ground truth"
    # Each space's ground-truth frame labels (the split's gesture families, -1 unknown), row for
    # row with `truth` (velocities have no row for each file's first frame).
    labels: dict[str, np.ndarray]

    @staticmethod
    def build(
        split: Split,
        constant: tuple[int, ...] | list[int],
        config: Config,
        files: int = 0,
        generations: int | None = None,
    ) -> FairReference:
        e = config.eval
        truth_motion = ground_truth(split, files)
        live = live_dims(truth_motion[0].shape[1], constant)
        truth = fair_spaces(truth_motion, live)
        file_labels = [split.file_labels(i) for i in range(len(truth_motion))]
        frame_labels = np.concatenate(file_labels)
        labels = {
            "rotations": frame_labels,
            "positions": frame_labels,
            "velocities": np.concatenate([f[1:] for f in file_labels]),
        }
        if has_reference(split, config):
            count = e.generations if generations is None else generations
            gens = reference_generations(split, count, e.reference_seed, files)
            cv_data = fair_spaces(gens[0], live)
            source = "resampled corpus generator"
        else:
            gens, cv_data, source = [], truth, "ground truth"
        bandwidths = {
            s: kde.select_bandwidth(
                kde.even_subsample(cv_data[s], e.kde_max_frames),
                e.kde_grid_min,
                e.kde_grid_max,
                e.kde_grid_points,
                e.kde_folds,
                e.kde_max_widen,
            ).bandwidth
            for s in SPACES
        }
        return FairReference(truth, live, bandwidths, gens, source, labels)

    def frame_scores(self, motions: list[np.ndarray], config: Config) -> dict[str, np.ndarray]:
        """Per space, the fixed-bandwidth KDE log-likelihood of each scored ground-truth frame
        (the truth evenly subsampled to `eval.kde_max_frames`, see `scored_labels`) under
        `motions`."""
        m = config.eval.kde_max_frames
        gen = fair_spaces(motions, self.live)
        return {
            s: kde.fixed_bandwidth_score(
                kde.even_subsample(gen[s], m),
                kde.even_subsample(self.truth[s], m),
                self.bandwidths[s],
            ).log_likelihoods
            for s in SPACES
        }

    def score(self, motions: list[np.ndarray], config: Config) -> dict[str, float]:
        """Fixed-bandwidth KDE log-likelihood of the ground truth under `motions`, per space."""
        return {s: float(v.mean()) for s, v in self.frame_scores(motions, config).items()}

    def scored_labels(self, config: Config) -> dict[str, np.ndarray]:
        """The gesture-family label of each frame `frame_scores` scores, per space."""
        m = config.eval.kde_max_frames
        return {s: kde.even_subsample(self.labels[s][:, None], m)[:, 0] for s in SPACES}


def gap_by_family(
    reference_ll: dict[str, np.ndarray],
    model_ll: dict[str, np.ndarray],
    labels: dict[str, np.ndarray],
) -> dict[str, dict[str, float]]:
    """Where a fixed-bandwidth gap lies: per space, each gesture family's share of it in nats
    (the reference's minus the model's per-frame log-likelihood, summed over the family's
    frames and divided by all frames, so the families add up to the gap), and under
    "top_decile_share" the fraction of the gap that the worst-scored tenth of the frames holds.
    Families are named as the synthetic corpus names them (`gestures.FAMILIES`)."""
    out: dict[str, dict[str, float]] = {}
    for s in SPACES:
        deficit = reference_ll[s] - model_ll[s]
        n = len(deficit)
        shares = {}
        for label in np.unique(labels[s]):
            name = gestures.FAMILIES[label] if 0 <= label < len(gestures.FAMILIES) else "unknown"
            shares[name] = float(deficit[labels[s] == label].sum() / n)
        worst = np.sort(deficit)[n - max(n // 10, 1) :]
        total = float(deficit.sum())
        shares["top_decile_share"] = float(worst.sum() / total) if total != 0 else float("nan")
        out[s] = shares
    return out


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


def silence_masks(split: Split, files: int = 0) -> list[np.ndarray]:
    """Frames at least SILENCE_MARGIN_S from any speech (as `motion_stats` defines silence)."""
    count = len(split.file_ids) if files <= 0 else min(files, len(split.file_ids))
    margin = int(round(motion_stats.SILENCE_MARGIN_S * FPS))
    out = []
    for i in range(count):
        speech = analyse(split.file(i)[0]).speech
        if speech.any():
            out.append(~binary_dilation(speech, structure=np.ones(2 * margin + 1)))
        else:
            out.append(np.ones(len(speech), dtype=bool))
    return out


def median_speed(speed: list[np.ndarray], masks: list[np.ndarray]) -> float:
    values = np.concatenate([s[m] for s, m in zip(speed, masks, strict=True)])
    return float(np.median(values)) if values.size else float("nan")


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
    generator: Generator,
    dev: Split,
    stats: Stats,
    config: Config,
    device: torch.device,
    fair: FairReference | None = None,
) -> dict[str, float]:
    """One generation on the dev split (fixed noise): the fixed-bandwidth KDE of each space
    against `fair` (built once by the caller; `dev_fair_sum` adds the three and picks best.pt),
    the paper protocol's KDE on rotations, and still-while-voiced."""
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
    out = {
        "dev_kde_rotations": score.mean,
        "dev_still_voiced": still_fraction(speeds(generated), masks),
        "dev_still_voiced_gt": still_fraction(speeds(truth), masks),
    }
    if fair is not None:
        fixed = fair.score(generated, config)
        out.update({f"dev_fair_{s}": v for s, v in fixed.items()})
        out["dev_fair_sum"] = float(sum(fixed.values()))
    return out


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
    constant: tuple[int, ...] | list[int] = (),
) -> dict[str, Any]:
    """All metrics for the ground truth and each model on one split (and the train-split
    reference when `train_split` is given); `constant`: the dataset's constant motion dims,
    left out of the fixed-bandwidth rotations. Also returns the raw speeds needed for the plots
    under the key "_plots"."""
    e = config.eval
    truth = ground_truth(split)
    truth_spaces = spaces(truth)
    masks = voiced_masks(split)
    silence = silence_masks(split)
    truth_speed = speeds(truth)
    truth_hist = speed_histogram(truth_speed)
    if progress:
        print("  fixed-bandwidth reference")
    fair = FairReference.build(split, constant, config)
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
            "still_silence": still_fraction(truth_speed, silence),
            "median_speed_voiced_cm_s": median_speed(truth_speed, masks),
            "diversity_cm": ground_truth_diversity(split),
        },
        "fair": {
            "source": fair.source,
            "bandwidths": fair.bandwidths,
            "live_rotation_dims": fair.live,
            "reference_seed": e.reference_seed,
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

    def coverage(gens: list[list[np.ndarray]]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Fixed-bandwidth KDE and mode coverage of generations, mean ± s.e. over them; and per
        space the mean over them of each scored frame's log-likelihood (for `gap_by_family`)."""
        per_space: dict[str, list[float]] = {s: [] for s in SPACES}
        per_frame: dict[str, list[np.ndarray]] = {s: [] for s in SPACES}
        values: dict[str, list[float]] = {
            k: [] for k in ("still_voiced", "still_silence", "median_speed", "tv", "w1", "ctv")
        }
        classes: dict[str, list[float]] = {}
        for gen in gens:
            for sp_name, v in fair.frame_scores(gen, config).items():
                per_space[sp_name].append(float(v.mean()))
                per_frame[sp_name].append(v)
            sp = speeds(gen)
            values["still_voiced"].append(still_fraction(sp, masks))
            values["still_silence"].append(still_fraction(sp, silence))
            values["median_speed"].append(median_speed(sp, masks))
            values["tv"].append(total_variation(speed_histogram(sp), truth_hist))
            values["w1"].append(
                wasserstein_distance(np.concatenate(sp), np.concatenate(truth_speed))
            )
            if classifier is not None and truth_classes is not None:
                shares = gesture_modes.mode_histogram(classifier, gen)
                for c, v in shares.items():
                    classes.setdefault(c, []).append(v)
                values["ctv"].append(0.5 * sum(abs(shares[c] - truth_classes[c]) for c in shares))
        out: dict[str, Any] = {
            "kde_fixed": {sp_name: _mean_sem(v) for sp_name, v in per_space.items()},
            "still_voiced": _mean_sem(values["still_voiced"]),
            "still_silence": _mean_sem(values["still_silence"]),
            "median_speed_voiced_cm_s": _mean_sem(values["median_speed"]),
            "speed_hist_tv": _mean_sem(values["tv"]),
            "speed_w1_cm_s": _mean_sem(values["w1"]),
            "diversity_cm": diversity_across_seeds(gens),
        }
        if classes:
            out["gesture_classes"] = {c: float(np.mean(v)) for c, v in classes.items()}
            out["gesture_class_tv"] = _mean_sem(values["ctv"])
        return out, {s: np.mean(per_frame[s], axis=0) for s in SPACES}

    reference_ll: dict[str, np.ndarray] = {}
    if fair.generations:
        if progress:
            print(f"  reference: {len(fair.generations)} generations")
        results["fair"]["reference"], reference_ll = coverage(fair.generations)
    for model in models:
        generations = []
        per_space: dict[str, list[float]] = {s: [] for s in SPACES}
        bandwidths: dict[str, list[float]] = {s: [] for s in SPACES}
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
            if g == 0:
                plots["models"][model.label] = speeds(gen)
        entry, model_ll = coverage(generations)
        entry["kde"] = {s: {**_mean_sem(per_space[s]), "bandwidths": bandwidths[s]} for s in SPACES}
        if "reference" in results["fair"]:
            ref = results["fair"]["reference"]["kde_fixed"]
            entry["gap_fixed"] = {s: ref[s]["mean"] - entry["kde_fixed"][s]["mean"] for s in SPACES}
            entry["gap_by_family"] = gap_by_family(
                reference_ll, model_ll, fair.scored_labels(config)
            )
        results["models"][model.label] = {"deterministic": model.deterministic, **entry}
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
