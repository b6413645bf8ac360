"""Chunked synthesis of long sequences with a trained generator, as the product does it.

docs/DESIGN.md 5: chunks of 34 frames every `hop` (30, or `GeneratorConfig.hop_frames`); chunk
k's seed holds chunk k-1's 4 frames where chunk k starts (its last 4 on the authors' grid; all
zero for chunk 0); each chunk's frames from its first generated one on replace what the chunk
before left there; the 4 overlapping frames are cross-faded with weights 0.8, 0.6, 0.4, 0.2
on the previous chunk (in general (s - i) / (s + 1) for overlap frame i of s), or, for a model
trained with `overlap = "seed"`, are the previous chunk's own frames (weight 1); such a model's
first chunk holds its frame s over frames 0 .. s - 1, where it has no seed to show. One noise
vector per chunk. Several sequences are synthesised together, chunk by chunk, as one batch.

Everything here is in normalised units; callers (de)normalise with the dataset statistics.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.signal import butter, sosfiltfilt

from gesticulate_trainer.model import Generator
from gesticulate_trainer.skeleton import FPS


def chunk_count(frames: int, chunk_frames: int, seed_frames: int, hop: int = 0) -> int:
    """Chunks needed to cover `frames` frames (at least one), every `hop` frames (0: the
    authors' grid, chunk_frames - seed_frames)."""
    hop = hop or chunk_frames - seed_frames
    return 1 + max(0, math.ceil((frames - chunk_frames) / hop))


def overlap_weights(seed_frames: int, overlap: str = "crossfade") -> np.ndarray:
    """Weight of the previous chunk on each overlapping frame: 0.8, 0.6, 0.4, 0.2 for 4 with
    "crossfade", all 1 with "seed" (`GeneratorConfig.overlap`)."""
    if overlap == "seed":
        return np.ones(seed_frames)
    return (seed_frames - np.arange(seed_frames)) / (seed_frames + 1.0)


def with_seed_frames(
    fake: torch.Tensor, seed: torch.Tensor, first: torch.Tensor, seed_frames: int
) -> torch.Tensor:
    """(B, T, D) chunks as synthesis shows them with `overlap = "seed"`: the first
    `seed_frames` frames of each chunk are its seed, except in a first chunk (`first`, (B,)
    bool), which has none and holds its first generated frame there instead."""
    in_seed = torch.zeros_like(fake[:1, :, :1], dtype=torch.bool)
    in_seed[:, :seed_frames] = True
    is_first = first.view(-1, 1, 1)
    held = fake[:, seed_frames : seed_frames + 1].expand_as(fake)
    return torch.where(in_seed & ~is_first, seed, torch.where(in_seed & is_first, held, fake))


@torch.no_grad()
def synthesize(
    generator: Generator,
    audio: list[np.ndarray],
    noise: torch.Generator | None,
    zero_noise: bool = False,
    device: torch.device | str = "cpu",
) -> list[np.ndarray]:
    """Normalised motion (frames, pose_dim) for each normalised (frames, F) audio array.

    The noise for each sequence's chunks is drawn from `noise` in order (sequence-major), so a
    seeded generator reproduces the output; `zero_noise` uses z = 0 (the deterministic
    baseline). The generator runs in eval mode (no dropout) and is left in the mode it was in.
    """
    c = generator.config
    t, s, hop = c.chunk_frames, c.seed_frames, c.hop
    counts = [chunk_count(len(a), t, s, hop) for a in audio]
    most = max(counts)
    batch = len(audio)
    padded = np.zeros((batch, (most - 1) * hop + t, c.audio_dim), dtype=np.float32)
    for i, a in enumerate(audio):
        padded[i, : len(a)] = a
        padded[i, len(a) :] = a[-1]  # hold the last frame over the padding
    z = torch.zeros(batch, most, c.noise_dim)
    if not zero_noise:
        for i, n in enumerate(counts):
            z[i, :n] = torch.randn(n, c.noise_dim, generator=noise)
    was_training = generator.training
    generator.eval()
    audio_t = torch.from_numpy(padded).to(device)
    z = z.to(device)
    first_seed = torch.zeros(batch, t, c.pose_dim, device=device)
    seed = first_seed
    chunks = []
    for k in range(most):
        out = generator(audio_t[:, k * hop : k * hop + t], z[:, k], seed)
        chunks.append(out)
        seed = torch.zeros_like(seed)
        seed[:, :s] = out[:, hop : hop + s]
    generator.train(was_training)
    if c.overlap == "seed":  # the first chunk as it is shown: it holds its frame s
        is_first = torch.ones(batch, dtype=torch.bool, device=device)
        chunks[0] = with_seed_frames(chunks[0], first_seed, is_first, s)
    w = torch.tensor(overlap_weights(s, c.overlap), dtype=torch.float32, device=device)[
        None, :, None
    ]
    motion = torch.zeros(batch, (most - 1) * hop + t, c.pose_dim, device=device)
    motion[:, :t] = chunks[0]
    for k in range(1, most):
        a = k * hop
        motion[:, a : a + s] = w * chunks[k - 1][:, hop : hop + s] + (1.0 - w) * chunks[k][:, :s]
        motion[:, a + s : a + t] = chunks[k][:, s:]
    result = motion.cpu().numpy()
    return [result[i, : len(a)] for i, a in enumerate(audio)]


def lowpass(motion: np.ndarray, cutoff_hz: float, fps: float = FPS) -> np.ndarray:
    """Zero-phase Butterworth (order 2) low-pass along time; short sequences pass unchanged."""
    if cutoff_hz <= 0:
        return motion
    sos = butter(2, cutoff_hz, btype="low", fs=fps, output="sos")
    if len(motion) <= 3 * (2 * len(sos) + 1):
        return motion
    return sosfiltfilt(sos, motion, axis=0).astype(motion.dtype)
