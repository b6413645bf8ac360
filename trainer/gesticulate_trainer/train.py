"""The training loop: WGAN-GP (the paper) or the deterministic L1/MSE baseline.

One step is one generator update. For the WGAN it is preceded by `n_critic` critic updates,
each on a fresh batch of windows; the generator then trains on the last of those batches (the
authors' code updates the generator every n_critic-th batch, which is the same schedule).

Windows are `chunk_frames` long and never cross files. Their seed poses are teacher-forced as
in the authors' code: the seed is the ground truth's own first `seed_frames` frames (what the
previous chunk would have ended with), zeros after them. A fraction of windows
(`first_chunk_fraction`) instead starts at a file start with an all-zero seed, as the first
chunk of a synthesis does, and gets no continuity loss.

The critic judges fakes from the generator in the mode the exported model runs in (eval mode,
no dropout; `train.fake_mode = "train"` restores the authors' train-mode fakes), and the
generator's adversarial loss is taken on eval-mode fakes too. Constant motion dimensions (the
dataset's `motion_constant`) are pinned to 0 in normalised units, i.e. to the mean
(`Generator.set_constant_dims`). Motion is scaled per `data.motion_scale` (`scaling`); a run
that starts from an export trained with another scaling folds the difference into its weights.

best.pt is the checkpoint with the highest `dev_fair_sum`: the fixed-bandwidth KDE (against
the re-sampled corpus generator, `evaluate.FairReference`) summed over rotations, positions and
velocities of one dev generation.

Reproducibility: which windows a step uses is a pure function of (seed, step, critic
iteration), and all other randomness (z, gradient-penalty alphas, dropout) comes from RNGs whose
states the checkpoint holds, so `--resume` continues bit for bit on the CPU.

Data parallel: under `torchrun --nproc_per_node N` every process takes its 1/N slice of each
global batch, and the generator and critic are wrapped in DistributedDataParallel (gloo on CPU,
nccl on CUDA), which averages gradients so the replicas stay identical. Only rank 0 logs,
evaluates and writes checkpoints.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from gesticulate_trainer import losses, motion_stats, scaling
from gesticulate_trainer.augment import ProsodyAugment
from gesticulate_trainer.checkpoint import load_checkpoint, save_checkpoint
from gesticulate_trainer.config import Config, to_toml
from gesticulate_trainer.dataset import Split, Stats, load_split, load_stats
from gesticulate_trainer.export import load_exported
from gesticulate_trainer.model import Critic, Generator, parameter_count
from gesticulate_trainer.skeleton import FPS
from gesticulate_trainer.synth.prosody import analyse
from gesticulate_trainer.synthesis import with_seed_frames


class TrainError(ValueError):
    """A run cannot start (bad dataset, mismatched resume); the message says why."""


@dataclass(frozen=True)
class Distributed:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def enabled(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def distributed_from_env() -> Distributed:
    """Rank and world size as torchrun sets them (RANK, WORLD_SIZE, LOCAL_RANK)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    return Distributed(
        rank=int(os.environ.get("RANK", "0")),
        world_size=world,
        local_rank=int(os.environ.get("LOCAL_RANK", "0")),
    )


def pick_device(name: str, dist_info: Distributed) -> torch.device:
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and dist_info.enabled:
        name = f"cuda:{dist_info.local_rank}"
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise TrainError(f"train.device is {name!r} but CUDA is not available")
    return device


