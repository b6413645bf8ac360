"""The losses of the WGAN-GP gesture model (docs/DESIGN.md 6) and of the deterministic baseline.

Sign conventions: the critic scores real motion high. Its loss is E[D(fake)] - E[D(real)] plus
lambda_gp times the gradient penalty; the Wasserstein estimate reported during training is the
negated first part, E[D(real)] - E[D(fake)], which should shrink as the generator improves. The
generator's adversarial loss is -E[D(fake)].

The continuity loss follows the authors' code: smooth L1 (Huber, delta 1) between the first
`seed_frames` generated frames and the seed, summed over frames and dimensions and averaged
over the batch, so it is on the scale of one chunk rather than one number.

The speed-distribution loss (not in the paper; `train.lambda_speed`, 0 by default) is a 1-D
Wasserstein distance between the fake and the real windows' per-frame effector speeds (the
evaluation's measure, `motion_stats.effector_speed_torch`: the fastest of the hand tips and the
head top), on a log scale and within each group of frames (voiced speech, the rest). The fakes
and the reals of a batch share their audio, so each group holds as many frames of both; sorting
each side pairs them quantile by quantile. It tells the generator how often the corpus holds
still, which a critic of short windows barely sees. With `train.speed_per_effector` each
effector's speeds (each hand tip, the head top) form groups of their own, so that a stroke of
one hand with the other at rest differs from both hands moving half as fast.

The seam loss (not in the paper; `train.lambda_seam`, 0 by default) compares the fakes'
accelerations around the first generated frames with the reals', dimension by dimension: the
generator copies its seed (the continuity loss) and then turns to its own motion, and without
it that turn was a jerk no critic of whole windows removed.

The speed-tail loss (not in the paper; `train.lambda_speed_tail`, 0 by default) is the same
pairing of sorted speeds restricted to each group's fastest frames (above the reals'
`train.speed_tail_quantile`), on a linear scale in metres per second: the log-scale loss
hardly weighs a stroke's peak, and a W1 on linear speeds over every quantile pulled the slow
frames into holds. This one only sees the strokes' peaks.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
import torch.nn.functional as F  # noqa: N812 - the usual name

CM_PER_M = 100.0

CriticFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def wasserstein_estimate(real_scores: torch.Tensor, fake_scores: torch.Tensor) -> torch.Tensor:
    """E[D(real)] - E[D(fake)]: the critic's estimate of the Wasserstein-1 distance."""
    return real_scores.mean() - fake_scores.mean()


def interpolation_alpha(
    batch: int, mode: str, generator: torch.Generator | None, device: torch.device
) -> torch.Tensor:
    """(batch, 1, 1) interpolation weights: one draw per sample ("sample") or one shared by the
    whole batch ("batch", as in the authors' code)."""
    if mode == "sample":
        alpha = torch.rand(batch, 1, 1, generator=generator)
    elif mode == "batch":
        alpha = torch.rand(1, 1, 1, generator=generator).expand(batch, 1, 1)
    else:
        raise ValueError(f"unknown gradient-penalty alpha mode {mode!r}")
    return alpha.to(device)


