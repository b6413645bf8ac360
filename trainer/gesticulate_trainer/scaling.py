"""Motion scaling for training, and folding a change of scaling into a generator's weights.

The dataset stores per-dimension statistics. Standardising each of the 36 rotation numbers by
its own std (the authors' choice, `data.motion_scale = "dimension"`) makes one normalised unit
mean anything from a fraction of a degree (spine and head sway) to tens of degrees (the arms),
so the critic sees sub-degree sway as large motion and an arm hold barely differs from an arm
drift. The other modes share one scale per group of dimensions, the root mean square of the
group's stds: "joint" (the 3 numbers of a joint), "part" (torso: Spine, Spine1; head: Neck,
Head; each arm: shoulder, arm, forearm, hand) or "global" (all). Constant dimensions keep
scale 1 and take no part in their group's scale: the generator outputs 0 there (their mean).

The scales are the `std` that goes into the checkpoint and the export's manifest, so the Rust
side de-normalises (value * std + mean) without knowing which mode was used.

A generator trained with one scaling can be carried exactly to another (`fold_motion_scale`):
its normalised outputs and seed-pose inputs are linear in the scale, so the output layer's rows
and the first GRU's seed-pose input columns absorb the ratio.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from gesticulate_trainer.model import Generator
from gesticulate_trainer.skeleton import MODEL_JOINTS

JOINTS = MODEL_JOINTS
PARTS: dict[str, tuple[str, ...]] = {
    "torso": ("Spine", "Spine1"),
    "head": ("Neck", "Head"),
    "left_arm": ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"),
    "right_arm": ("RightShoulder", "RightArm", "RightForeArm", "RightHand"),
}


def _groups(mode: str, pose_dim: int) -> list[list[int]]:
    if mode == "dimension":
        return [[d] for d in range(pose_dim)]
    if mode == "global":
        return [list(range(pose_dim))]
    if pose_dim != 3 * len(JOINTS):
        raise ValueError(f"motion scale {mode!r} needs {3 * len(JOINTS)} dims, not {pose_dim}")
    if mode == "joint":
        return [[3 * j, 3 * j + 1, 3 * j + 2] for j in range(len(JOINTS))]
    if mode == "part":
        return [
            [3 * JOINTS.index(name) + k for name in names for k in range(3)]
            for names in PARTS.values()
        ]
    raise ValueError(f"unknown motion scale {mode!r}")


def motion_scales(std: Sequence[float], constant: Sequence[int], mode: str) -> np.ndarray:
    """The per-dimension scale (float32) for `mode`, from the dataset's per-dimension std."""
    std = np.asarray(std, dtype=np.float64)
    live = np.ones(len(std), dtype=bool)
    live[list(constant)] = False
    out = std.copy()
    for group in _groups(mode, len(std)):
        dims = [d for d in group if live[d]]
        if dims:
            out[dims] = np.sqrt(np.mean(std[dims] ** 2))
    out[~live] = 1.0
    return out.astype(np.float32)


@torch.no_grad()
def fold_motion_scale(
    generator: Generator, old_std: Sequence[float], new_std: Sequence[float]
) -> None:
    """Changes `generator` (trained with motion scale `old_std`) in place so that it computes the
    same motion in physical units under `new_std` (same mean): the output layer's rows times
    old / new, the first GRU's seed-pose input columns times new / old (both directions)."""
    old = torch.as_tensor(np.asarray(old_std, dtype=np.float64))
    new = torch.as_tensor(np.asarray(new_std, dtype=np.float64))
    if old.shape != new.shape or old.shape[0] != generator.config.pose_dim:
        raise ValueError("old and new scales must have one value per pose dimension")
    out = generator.out_net[-1]
    ratio = (old / new).to(out.weight.dtype)
    out.weight.mul_(ratio[:, None])
    out.bias.mul_(ratio)
    c = generator.config
    start = c.audio_out + c.noise_out
    for name in ("weight_ih_l0", "weight_ih_l0_reverse"):
        weight = getattr(generator.gru1, name)
        weight[:, start : start + c.pose_dim] *= (new / old).to(weight.dtype)[None, :]
