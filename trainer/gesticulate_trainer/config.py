"""Training configuration: every hyper-parameter in one place, read from TOML, overridable.

The defaults live in the dataclasses below (they follow the authors' code, docs/DESIGN.md 5-6);
`configs/default.toml` spells every one of them out and a test keeps the two identical. A run
resolves its configuration as: dataclass defaults <- a TOML file (`--config`) <- command-line
overrides (`--set train.lr_generator=5e-5`, values in TOML syntax; a bare word is a string), and
saves the result as `config.toml` in its run folder, so `--config RUN/config.toml` repeats it.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, make_dataclass
from pathlib import Path
from typing import Any

from gesticulate_trainer.features import MODEL_FEATURE_NAMES
from gesticulate_trainer.model import OVERLAPS, CriticConfig, GeneratorConfig

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parents[1] / "configs" / "default.toml"

OBJECTIVES = ("wgan", "l1", "mse")
GP_ALPHA_MODES = ("sample", "batch")
MOTION_SCALES = ("dimension", "joint", "part", "global")
FAKE_MODES = ("eval", "train")
GP_FORWARDS = ("separate", "joint")
REFERENCES = ("auto", "ground_truth")


class ConfigError(ValueError):
    """A configuration file or override is malformed; the message names the file or key."""


@dataclass
class DataConfig:
    """Which prepared dataset to train on and which of its audio features the model sees."""

    # Folder written by `gesticulate-train prepare`; `--dataset` on the command line sets it.
    dataset: str = ""
    # A prefix of the extractor's features (the manifest names them by prefix): all three, or
    # ["power_db", "f0_semitone"] for the paper's 2-feature variant.
    features: list[str] = field(default_factory=lambda: list(MODEL_FEATURE_NAMES))
    # How motion is scaled after subtracting the train mean (`scaling.motion_scales`):
    # "dimension" (each of the 36 numbers by its own std, the authors'), "joint" (one scale per
    # joint), "part" (one per body part: torso, head, left arm, right arm) or "global" (one).
    # Constant dimensions are never scaled (their normalised value is always 0).
    motion_scale: str = "dimension"


# The data decides these generator fields (the feature count and the pose size); every other
# field of `model.GeneratorConfig` is a `[model]` key, with the default it has there.
GENERATOR_FIELDS_FROM_DATA = ("audio_dim", "pose_dim")


def _generator_fields() -> list[tuple[str, Any, Any]]:
    return [
        (f.name, f.type, field(default=f.default))
        for f in fields(GeneratorConfig)
        if f.name not in GENERATOR_FIELDS_FROM_DATA
    ]


_CRITIC_FIELDS: list[tuple[str, Any, Any]] = [
    ("critic_branch_hidden", int, field(default=32)),
    ("critic_branch_out", int, field(default=64)),
    # Output channels of the critic's six 1-D convolutions (kernels 3, 4, 3, 4, 3, 3; strides
    # 1, 2, 1, 2, 1, 1) and the widths of its head after the flattened convolutions.
    (
        "critic_channels",
        list[int],
        field(default_factory=lambda: [128, 256, 256, 512, 512, 1024]),
    ),
    ("critic_head", list[int], field(default_factory=lambda: [256, 64])),
    # > 0 feeds the critic's pose branch frame-to-frame differences too (times this scale).
    ("critic_velocity_scale", float, field(default=0.0)),
]

# Architecture (docs/DESIGN.md 5 and 6): the generator's hyper-parameters (derived from
# `model.GeneratorConfig`, so they are listed once) and the critic's; the generator's part goes
# into the export manifest.
ModelConfig = make_dataclass(
    "ModelConfig",
    [*_generator_fields(), *_CRITIC_FIELDS],
    namespace={"__doc__": "Architecture of the generator and the critic (`[model]` keys)."},
)


@dataclass
class TrainConfig:
    """The optimisation. One step is one generator update (after `n_critic` critic updates)."""

    # "wgan": the paper's WGAN-GP; "l1" / "mse": the deterministic baseline (no critic, z = 0).
    objective: str = "wgan"
    seed: int = 0
    steps: int = 20_000
    # Stop early after this much wall-clock time (0: no limit); the run stays resumable.
    max_minutes: float = 0.0
    # Global batch; under torchrun each of N processes takes batch_size / N windows.
    batch_size: int = 128
    n_critic: int = 10
    lr_generator: float = 1e-4
    lr_critic: float = 1e-4
    adam_beta1: float = 0.9
    adam_beta2: float = 0.999
    lambda_gp: float = 10.0
    # "sample": one interpolation alpha per sample (WGAN-GP paper); "batch": one per batch
    # (the authors' code).
    gp_alpha: str = "sample"
    lambda_continuity: float = 1.0
    # Weight of the speed-distribution loss on the generator (losses.speed_distribution_loss:
    # how the fakes' effector speeds are distributed against the reals', in voiced speech and
    # elsewhere); 0 leaves it out, as the paper does.
    lambda_speed: float = 0.0
    # Position groups of the speed loss within a window (`SpeedFrames.position_bins`): 1 pools
    # every frame; 2 or more give the seam (the two frames after the seed, where a chunk's own
    # motion takes over from the seed it copies) a group of its own and split the other frames
    # into `speed_position_bins - 1` runs, so the loss also sees how speed varies along a chunk.
    speed_position_bins: int = 1
    # Frames at least this long after their file's last speech (or before its first) form a
    # class of the speed loss of their own ("rest"), beside voiced speech and the other frames,
    # so motion there is not matched against the motion of unvoiced speech; 0 leaves them with
    # the other frames.
    speed_rest_s: float = 0.0
    # True: the speed losses compare each effector's speeds (left hand tip, right hand tip, head
    # top) in groups of their own, instead of the fastest effector's.
    speed_per_effector: bool = False
    # Weight of the speed-tail loss (losses.speed_tail_loss: the fakes' fastest frames against
    # the reals', linear in m/s, in the speed loss's groups); 0 leaves it out.
    lambda_speed_tail: float = 0.0
    # Where the speed-tail loss's tail starts: the fraction of each group's frames below it.
    speed_tail_quantile: float = 0.8
    # Prosody augmentation of each training window (augment.ProsodyAugment), all off at 0: a
    # gain within +-augment_gain_db on power_db; for half the windows a noise floor drawn up to
    # augment_noise_floor_db (dBFS, negative; 0 is off); f0_semitone shifted within
    # +-augment_f0_shift_semitones and its deviations scaled within [1/spread, spread].
    augment_gain_db: float = 0.0
    augment_noise_floor_db: float = 0.0
    augment_f0_shift_semitones: float = 0.0
    augment_f0_spread: float = 1.0
    # Weight of the seam loss (losses.seam_loss): the fakes' accelerations around the first
    # generated frames against the reals', per dimension; 0 leaves it out, as the paper does.
    lambda_seam: float = 0.0
    # Weight of the live-consistency loss (losses.live_consistency_loss): the output for a
    # chunk's whole audio against the output for its first frames only (the rest at the mean),
    # on the frames the live mode would show from that estimate, `live_lookahead_frames` before
    # the newest heard one; 0 leaves it out, as the paper does.
    lambda_live: float = 0.0
    live_lookahead_frames: int = 2
    # The generator's mode when it makes the fakes the critic judges and the generator step's
    # fakes: "eval" (dropout off: the distribution the exported model samples) or "train"
    # (dropout on, as in the authors' code; the critic then never sees the shipped model).
    fake_mode: str = "eval"
    # "separate": the gradient penalty gets its own critic forward of the interpolates (its
    # double backward runs over those rows only); "joint": real, fake and interpolates in one
    # forward (needed under torchrun). Same loss either way.
    gp_forward: str = "separate"
    # Interpolates per critic update for the penalty (the first gp_batch rows); 0: all.
    gp_batch: int = 0
    # Extra critic-only updates before the first generator update of a new run (a fresh critic
    # against a generator from train.init_generator needs them).
    critic_warmup: int = 0
    # Fraction of training windows taken at a file start with an all-zero seed, as the first
    # chunk of a synthesis is (no continuity loss on them); the rest are teacher-forced: the
    # seed is the ground truth's first `seed_frames` frames, as in the authors' code.
    first_chunk_fraction: float = 0.1
    # Fraction of the other windows seeded with the generator's own output for the chunk
    # before (no gradient through it) instead of the ground truth: synthesis chains chunks on
    # the model's own seeds, which teacher forcing (0, the authors' code) never trains on.
    self_seed_fraction: float = 0.0
    # "auto": CUDA when present, else CPU; or "cpu", "cuda", "cuda:1".
    device: str = "auto"
    # torch.set_num_threads (0: leave torch's default).
    threads: int = 0
    # An export (NAME.json) whose generator weights a new run starts from, e.g. the bundled
    # model to fine-tune on another corpus; its architecture must match. "": random weights.
    init_generator: str = ""
    # A critic written by `train --export --critic-dir` (NAME.critic.safetensors) that a new run
    # starts from, to go on from a trained pair without a fresh critic's warm-up. "": random.
    init_critic: str = ""
    log_every: int = 10
    checkpoint_every: int = 100
    eval_every: int = 100


@dataclass
class EvalConfig:
    """The KDE protocol and mode-coverage metrics (used by `eval` and during training)."""

    generations: int = 3
    seed: int = 1234
    # Frames drawn (evenly spaced) from generated and ground-truth motion for the KDE.
    kde_max_frames: int = 4000
    kde_folds: int = 3
    # Starting bandwidth grid: logspace(log10(min), log10(max), points), the authors' grid; it
    # widens by a decade at a time (at most kde_max_widen times) while the optimum sits at an edge.
    kde_grid_min: float = 0.1
    kde_grid_max: float = 10.0
    kde_grid_points: int = 20
    kde_max_widen: int = 8
    # Zero-phase Butterworth low-pass of generated motion before scoring (0: off).
    lowpass_hz: float = 0.0
    # During training: files of the dev split used for the periodic KDE (0: all).
    dev_max_files: int = 0
    # The fixed-bandwidth protocol's reference: "auto" re-samples the synthetic corpus'
    # gesture generator on the split's audio when the split has family labels (else as
    # "ground_truth": bandwidths by CV on the split's ground truth, no reference row).
    reference: str = "auto"
    # Generation g of file i of the reference uses numpy's default_rng([reference_seed, g, i]),
    # seeds the corpus (default_rng([corpus seed, utterance, take])) does not use.
    reference_seed: int = 7919


@dataclass
class Config:
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)  # type: ignore[valid-type]
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return asdict(self)

    def generator_config(self) -> GeneratorConfig:
        m = self.model
        configured = {
            f.name: getattr(m, f.name)
            for f in fields(GeneratorConfig)
            if f.name not in GENERATOR_FIELDS_FROM_DATA
        }
        return GeneratorConfig(audio_dim=len(self.data.features), **configured)

    def critic_config(self) -> CriticConfig:
        m = self.model
        shapes = [(k, s) for _, _, k, s in CriticConfig().convs]
        channels = [2 * m.critic_branch_out, *m.critic_channels]
        convs = tuple(
            (c_in, c_out, k, s)
            for c_in, c_out, (k, s) in zip(channels[:-1], channels[1:], shapes, strict=True)
        )
        return CriticConfig(
            audio_dim=len(self.data.features),
            chunk_frames=m.chunk_frames,
            branch_hidden=m.critic_branch_hidden,
            branch_out=m.critic_branch_out,
            convs=convs,
            head=(m.critic_channels[-1], *m.critic_head, 1),
            velocity_scale=m.critic_velocity_scale,
        )


def _check(config: Config) -> None:
    """Rejects values no run can use, naming the key."""
    problems: list[str] = []
    t, m, e, d = config.train, config.model, config.eval, config.data
    if t.objective not in OBJECTIVES:
        problems.append(f"train.objective must be one of {OBJECTIVES}, not {t.objective!r}")
    if t.gp_alpha not in GP_ALPHA_MODES:
        problems.append(f"train.gp_alpha must be one of {GP_ALPHA_MODES}, not {t.gp_alpha!r}")
    for key, value, allowed in (
        ("data.motion_scale", d.motion_scale, MOTION_SCALES),
        ("train.fake_mode", t.fake_mode, FAKE_MODES),
        ("train.gp_forward", t.gp_forward, GP_FORWARDS),
        ("eval.reference", e.reference, REFERENCES),
        ("model.overlap", m.overlap, OVERLAPS),
    ):
        if value not in allowed:
            problems.append(f"{key} must be one of {allowed}, not {value!r}")
    if t.critic_warmup < 0:
        problems.append("train.critic_warmup must be 0 or positive")
    if t.gp_batch < 0:
        problems.append("train.gp_batch must be 0 (the whole batch) or positive")
    if not 0 <= m.hop_frames <= m.chunk_frames - m.seed_frames:
        problems.append(
            "model.hop_frames must be 0 (chunk_frames - seed_frames) or at most "
            f"{m.chunk_frames - m.seed_frames}, not {m.hop_frames}"
        )
    if not 0 <= m.dropout < 1:
        problems.append("model.dropout must be within [0, 1)")
    n = len(d.features)
    if n == 0 or list(d.features) != list(MODEL_FEATURE_NAMES[:n]):
        problems.append(
            f"data.features must be a prefix of {list(MODEL_FEATURE_NAMES)}, not {d.features}"
        )
    positive = {
        "train.steps": t.steps,
        "train.batch_size": t.batch_size,
        "train.n_critic": t.n_critic,
        "train.log_every": t.log_every,
        "train.checkpoint_every": t.checkpoint_every,
        "train.eval_every": t.eval_every,
        "model.noise_dim": m.noise_dim,
        "eval.generations": e.generations,
        "eval.kde_folds": e.kde_folds - 1,
        "eval.kde_grid_points": e.kde_grid_points - 1,
        "eval.kde_max_frames": e.kde_max_frames,
    }
    problems += [
        f"{k} is too small ({getattr_path(config, k)})" for k, v in positive.items() if v < 1
    ]
    if len(m.critic_channels) != len(CriticConfig().convs) or min(m.critic_channels) < 1:
        problems.append(
            f"model.critic_channels must be {len(CriticConfig().convs)} positive channel counts"
        )
    if min(m.critic_head, default=1) < 1:
        problems.append("model.critic_head widths must be positive")
    if not m.critic_velocity_scale >= 0:  # also rejects NaN
        problems.append("model.critic_velocity_scale must be 0 (off) or positive")
    if not 0 < m.seed_frames < m.chunk_frames:
        problems.append("model.seed_frames must be between 0 and model.chunk_frames")
    if not 0 <= t.first_chunk_fraction <= 1:
        problems.append("train.first_chunk_fraction must be within [0, 1]")
    if not 0 <= t.self_seed_fraction <= 1:
        problems.append("train.self_seed_fraction must be within [0, 1]")
    if not t.lambda_speed >= 0:  # also rejects NaN
        problems.append("train.lambda_speed must be 0 (off) or positive")
    if not t.lambda_speed_tail >= 0:
        problems.append("train.lambda_speed_tail must be 0 (off) or positive")
    if not 0 <= t.speed_tail_quantile < 1:
        problems.append("train.speed_tail_quantile must be within [0, 1)")
    if not t.augment_gain_db >= 0:
        problems.append("train.augment_gain_db must be 0 (off) or positive")
    if not -80 < t.augment_noise_floor_db <= 0:
        problems.append("train.augment_noise_floor_db must be 0 (off) or within (-80, 0) dBFS")
    if not t.augment_f0_shift_semitones >= 0:
        problems.append("train.augment_f0_shift_semitones must be 0 (off) or positive")
    if not t.augment_f0_spread >= 1:
        problems.append("train.augment_f0_spread must be 1 (off) or more")
    if not t.lambda_seam >= 0:
        problems.append("train.lambda_seam must be 0 (off) or positive")
    if not t.speed_rest_s >= 0:
        problems.append("train.speed_rest_s must be 0 (off) or positive")
    if not 1 <= t.speed_position_bins <= m.chunk_frames - 3:
        problems.append(
            f"train.speed_position_bins must be within [1, {m.chunk_frames - 3}] "
            "(model.chunk_frames - 3)"
        )
    if not t.lambda_live >= 0:
        problems.append("train.lambda_live must be 0 (off) or positive")
    if not 0 <= t.live_lookahead_frames < m.chunk_frames - m.seed_frames - 1:
        problems.append("train.live_lookahead_frames must leave frames to show in a chunk")
    if not 0 < e.kde_grid_min < e.kde_grid_max:
        problems.append("eval.kde_grid_min must be positive and below eval.kde_grid_max")
    for key in ("train.lr_generator", "train.lr_critic"):
        if not getattr_path(config, key) > 0:
            problems.append(f"{key} must be positive")
    if problems:
        raise ConfigError("; ".join(problems))


def getattr_path(config: Config, key: str) -> Any:
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


def _coerce(key: str, value: Any, default: Any) -> Any:
    """`value` converted to the type of the field's default, or a ConfigError naming `key`."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, not {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, not {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key} must be a number, not {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, not {value!r}")
        return value
    if isinstance(default, list):
        kind = type(default[0]) if default else str
        ok = isinstance(value, list) and all(
            isinstance(v, kind) and not isinstance(v, bool) for v in value
        )
        if not ok:
            raise ConfigError(f"{key} must be a list of {kind.__name__}, not {value!r}")
        return list(value)
    raise ConfigError(f"{key}: unsupported type")  # pragma: no cover - all fields are covered