def penalty_from_gradients(gradients: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of (||grad||_2 - 1)^2, the norm taken over each whole sample."""
    return ((gradients.flatten(1).norm(2, dim=1) - 1.0) ** 2).mean()


def critic_losses(
    critic: CriticFn,
    audio: torch.Tensor,
    real: torch.Tensor,
    fake: torch.Tensor,
    alpha: torch.Tensor,
    lambda_gp: float,
    separate: bool = False,
    gp_batch: int = 0,
) -> dict[str, torch.Tensor]:
    """Critic loss with gradient penalty on motion interpolated between `real` and `fake`.

    Joint (`separate=False`): real, fake and interpolated motion go through the critic as one
    batch (one forward pass, so a DistributedDataParallel critic sees exactly one forward per
    backward). Separate: real and fake in one forward, the interpolates in their own, so the
    penalty's double backward runs over the interpolates' rows only; the critic scores each
    sample independently (LayerNorm, no BatchNorm), so both give the same loss. `gp_batch` > 0
    takes the penalty on the first `gp_batch` interpolates only (a cheaper, noisier estimate).
    Returns "loss" (to minimise), "wasserstein" and "gradient_penalty".
    """
    batch = real.shape[0]
    k = batch if gp_batch <= 0 else min(gp_batch, batch)
    interpolated = (alpha[:k] * real[:k] + (1.0 - alpha[:k]) * fake[:k].detach()).requires_grad_(
        True
    )
    if separate:
        scores = critic(audio.repeat(2, 1, 1), torch.cat([real, fake.detach()], dim=0))
        mixed_scores = critic(audio[:k], interpolated)
    else:
        motion = torch.cat([real, fake.detach(), interpolated], dim=0)
        scores = critic(torch.cat([audio, audio, audio[:k]], dim=0), motion)
        mixed_scores = scores[2 * batch :]
    real_scores, fake_scores = scores[:batch], scores[batch : 2 * batch]
    (gradients,) = torch.autograd.grad(
        mixed_scores.sum(), interpolated, create_graph=True, retain_graph=True
    )
    penalty = penalty_from_gradients(gradients)
    wasserstein = wasserstein_estimate(real_scores, fake_scores)
    return {
        "loss": -wasserstein + lambda_gp * penalty,
        "wasserstein": wasserstein,
        "gradient_penalty": penalty,
    }


def continuity_loss(
    generated: torch.Tensor, seed: torch.Tensor, seed_frames: int, mask: torch.Tensor | None = None
) -> torch.Tensor:
    """Smooth L1 between generated[:, :seed_frames] and seed[:, :seed_frames], summed over
    frames and dimensions, averaged over the samples where `mask` (B,) is true (all if None)."""
    per_sample = F.smooth_l1_loss(
        generated[:, :seed_frames], seed[:, :seed_frames], reduction="none"
    ).sum(dim=(1, 2))
    if mask is None:
        return per_sample.mean()
    weights = mask.to(per_sample.dtype)
    return (per_sample * weights).sum() / weights.sum().clamp(min=1.0)


SortedSpeeds = list[tuple[torch.Tensor, torch.Tensor]]


def sorted_by_group(
    fake_speed: torch.Tensor, real_speed: torch.Tensor, groups: torch.Tensor
) -> SortedSpeeds:
    """Per distinct value of `groups`, the fake and the real frames' speeds in that group,
    pooled over the batch and sorted (so that index i pairs the two sides' i-th quantiles).
    All three are (B, frames); the speed losses below share one sorting."""
    pairs = []
    for value in torch.unique(groups):
        mask = groups == value
        pairs.append((torch.sort(fake_speed[mask]).values, torch.sort(real_speed[mask]).values))
    return pairs


def log_speed_distance(pairs: SortedSpeeds) -> torch.Tensor:
    """Mean over groups of the 1-D Wasserstein-1 distance between log(1 + speed) of the fake
    and the real frames (log1p keeps the sorted order)."""
    distances = [(torch.log1p(f) - torch.log1p(r)).abs().mean() for f, r in pairs]
    return torch.stack(distances).mean()


def speed_tail_distance(pairs: SortedSpeeds, quantile: float) -> torch.Tensor:
    """Mean over groups of the mean absolute difference, in m/s, between the fake and the real
    frames' speeds (cm/s) ranked at or above `quantile` within the group (the fastest
    ceil((1 - quantile) * n) of its n frames of each side, paired in order)."""
    distances = []
    for fake_sorted, real_sorted in pairs:
        tail = max(1, math.ceil((1.0 - quantile) * len(real_sorted) - 1e-9))
        distances.append((fake_sorted[-tail:] - real_sorted[-tail:]).abs().mean() / CM_PER_M)
    return torch.stack(distances).mean()


def speed_distribution_loss(
    fake_speed: torch.Tensor, real_speed: torch.Tensor, groups: torch.Tensor
) -> torch.Tensor:
    """Mean over `groups`' distinct values of the 1-D Wasserstein-1 distance between
    log(1 + speed) of fake and real frames in that group. All three are (B, frames); fake and
    real frames of a group are pooled over the batch and compared sorted."""
    return log_speed_distance(sorted_by_group(fake_speed, real_speed, groups))


def speed_tail_loss(
    fake_speed: torch.Tensor, real_speed: torch.Tensor, groups: torch.Tensor, quantile: float
) -> torch.Tensor:
    """`speed_tail_distance` of the frames of each of `groups`' values, as for
    `speed_distribution_loss`."""
    return speed_tail_distance(sorted_by_group(fake_speed, real_speed, groups), quantile)


def seam_loss(fake: torch.Tensor, real: torch.Tensor, seed_frames: int) -> torch.Tensor:
    """How unlike the reals' the fakes' accelerations are where a chunk's own motion takes over
    from its seed: for each dimension, the 1-D Wasserstein-1 distance between fake and real
    second differences (B, frames, dims) centred on frames `seed_frames - 1` to
    `seed_frames + 1`, pooled over the batch and those frames; summed over the dimensions, so
    it is on the continuity loss's scale (one chunk, not one number)."""
    frames = slice(seed_frames - 2, seed_frames + 1)  # second difference j is centred on j + 1

    def accelerations(x: torch.Tensor) -> torch.Tensor:
        second = x[:, 2:] - 2.0 * x[:, 1:-1] + x[:, :-2]
        return second[:, frames].reshape(-1, x.shape[-1])

    fake_sorted = torch.sort(accelerations(fake), dim=0).values
    real_sorted = torch.sort(accelerations(real), dim=0).values
    return (fake_sorted - real_sorted).abs().mean(dim=0).sum()


def live_consistency_loss(
    full: torch.Tensor, live: torch.Tensor, shown: torch.Tensor
) -> torch.Tensor:
    """Mean absolute difference of `full` and `live` (B, frames, dims) over the frames where
    `shown` (B, frames) is true, averaged over those frames and the dimensions."""
    weights = shown.to(full.dtype)[..., None]
    per_frame = ((full - live).abs() * weights).sum()
    return per_frame / (weights.sum() * full.shape[-1]).clamp(min=1.0)


def generator_adversarial_loss(fake_scores: torch.Tensor) -> torch.Tensor:
    """-E[D(fake)]."""
    return -fake_scores.mean()


def reconstruction_loss(generated: torch.Tensor, target: torch.Tensor, kind: str) -> torch.Tensor:
    """The deterministic baseline's loss: mean absolute ("l1") or squared ("mse") error."""
    if kind == "l1":
        return F.l1_loss(generated, target)
    if kind == "mse":
        return F.mse_loss(generated, target)
    raise ValueError(f"unknown reconstruction loss {kind!r}")