class WindowSampler:
    """Training windows of one split: normalised audio and motion, and where windows may start."""

    def __init__(
        self,
        split: Split,
        stats: Stats,
        features: int,
        chunk_frames: int,
        rest_frames: int = 0,
        augment: ProsodyAugment | None = None,
    ) -> None:
        self.chunk_frames = chunk_frames
        self.augment = augment if augment is not None and augment.active else None
        self.audio_mean = torch.from_numpy(stats.audio_mean[:features].astype(np.float32))
        self.audio_std = torch.from_numpy(stats.audio_std[:features].astype(np.float32))
        raw = torch.from_numpy(np.ascontiguousarray(split.audio[:, :features], dtype=np.float32))
        # Raw features are kept when windows are augmented (before normalising), else normalised.
        self.audio = raw if self.augment else (raw - self.audio_mean) / self.audio_std
        motion = (split.motion - stats.motion_mean) / stats.motion_std
        self.motion = torch.from_numpy(np.ascontiguousarray(motion, dtype=np.float32))
        starts, file_starts = [], []
        for i in range(len(split.file_ids)):
            a, b = int(split.offsets[i]), int(split.offsets[i + 1])
            if b - a >= chunk_frames:
                starts.append(np.arange(a, b - chunk_frames + 1))
                file_starts.append(a)
        if not starts:
            raise TrainError(f"no file of the training split has {chunk_frames} frames or more")
        self.starts = np.concatenate(starts)
        self.file_starts = np.array(file_starts, dtype=np.int64)
        self.rest = torch.from_numpy(rest_mask(split, rest_frames))

    def batch(
        self, seed: int, step: int, iteration: int, size: int, first_fraction: float, part: slice
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(audio, motion, is_first, rest) of the `part` slice of a global batch of `size`
        windows, a pure function of (seed, step, iteration); `rest` is `rest_mask` per frame."""
        rng = np.random.default_rng([seed, step, iteration])
        first = rng.random(size) < first_fraction
        starts = np.where(
            first,
            self.file_starts[rng.integers(0, len(self.file_starts), size)],
            self.starts[rng.integers(0, len(self.starts), size)],
        )[part]
        index = torch.from_numpy(starts[:, None] + np.arange(self.chunk_frames)[None, :])
        audio = self.audio[index]
        if self.augment is not None:
            audio = self.augment.apply(audio, rng)
            audio = (audio - self.audio_mean) / self.audio_std
        return (
            audio,
            self.motion[index],
            torch.from_numpy(first[part]),
            self.rest[index],
        )


def rest_mask(split: Split, rest_frames: int) -> np.ndarray:
    """(frames,) True where a frame comes at least `rest_frames` frames after the last speech
    of its file (speech as `motion_stats` finds it), or with no speech before it in its file;
    all False when `rest_frames` is 0. Unlike the evaluation's silence it looks back only,
    as a generator can (through its seed and its window's audio)."""
    out = np.zeros(split.frames, dtype=bool)
    if rest_frames <= 0:
        return out
    for i in range(len(split.file_ids)):
        a, b = int(split.offsets[i]), int(split.offsets[i + 1])
        speech = analyse(split.audio[a:b]).speech
        last = np.where(speech, np.arange(b - a), -1)
        last = np.maximum.accumulate(last)
        out[a:b] = (last < 0) | (np.arange(b - a) - last >= rest_frames)
    return out


class SpeedFrames:
    """What the speed-distribution loss needs of the dataset: normalised motion back to
    rotation vectors, and which frames are voiced (`voiced_fraction` >= 0.5, as the evaluation
    counts them; every frame is one group when the features leave voicing out)."""

    # Under the squared step (cm^2): keeps the gradient finite where the effectors hold still.
    FLOOR_CM2 = 1e-6

    def __init__(
        self,
        stats: Stats,
        features: list[str],
        device: torch.device,
        position_bins: torch.Tensor | None = None,
        per_effector: bool = False,
    ) -> None:
        # Each effector's speed in a group of its own (hands and head apart) instead of the
        # fastest one's: the fastest-effector speed cannot tell a one-handed stroke with the
        # other hand at rest from both hands moving half as fast.
        self.per_effector = per_effector
        # (frames - 1,) group of each speed frame by its place in the window; None: one group.
        self.position_bins = None if position_bins is None else position_bins.to(device)
        self.bin_count = 1 if position_bins is None else int(position_bins.max()) + 1
        self.mean = torch.from_numpy(stats.motion_mean.astype(np.float32)).to(device)
        self.std = torch.from_numpy(stats.motion_std.astype(np.float32)).to(device)
        self.voiced_col = features.index("voiced_fraction") if "voiced_fraction" in features else -1
        if self.voiced_col >= 0:
            self.voiced_mean = float(stats.audio_mean[self.voiced_col])
            self.voiced_std = float(stats.audio_std[self.voiced_col])

    def speeds(self, motion: torch.Tensor) -> torch.Tensor:
        """(B, frames - 1) effector speed in cm/s of normalised motion (B, frames, dims), or
        (B, frames - 1, 3) each effector's with `per_effector`."""
        rotvecs = motion * self.std + self.mean
        if self.per_effector:
            return motion_stats.effector_speeds_torch(rotvecs, self.FLOOR_CM2)
        return motion_stats.effector_speed_torch(rotvecs, self.FLOOR_CM2)

    def groups(self, audio: torch.Tensor, rest: torch.Tensor | None = None) -> torch.Tensor:
        """(B, frames - 1) group of each speed frame: voiced speech, the other frames, and
        frames where `rest` (B, frames) is true as a class of their own, each split by
        position in the window when position bins are set; (B, frames - 1, 3) with
        `per_effector`, each effector's frames a group of their own."""
        if self.voiced_col >= 0:
            voiced = audio[:, 1:, self.voiced_col] * self.voiced_std + self.voiced_mean >= 0.5
        else:
            voiced = torch.zeros(
                audio.shape[:1] + (audio.shape[1] - 1,), dtype=torch.bool, device=audio.device
            )
        groups = voiced.long()
        if rest is not None:
            groups = torch.where(rest[:, 1:].to(groups.device), 2, groups)
        if self.position_bins is not None:
            groups = groups * self.bin_count + self.position_bins[None, : groups.shape[1]]
        if self.per_effector:
            count = len(motion_stats.EFFECTOR_POINTS)
            groups = groups[..., None] * count + torch.arange(count, device=groups.device)
        return groups

    def sorted_speeds(
        self,
        fake: torch.Tensor,
        real: torch.Tensor,
        audio: torch.Tensor,
        rest: torch.Tensor | None = None,
    ) -> losses.SortedSpeeds:
        """The fake and the real windows' effector speeds sorted within each of `groups`'
        groups, what the speed-distribution and speed-tail losses compare."""
        with torch.no_grad():
            real_speed = self.speeds(real)
        return losses.sorted_by_group(self.speeds(fake), real_speed, self.groups(audio, rest))

    def loss(
        self,
        fake: torch.Tensor,
        real: torch.Tensor,
        audio: torch.Tensor,
        rest: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The speed-distribution loss of a batch; frames where `rest` (B, frames) is true
        form a class of their own beside voiced speech and the other frames."""
        return losses.log_speed_distance(self.sorted_speeds(fake, real, audio, rest))

    @staticmethod
    def position_bins(chunk_frames: int, seed_frames: int, bins: int) -> torch.Tensor | None:
        """(chunk_frames - 1,) bin of each speed frame (frame j's speed is from frame j to
        j + 1): with 2 or more bins, the two steps into frames `seed_frames` and
        `seed_frames + 1` (the seam) are bin 0, and the other steps fall into `bins - 1`
        contiguous runs of (nearly) equal length in window order; None for one bin."""
        if bins <= 1:
            return None
        steps = chunk_frames - 1
        seam = {seed_frames - 1, seed_frames}
        others = [j for j in range(steps) if j not in seam]
        out = torch.zeros(steps, dtype=torch.long)
        for b, run in enumerate(np.array_split(np.array(others), bins - 1)):
            out[torch.from_numpy(run)] = b + 1
        return out


def seed_poses(motion: torch.Tensor, is_first: torch.Tensor, seed_frames: int) -> torch.Tensor:
    """Teacher-forced seeds: the first `seed_frames` frames of the target, zeros after; all
    zero for first-chunk windows."""
    seed = torch.zeros_like(motion)
    seed[:, :seed_frames] = motion[:, :seed_frames]
    seed[is_first.to(motion.device)] = 0.0
    return seed


def rng_state(noise: torch.Generator) -> dict[str, Any]:
    state: dict[str, Any] = {"torch": torch.get_rng_state(), "noise": noise.get_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any], noise: torch.Generator) -> None:
    torch.set_rng_state(state["torch"])
    noise.set_state(state["noise"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


BEST_METRIC = "dev_fair_sum"


def init_from_export(
    generator: Generator, manifest_path: Path, motion_std: np.ndarray | None = None
) -> bool:
    """Loads an export's generator weights into `generator` (train.init_generator): the same
    in every process, so data-parallel replicas start identical. With `motion_std` (this run's
    motion scale) and an export scaled otherwise, folds the change of scale into the weights
    (`scaling.fold_motion_scale`); returns whether it did."""
    try:
        exported, manifest = load_exported(manifest_path)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise TrainError(f"train.init_generator: cannot read {manifest_path}: {error}") from error
    # Dropout, the overlap and the hop are training or synthesis choices, not shapes: a
    # fine-tuning run may change them.
    own = generator.config
    choices = {"dropout": own.dropout, "overlap": own.overlap, "hop_frames": own.hop_frames}
    if replace(exported.config, **choices) != own:
        raise TrainError(
            f"train.init_generator: {manifest_path} has architecture {exported.config}, "
            f"this run's model section gives {generator.config}"
        )
    generator.load_state_dict(exported.state_dict())
    if motion_std is None:
        return False
    old = np.asarray(manifest["motion"]["std"], dtype=np.float64)
    if old.shape == motion_std.shape and np.allclose(old, motion_std, rtol=1e-6, atol=0.0):
        return False
    scaling.fold_motion_scale(generator, old, motion_std)
    return True


def init_critic(critic: Critic, path: Path) -> None:
    """Loads a critic exported with `train --export --critic-dir` (train.init_critic); its
    architecture (and the motion scale it was trained on) must be this run's."""
    from safetensors.torch import load_file

    try:
        tensors = load_file(str(path))
    except (OSError, ValueError) as error:
        raise TrainError(f"train.init_critic: cannot read {path}: {error}") from error
    own = critic.state_dict()
    if set(tensors) != set(own) or any(tensors[k].shape != own[k].shape for k in own):
        raise TrainError(
            f"train.init_critic: {path} is a critic of another architecture than this run's "
            "model section gives"
        )
    critic.load_state_dict({k: v.to(own[k].dtype) for k, v in tensors.items()})


def describe_corpus(dataset: Path) -> str:
    """What the dataset was prepared from, for the manifest's provenance, naming no absolute
    path: the synthetic corpus' generator settings when `prepare` read one, else folder names."""
    try:
        source = Path(json.loads((dataset / "summary.json").read_text())["input"])
    except (OSError, ValueError, KeyError):
        return f"dataset {dataset.name}"
    try:
        corpus = json.loads((source / "corpus.json").read_text())
        config, summary = corpus["config"], corpus["summary"]
        return (
            f"synthetic corpus ({corpus['generator']} v{corpus['generator_version']}, seed "
            f"{config['seed']}, {summary['minutes']} min, {summary['files']} files, "
            f"{config['takes']} takes per utterance)"
        )
    except (OSError, ValueError, KeyError):
        return f"corpus {source.name}"


class _TensorBoard:
    """SummaryWriter when tensorboard is installed, otherwise nothing."""

    def __init__(self, folder: Path | None) -> None:
        self.writer = None
        if folder is None:
            return
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            return
        self.writer = SummaryWriter(str(folder))

    def scalars(self, values: dict[str, float], step: int) -> None:
        if self.writer is not None:
            for key, value in values.items():
                self.writer.add_scalar(key, value, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


class Trainer:
    """Holds the models, optimisers and RNGs of one process of a run."""

    def __init__(
        self,
        config: Config,
        run_dir: Path,
        dist_info: Distributed | None = None,
        progress: bool = True,
        tensorboard: bool = True,
    ) -> None:
        self.config = config
        self.run_dir = Path(run_dir)
        self.dist = dist_info or Distributed()
        self.progress = progress and self.dist.is_main
        t = config.train
        if t.batch_size % self.dist.world_size:
            raise TrainError(
                f"train.batch_size {t.batch_size} is not divisible by {self.dist.world_size} "
                "processes"
            )
        if t.threads > 0:
            torch.set_num_threads(t.threads)
        self.device = pick_device(t.device, self.dist)
        if self.device.type == "cuda":
            torch.cuda.set_device(self.device)  # nccl collectives use the current device
        dataset = Path(config.data.dataset)
        if not config.data.dataset:
            raise TrainError("no dataset: give --dataset DIR or set data.dataset")
        stats = load_stats(dataset)
        self.stats = replace(
            stats,
            motion_std=scaling.motion_scales(
                stats.motion_std, stats.motion_constant, config.data.motion_scale
            ),
        )
        self.features = len(config.data.features)
        if list(self.stats.audio_feature_names[: self.features]) != list(config.data.features):
            raise TrainError(
                f"{dataset}: has features {list(self.stats.audio_feature_names)}, "
                f"the config wants {config.data.features}"
            )
        self.train_split = load_split(dataset, "train")
        self.dev_split = load_split(dataset, "dev")
        # Self-seeded windows need the chunk before them too: the sampler then draws windows of
        # one chunk plus one hop, the previous chunk and the chunk trained on overlapping by the
        # seed frames, as they do in synthesis.
        m = config.model
        self.hop = config.generator_config().hop
        self.sampler = WindowSampler(
            self.train_split,
            self.stats,
            self.features,
            m.chunk_frames + (self.hop if t.self_seed_fraction > 0 else 0),
            rest_frames=int(round(t.speed_rest_s * FPS)),
            augment=ProsodyAugment(
                gain_db=t.augment_gain_db,
                noise_floor_db=t.augment_noise_floor_db,
                f0_shift_semitones=t.augment_f0_shift_semitones,
                f0_spread=t.augment_f0_spread,
            ),
        )
        self.wgan = t.objective == "wgan"
        self._speed_frames = SpeedFrames(
            self.stats,
            list(config.data.features),
            self.device,
            SpeedFrames.position_bins(m.chunk_frames, m.seed_frames, t.speed_position_bins),
            per_effector=t.speed_per_effector,
        )

        torch.manual_seed(t.seed)  # identical initial weights in every process
        self.generator = Generator(config.generator_config())
        if t.init_generator:
            init_from_export(
                self.generator, Path(t.init_generator), self.stats.motion_std.astype(np.float64)
            )
        self.generator.set_constant_dims(self.stats.motion_constant)
        self.generator.to(self.device)
        self.critic = Critic(config.critic_config()).to(self.device) if self.wgan else None
        if t.init_critic:
            if self.critic is None:
                raise TrainError('train.init_critic needs train.objective = "wgan"')
            init_critic(self.critic, Path(t.init_critic))
        betas = (t.adam_beta1, t.adam_beta2)
        self.opt_g = torch.optim.Adam(self.generator.parameters(), lr=t.lr_generator, betas=betas)
        self.opt_c = (
            torch.optim.Adam(self.critic.parameters(), lr=t.lr_critic, betas=betas)
            if self.critic is not None
            else None
        )
        # Each process draws its own noise, alphas and dropout masks.
        torch.manual_seed(t.seed * 1000 + 1 + self.dist.rank)
        if self.device.type == "cuda":
            torch.cuda.manual_seed(t.seed * 1000 + 1 + self.dist.rank)
        self.noise = torch.Generator().manual_seed(t.seed * 1000 + 500 + self.dist.rank)

        self.g_model: nn.Module = self.generator
        self.c_model: nn.Module | None = self.critic
        if self.dist.enabled:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.g_model = DistributedDataParallel(self.generator, device_ids=ids)
            if self.critic is not None:
                self.c_model = DistributedDataParallel(self.critic, device_ids=ids)

        self.step = 0
        self.elapsed_s = 0.0
        self.best: dict[str, Any] = {"metric": BEST_METRIC, "value": None, "step": None}
        self.corpus = describe_corpus(dataset)
        self.fair: Any = None  # evaluate.FairReference of the dev split, built at first use

    # -- one step -------------------------------------------------------------------------

    def _batch(
        self, iteration: int
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(audio, real, is_first, seed, rest) of this process's part of a training batch."""
        t, m = self.config.train, self.config.model
        per = t.batch_size // self.dist.world_size
        part = slice(self.dist.rank * per, (self.dist.rank + 1) * per)
        audio, motion, first, rest = self.sampler.batch(
            t.seed, self.step, iteration, t.batch_size, t.first_chunk_fraction, part
        )
        audio, motion, first = audio.to(self.device), motion.to(self.device), first.to(self.device)
        rest = rest.to(self.device)
        if t.self_seed_fraction <= 0:
            return audio, motion, first, seed_poses(motion, first, m.seed_frames), rest
        return self._self_seeded(iteration, audio, motion, first, rest)

    def _self_seeded(
        self,
        iteration: int,
        audio: torch.Tensor,
        motion: torch.Tensor,
        first: torch.Tensor,
        rest: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """From windows of a chunk plus a hop: the last chunk of each window, seeded with the
        ground truth or, for a `train.self_seed_fraction` of them, with the generator's own
        output for the chunk before (as synthesis chains chunks); a first-chunk window keeps
        its start (zero seed)."""
        t, m = self.config.train, self.config.model
        frames, s = m.chunk_frames, m.seed_frames

        def last_chunk(x: torch.Tensor) -> torch.Tensor:
            keep_start = first.view(-1, *([1] * (x.dim() - 1)))
            return torch.where(keep_start, x[:, :frames], x[:, self.hop :])

        cur_audio, real = last_chunk(audio), last_chunk(motion)
        seed = seed_poses(real, first, s)
        rng = np.random.default_rng([t.seed, self.step, iteration, 1])
        own = torch.from_numpy(rng.random(len(real)) < t.self_seed_fraction).to(first.device)
        own &= ~first
        if own.any():
            with torch.no_grad():
                previous = self.g_model(
                    audio[own, :frames],
                    self._noise(int(own.sum())),
                    seed_poses(motion[own, :frames], torch.zeros_like(first[own]), s),
                )
            seed[own, :s] = previous[:, self.hop : self.hop + s]
        return cur_audio, real, first, seed, last_chunk(rest)

    def _live_consistency(
        self,
        audio: torch.Tensor,
        z: torch.Tensor,
        seed: torch.Tensor,
        first: torch.Tensor,
        fake: torch.Tensor,
    ) -> torch.Tensor:
        """The live-consistency loss of this step's fakes: each window is also generated with
        only its first `heard` frames of audio (a random count per window, the rest at the
        normalised mean 0), and compared with `fake` on the frames the live mode would show."""
        t, m = self.config.train, self.config.model
        frames, lookahead = m.chunk_frames, t.live_lookahead_frames
        rng = np.random.default_rng([t.seed, self.step, 2])
        heard = torch.from_numpy(rng.integers(m.seed_frames + lookahead + 1, frames, len(fake))).to(
            audio.device
        )
        index = torch.arange(frames, device=audio.device)[None, :]
        cut = torch.where((index < heard[:, None])[..., None], audio, torch.zeros_like(audio))
        live = self._shown(self.g_model(cut, z, seed), seed, first)
        return losses.live_consistency_loss(fake, live, index < (heard - lookahead)[:, None])

    def _shown(self, fake: torch.Tensor, seed: torch.Tensor, first: torch.Tensor) -> torch.Tensor:
        """Generated windows as synthesis shows them (`model.overlap`)."""
        m = self.config.model
        if m.overlap != "seed":
            return fake
        return with_seed_frames(fake, seed, first, m.seed_frames)

    def _noise(self, batch: int) -> torch.Tensor:
        return torch.randn(batch, self.config.model.noise_dim, generator=self.noise).to(self.device)

    def train_step(self) -> dict[str, float]:
        t, s = self.config.train, self.config.model.seed_frames
        # Fakes in the mode the exported model runs in (eval: no dropout), unless configured
        # otherwise; the baseline always trains in train mode (dropout as configured).
        self.generator.train(not self.wgan or t.fake_mode == "train")
        out: dict[str, float] = {}
        if self.wgan:
            assert self.critic is not None and self.c_model is not None and self.opt_c is not None
            self.critic.train()
            # A fresh critic against a trained generator (fine-tuning) first catches up: extra
            # critic-only updates before the run's first generator update.
            warmup = t.critic_warmup if self.step == 0 else 0
            for i in range(warmup + t.n_critic):
                audio, real, first, seed, rest = self._batch(
                    i - warmup if i >= warmup else t.n_critic + i
                )
                with torch.no_grad():
                    fake = self._shown(
                        self.g_model(audio, self._noise(len(real)), seed), seed, first
                    )
                alpha = losses.interpolation_alpha(len(real), t.gp_alpha, self.noise, self.device)
                c = losses.critic_losses(
                    self.c_model,
                    audio,
                    real,
                    fake,
                    alpha,
                    t.lambda_gp,
                    separate=t.gp_forward == "separate" and not self.dist.enabled,
                    gp_batch=t.gp_batch,
                )
                self.opt_c.zero_grad(set_to_none=True)
                c["loss"].backward()
                self.opt_c.step()
            out.update(
                loss_critic=c["loss"].item(),
                wasserstein=c["wasserstein"].item(),
                gradient_penalty=c["gradient_penalty"].item(),
            )
            self.critic.requires_grad_(False)
            z = self._noise(len(real))
            raw = self.g_model(audio, z, seed)
            fake = self._shown(raw, seed, first)
            # The bare critic, not its DDP wrapper: no critic gradients to reduce here.
            adversarial = losses.generator_adversarial_loss(self.critic(audio, fake))
            self.critic.requires_grad_(True)
        else:
            audio, real, first, seed, rest = self._batch(0)
            z = torch.zeros(len(real), self.config.model.noise_dim, device=self.device)
            raw = self.g_model(audio, z, seed)
            fake = self._shown(raw, seed, first)
            adversarial = losses.reconstruction_loss(fake, real, t.objective)
        # On the generator's own seed frames: with overlap = "seed" they are not shown, but
        # keeping them on the seed keeps the recurrence's start where the seed is.
        continuity = losses.continuity_loss(raw, seed, s, mask=~first)
        loss_g = adversarial + t.lambda_continuity * continuity
        if t.lambda_speed > 0 or t.lambda_speed_tail > 0:
            # `rest` is all false unless train.speed_rest_s is set (rest_mask).
            pairs = self._speed_frames.sorted_speeds(fake, real, audio, rest)
            if t.lambda_speed > 0:
                speed = losses.log_speed_distance(pairs)
                loss_g = loss_g + t.lambda_speed * speed
                out["speed"] = speed.item()
            if t.lambda_speed_tail > 0:
                tail = losses.speed_tail_distance(pairs, t.speed_tail_quantile)
                loss_g = loss_g + t.lambda_speed_tail * tail
                out["speed_tail"] = tail.item()
        if t.lambda_seam > 0:
            seam = losses.seam_loss(fake, real, s)
            loss_g = loss_g + t.lambda_seam * seam
            out["seam"] = seam.item()
        if t.lambda_live > 0:
            live = self._live_consistency(audio, z, seed, first, fake)
            loss_g = loss_g + t.lambda_live * live
            out["live"] = live.item()
        self.opt_g.zero_grad(set_to_none=True)
        loss_g.backward()
        self.opt_g.step()
        key = "adversarial" if self.wgan else t.objective
        out.update({"loss_generator": loss_g.item(), key: adversarial.item()})
        out["continuity"] = continuity.item()
        self.step += 1
        return out

    # -- checkpoints ------------------------------------------------------------------------

    def state(self, gather: bool = True) -> dict[str, Any]:
        """The checkpoint. With `gather` (call it on every process) it holds each process's RNG
        state; without, only this one's (enough to export or evaluate, not to resume DDP)."""
        mine = rng_state(self.noise)
        if gather and self.dist.enabled:
            states: list[Any] = [None] * self.dist.world_size
            dist.all_gather_object(states, mine)
        else:
            states = [mine]
        return {
            "config": self.config.to_dict(),
            "step": self.step,
            "elapsed_s": self.elapsed_s,
            "generator": self.generator.state_dict(),
            "critic": self.critic.state_dict() if self.critic is not None else None,
            "opt_generator": self.opt_g.state_dict(),
            "opt_critic": self.opt_c.state_dict() if self.opt_c is not None else None,
            "rng": states,
            "world_size": self.dist.world_size,
            "best": dict(self.best),
            "corpus": self.corpus,
            "stats": {
                "audio_feature_names": list(self.config.data.features),
                "audio_mean": self.stats.audio_mean[: self.features].tolist(),
                "audio_std": self.stats.audio_std[: self.features].tolist(),
                "motion_mean": self.stats.motion_mean.tolist(),
                "motion_std": self.stats.motion_std.tolist(),
                "motion_constant": list(self.stats.motion_constant),
            },
        }

    def save(self, name: str, state: dict[str, Any] | None = None) -> None:
        state = state if state is not None else self.state()
        if self.dist.is_main:
            save_checkpoint(self.run_dir / name, state)

    def restore(self, path: Path) -> None:
        state = load_checkpoint(path)
        if (state["critic"] is None) != (self.critic is None):
            raise TrainError(
                f"{path}: was trained with another objective than {self.config.train.objective}"
            )
        self.generator.load_state_dict(state["generator"])
        self.opt_g.load_state_dict(state["opt_generator"])
        if self.critic is not None and self.opt_c is not None:
            self.critic.load_state_dict(state["critic"])
            self.opt_c.load_state_dict(state["opt_critic"])
        self.step = int(state["step"])
        self.elapsed_s = float(state.get("elapsed_s", 0.0))
        self.best = dict(state["best"])
        if self.best.get("metric") != BEST_METRIC:  # a run from before the fair protocol
            self.best = {"metric": BEST_METRIC, "value": None, "step": None}
        if state["world_size"] == self.dist.world_size == len(state["rng"]):
            set_rng_state(state["rng"][self.dist.rank], self.noise)
        elif self.dist.is_main:
            print(
                f"{path}: saved by {state['world_size']} processes, resumed by "
                f"{self.dist.world_size}: the run continues but not bit for bit"
            )

    # -- evaluation -------------------------------------------------------------------------

    def evaluate_dev(self) -> dict[str, float]:
        """The periodic dev-set KDE (one generation, fixed noise); rank 0 only."""
        from gesticulate_trainer.evaluate import FairReference, dev_scores

        if self.fair is None and self.dev_split.file_ids:
            # One generation of the reference suffices to choose the bandwidths.
            self.fair = FairReference.build(
                self.dev_split,
                self.stats.motion_constant,
                self.config,
                self.config.eval.dev_max_files,
                generations=1,
            )
        return dev_scores(
            self.generator, self.dev_split, self.stats, self.config, self.device, self.fair
        )

    # -- the loop ---------------------------------------------------------------------------

    def _should_stop(self, elapsed_s: float) -> bool:
        limit = self.config.train.max_minutes
        if limit <= 0:
            return False
        stop = torch.tensor(
            [1.0 if elapsed_s >= 60.0 * limit else 0.0],
            device=self.device,  # nccl broadcasts CUDA tensors only
        )
        if self.dist.enabled:
            dist.broadcast(stop, 0)  # every process stops at the same step
        return bool(stop.item())

    def run(self) -> dict[str, Any]:
        """Trains to `train.steps` (or the time limit); returns a summary."""
        t = self.config.train
        main = self.dist.is_main
        if main:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            (self.run_dir / "config.toml").write_text(
                to_toml(self.config, "Resolved configuration of this run (gesticulate-train).")
            )
        board = _TensorBoard(self.run_dir / "tensorboard" if main else None)
        log = (self.run_dir / "log.jsonl").open("a") if main else None
        bar = tqdm(
            total=t.steps, initial=self.step, desc="train", unit="step", disable=not self.progress
        )
        started = time.monotonic()
        elapsed_at_start = self.elapsed_s
        first_step = self.step
        last: dict[str, float] = {}
        window: dict[str, float] = {}
        window_steps = 0
        evaluated_at = self.step
        try:
            while self.step < t.steps:
                if self._should_stop(elapsed_at_start + time.monotonic() - started):
                    break
                values = self.train_step()
                for key, value in values.items():
                    window[key] = window.get(key, 0.0) + value
                window_steps += 1
                bar.update(1)
                bar.set_postfix({k: f"{v:.3g}" for k, v in values.items()}, refresh=False)
                if main and (self.step % t.log_every == 0 or self.step == t.steps):
                    # Means over the steps since the last record: single steps are noisy.
                    last = {k: v / window_steps for k, v in window.items()}
                    window, window_steps = {}, 0
                    self.elapsed_s = elapsed_at_start + time.monotonic() - started
                    record = {"kind": "train", "step": self.step, "time_s": self.elapsed_s, **last}
                    assert log is not None
                    log.write(json.dumps(record) + "\n")
                    log.flush()
                    board.scalars({f"train/{k}": v for k, v in last.items()}, self.step)
                if self.step % t.eval_every == 0 or self.step == t.steps:
                    self._evaluate(board, log)
                    evaluated_at = self.step
                if self.step % t.checkpoint_every == 0:
                    self.elapsed_s = elapsed_at_start + time.monotonic() - started
                    self.save("last.pt")
            if self.step != evaluated_at:  # stopped by the time limit between evaluations
                self._evaluate(board, log)
        finally:
            bar.close()
            board.close()
        self.elapsed_s = elapsed_at_start + time.monotonic() - started
        self.save("last.pt")
        steps_done = self.step - first_step
        summary = {
            "step": self.step,
            "steps_this_run": steps_done,
            "seconds_this_run": time.monotonic() - started,
            "steps_per_s": steps_done / max(time.monotonic() - started, 1e-9),
            "best": self.best,
            "last": last,
            "parameters_generator": parameter_count(self.generator),
        }
        if log is not None:
            log.write(json.dumps({"kind": "summary", **summary}) + "\n")
            log.close()
        return summary

    def _evaluate(self, board: _TensorBoard, log: Any) -> None:
        if not self.dist.is_main:
            if self.dist.enabled:
                dist.barrier()
            return
        scores = self.evaluate_dev()
        record = {"kind": "dev", "step": self.step, **scores}
        log.write(json.dumps(record) + "\n")
        log.flush()
        board.scalars({f"dev/{k}": v for k, v in scores.items()}, self.step)
        value = scores.get(BEST_METRIC)
        improved = value is not None and np.isfinite(value)
        improved = improved and (self.best["value"] is None or value > self.best["value"])
        if improved:
            self.best = {"metric": BEST_METRIC, "value": float(value), "step": self.step}
        if self.dist.enabled:
            dist.barrier()
        if improved:
            # Only rank 0 writes best.pt, with its own RNG state only: it is for export and
            # evaluation; runs resume from last.pt.
            save_checkpoint(self.run_dir / "best.pt", self.state(gather=False))


def train(
    config: Config,
    run_dir: Path,
    resume: Path | None = None,
    progress: bool = True,
    dist_info: Distributed | None = None,
) -> dict[str, Any]:
    """Runs (or resumes) training; under torchrun sets up the process group itself."""
    dist_info = dist_info or distributed_from_env()
    own_group = dist_info.enabled and not dist.is_initialized()
    if own_group:
        device = pick_device(config.train.device, dist_info)
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    try:
        trainer = Trainer(config, run_dir, dist_info, progress=progress)
        if resume is not None:
            trainer.restore(resume)
        return trainer.run()
    finally:
        if own_group:
            dist.destroy_process_group()