def _apply(config: Config, key: str, value: Any, where: str) -> None:
    section_name, _, name = key.partition(".")
    section = getattr(config, section_name, None)
    if section is None or section_name not in {f.name for f in fields(Config)}:
        sections = ", ".join(f.name for f in fields(Config))
        raise ConfigError(f"{where}: unknown section {section_name!r} (sections: {sections})")
    names = [f.name for f in fields(section)]
    if name not in names:
        raise ConfigError(f"{where}: unknown key {key!r} (keys of {section_name}: {names})")
    setattr(section, name, _coerce(key, value, getattr(section, name)))


def merge_dict(config: Config, data: dict[str, Any], where: str) -> None:
    """Applies a nested {section: {key: value}} mapping onto `config`."""
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ConfigError(f"{where}: {section!r} must be a [section] table")
        for name, value in values.items():
            _apply(config, f"{section}.{name}", value, where)


def parse_override(text: str) -> tuple[str, Any]:
    """`section.key=value` -> (key, value); the value is TOML (`1e-4`, `true`, `["a"]`) or a
    bare string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or "." not in key:
        raise ConfigError(
            f"--set {text!r}: expected section.key=value, e.g. train.lr_generator=1e-4"
        )
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def load_config(
    path: Path | None = None, overrides: list[str] | None = None, base: Config | None = None
) -> Config:
    """Resolves a configuration (see the module docstring); `base` replaces the defaults."""
    config = base if base is not None else Config()
    if path is not None:
        try:
            data = tomllib.loads(Path(path).read_text())
        except OSError as error:
            raise ConfigError(f"{path}: cannot read: {error.strerror}") from None
        except tomllib.TOMLDecodeError as error:
            raise ConfigError(f"{path}: not valid TOML: {error}") from None
        merge_dict(config, data, str(path))
    for text in overrides or []:
        key, value = parse_override(text)
        _apply(config, key, value, f"--set {text}")
    _check(config)
    return config


def config_from_dict(data: dict[str, Any], where: str = "checkpoint") -> Config:
    config = Config()
    merge_dict(config, data, where)
    _check(config)
    return config


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def to_toml(config: Config, header: str = "") -> str:
    """The configuration as TOML text that `load_config` reads back to the same values."""
    lines = [f"# {line}" for line in header.splitlines()]
    for section, values in config.to_dict().items():
        lines += ["", f"[{section}]"]
        lines += [f"{name} = {_toml_value(value)}" for name, value in values.items()]
    return "\n".join(lines).lstrip("\n") + "\n"
