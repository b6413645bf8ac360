"""Training checkpoints: what they hold, how they are written, and how one is exported.

A checkpoint is one `torch.save`d dict: format and version, the resolved config, the step, the
generator's and critic's state dicts, both optimisers' states, the RNG states of every process
(torch CPU, CUDA, and the trainer's noise generator), the world size, the best dev score so far,
elapsed training time, and the dataset's normalisation statistics, so that export needs nothing
but the checkpoint. It is written to a temporary file and renamed, so a crash never leaves a
half-written `last.pt`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from gesticulate_trainer.config import Config, config_from_dict
from gesticulate_trainer.export import NormStats, Provenance, export_generator
from gesticulate_trainer.model import Generator

CHECKPOINT_FORMAT = "gesticulate-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable or of another format; the message names the file."""


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **state}, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path) -> dict[str, Any]:
    if not Path(path).is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # noqa: BLE001 - torch raises many kinds for a bad file
        raise CheckpointError(f"{path}: not a readable checkpoint ({error})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not a gesticulate training checkpoint")
    if state.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{path}: checkpoint version {state.get('version')} is not supported")
    return state


def checkpoint_config(state: dict[str, Any], path: Path | str = "checkpoint") -> Config:
    return config_from_dict(state["config"], str(path))


def generator_from_checkpoint(state: dict[str, Any], path: Path | str = "checkpoint") -> Generator:
    """The checkpoint's generator, in eval mode, on the CPU."""
    config = checkpoint_config(state, path)
    model = Generator(config.generator_config())
    model.load_state_dict(state["generator"])
    model.set_constant_dims(constant_dims(state))
    return model.eval()


def constant_dims(state: dict[str, Any]) -> list[int]:
    """The constant motion dims a checkpoint was trained with (none before they were kept)."""
    return [int(d) for d in state.get("stats", {}).get("motion_constant", [])]


def norm_stats(state: dict[str, Any]) -> NormStats:
    s = state["stats"]
    return NormStats(
        audio_mean=list(s["audio_mean"]),
        audio_std=list(s["audio_std"]),
        motion_mean=list(s["motion_mean"]),
        motion_std=list(s["motion_std"]),
    )


def export_checkpoint(
    path: Path,
    out_dir: Path,
    name: str,
    dtype: str = "f32",
    evaluation: dict[str, Any] | None = None,
    note: str = "",
) -> dict[str, Path]:
    """Exports a checkpoint's generator through `export.export_generator` (docs/DESIGN.md 7)."""
    state = load_checkpoint(path)
    model = generator_from_checkpoint(state, path)
    config = checkpoint_config(state, path)
    provenance = Provenance(
        kind="trained-baseline" if config.train.objective != "wgan" else "trained",
        corpus=state.get("corpus"),
        steps=int(state["step"]),
        evaluation=evaluation or {},
        note=note
        or (
            f"objective {config.train.objective}, {state['step']} steps, "
            f"{state.get('elapsed_s', 0.0) / 60:.1f} min of training"
        ),
    )
    return export_generator(model, norm_stats(state), provenance, out_dir, name, dtype=dtype)


def export_critic(path: Path, out_dir: Path, name: str, dtype: str = "f16") -> Path:
    """The checkpoint's critic as `out_dir/NAME.critic.safetensors` (its state dict in `dtype`),
    so that a later run can go on from the trained pair (`train.init_generator` with the
    generator's export, `train.init_critic` with this) without a fresh critic's warm-up."""
    from safetensors.torch import save_file

    state = load_checkpoint(path)
    if state.get("critic") is None:
        raise CheckpointError(f"{path}: has no critic (a baseline run)")
    torch_dtype = {"f32": torch.float32, "f16": torch.float16}[dtype]
    tensors = {k: v.detach().to(torch_dtype).contiguous() for k, v in state["critic"].items()}
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.critic.safetensors"
    save_file(tensors, str(target), metadata={"step": str(state["step"])})
    return target
