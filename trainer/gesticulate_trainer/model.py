"""The generator and critic of Wu et al., "Probabilistic Human-like Gesture Synthesis from Speech
using GRU-based WGAN" (docs/DESIGN.md sections 5 and 6; defaults follow the authors' code).

The generator's parameter names are PyTorch's own (`gru1.weight_ih_l0`, `gru1.weight_hh_l0_reverse`,
...), so the Rust loader reads a `state_dict` by name. Every layer is spelled out in
`Generator.forward` in the order the Rust CPU reference and the WGSL kernels follow.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

LEAKY_SLOPE = 0.2


# `GeneratorConfig.overlap`: how synthesis shows the frames where two chunks overlap.
OVERLAPS = ("crossfade", "seed")


@dataclass(frozen=True)
class GeneratorConfig:
    """Architecture of the generator; `asdict` of it goes into the manifest."""

    audio_dim: int = 3
    pose_dim: int = 36
    noise_dim: int = 20
    chunk_frames: int = 34
    seed_frames: int = 4
    audio_hidden: int = 64
    audio_out: int = 128
    noise_hidden: int = 64
    noise_out: int = 128
    gru_hidden: int = 256
    out_hidden: int = 128
    dropout: float = 0.2
    # How synthesis shows the `seed_frames` frames where a chunk overlaps the one before:
    # "crossfade" blends the previous chunk's tail into this chunk's own frames (docs/DESIGN.md
    # 5); "seed" shows the previous chunk's tail itself, i.e. this chunk's seed, so the model
    # must continue from its seed exactly (training then judges fakes with their seed frames
    # replaced by the seed). Not part of the weights: the manifest's `chunk.overlap`.
    overlap: str = "crossfade"
    # Frames from one chunk's start to the next in synthesis; 0 means chunk_frames -
    # seed_frames, the authors' grid. A shorter hop shows only each chunk's earlier frames (the
    # next chunk takes over from its first generated frame), so a window's last frames, which
    # see little audio after them, are never shown. Not part of the weights: the manifest's
    # `chunk.hop_frames`.
    hop_frames: int = 0

    @property
    def gru_input(self) -> int:
        return self.audio_out + self.noise_out + self.pose_dim

    @property
    def hop(self) -> int:
        """The synthesis hop in frames (`hop_frames`, or the authors' grid for 0)."""
        return self.hop_frames or self.chunk_frames - self.seed_frames

    def to_dict(self) -> dict[str, int | float]:
        """The manifest's `architecture` (the widths; `overlap` and the hop go into its
        `chunk`)."""
        out = asdict(self)
        del out["overlap"], out["hop_frames"]
        return out


def _mlp2(d_in: int, d_hidden: int, d_out: int) -> nn.Sequential:
    """Linear -> LeakyReLU -> Linear -> LeakyReLU: the audio and noise pre-nets."""
    return nn.Sequential(
        nn.Linear(d_in, d_hidden),
        nn.LeakyReLU(LEAKY_SLOPE),
        nn.Linear(d_hidden, d_out),
        nn.LeakyReLU(LEAKY_SLOPE),
    )


class Generator(nn.Module):
    """Audio features + noise + seed poses (one chunk) -> normalised poses.

    Inputs: `audio` (B, T, F), `z` (B, noise_dim), `seed` (B, T, 36) holding the previous chunk's
    last `seed_frames` frames and zeros after them. Output: (B, T, 36), normalised units.

    Dropout (`config.dropout`) follows each LayerNorm and acts in train mode only; the trainer
    makes its fakes in eval mode by default (`train.fake_mode`). Constant motion dimensions
    (`set_constant_dims`) are exactly 0 in the output: their output-layer rows are zero and a
    non-persistent mask (not part of the state dict or the export) keeps them so in training.
    """

    def __init__(self, config: GeneratorConfig | None = None) -> None:
        super().__init__()
        c = config or GeneratorConfig()
        self.config = c
        self.audio_net = _mlp2(c.audio_dim, c.audio_hidden, c.audio_out)
        self.noise_net = _mlp2(c.noise_dim, c.noise_hidden, c.noise_out)
        self.gru1 = nn.GRU(c.gru_input, c.gru_hidden, batch_first=True, bidirectional=True)
        self.norm1 = nn.LayerNorm([c.chunk_frames, c.gru_hidden])
        self.gru2 = nn.GRU(c.gru_hidden, c.gru_hidden, batch_first=True, bidirectional=True)
        self.norm2 = nn.LayerNorm([c.chunk_frames, c.gru_hidden])
        self.dropout = nn.Dropout(c.dropout)
        self.out_net = nn.Sequential(
            nn.Linear(c.gru_hidden, c.out_hidden),
            nn.LeakyReLU(LEAKY_SLOPE),
            nn.Linear(c.out_hidden, c.pose_dim),
        )
        self.register_buffer("live_mask", torch.ones(c.pose_dim), persistent=False)

    @property
    def constant_dims(self) -> tuple[int, ...]:
        return tuple(int(i) for i in torch.nonzero(self.live_mask == 0).flatten())

    @torch.no_grad()
    def set_constant_dims(self, dims: tuple[int, ...] | list[int]) -> None:
        """Pins output dimensions `dims` to 0 (the dataset mean, in normalised units): zeroes
        their rows of the output layer (what the export carries to the Rust generators) and
        masks them in `forward` (so training cannot move them). Call after loading weights."""
        dims = [int(d) for d in dims]
        if any(not 0 <= d < self.config.pose_dim for d in dims):
            raise ValueError(f"constant dims {dims} outside 0..{self.config.pose_dim - 1}")
        self.live_mask.fill_(1.0)
        self.live_mask[dims] = 0.0
        last = self.out_net[-1]
        last.weight[dims] = 0.0
        last.bias[dims] = 0.0

    def _bigru(self, gru: nn.GRU, x: torch.Tensor) -> torch.Tensor:
        """A bidirectional GRU layer with the two directions summed (not concatenated)."""
        y, _ = gru(x)
        h = self.config.gru_hidden
        return y[..., :h] + y[..., h:]

    def forward(self, audio: torch.Tensor, z: torch.Tensor, seed: torch.Tensor) -> torch.Tensor:
        frames = audio.shape[1]
        a = self.audio_net(audio)
        n = self.noise_net(z).unsqueeze(1).expand(-1, frames, -1)
        x = torch.cat([a, n, seed], dim=-1)
        x = self.dropout(self.norm1(self._bigru(self.gru1, x)))
        x = self.dropout(self.norm2(self._bigru(self.gru2, x)))
        return self.out_net(x) * self.live_mask


@dataclass(frozen=True)
class CriticConfig:
    """Architecture of the critic (docs/DESIGN.md 6)."""

    audio_dim: int = 3
    pose_dim: int = 36
    chunk_frames: int = 34
    branch_hidden: int = 32
    branch_out: int = 64
    # (in, out, kernel, stride) of the 1-D convolutions, no padding.
    convs: tuple[tuple[int, int, int, int], ...] = (
        (128, 128, 3, 1),
        (128, 256, 4, 2),
        (256, 256, 3, 1),
        (256, 512, 4, 2),
        (512, 512, 3, 1),
        (512, 1024, 3, 1),
    )
    head: tuple[int, ...] = (1024, 256, 64, 1)
    # 0 (the authors' critic): the pose branch sees the poses. > 0: it also sees each frame's
    # difference from the previous one times this scale, which makes holds (near-zero
    # differences) as visible to the critic as poses are.
    velocity_scale: float = 0.0


def conv_lengths(config: CriticConfig) -> list[int]:
    """Sequence length after each convolution (no padding)."""
    lengths = []
    t = config.chunk_frames
    for _, _, k, s in config.convs:
        t = (t - k) // s + 1
        lengths.append(t)
    return lengths


class Critic(nn.Module):
    """Audio features + poses (one chunk) -> a scalar score (Wasserstein critic)."""

    def __init__(self, config: CriticConfig | None = None) -> None:
        super().__init__()
        c = config or CriticConfig()
        self.config = c
        self.audio_net = _mlp2(c.audio_dim, c.branch_hidden, c.branch_out)
        pose_inputs = c.pose_dim * (2 if c.velocity_scale > 0 else 1)
        self.pose_net = _mlp2(pose_inputs, c.branch_hidden, c.branch_out)
        lengths = conv_lengths(c)
        if lengths[-1] < 1:
            raise ValueError(f"chunk of {c.chunk_frames} frames is too short for the critic")
        layers: list[nn.Module] = []
        for i, ((c_in, c_out, k, s), t) in enumerate(zip(c.convs, lengths, strict=True)):
            layers.append(nn.Conv1d(c_in, c_out, k, s))
            if i + 1 < len(c.convs):
                layers += [nn.LeakyReLU(LEAKY_SLOPE), nn.LayerNorm([c_out, t])]
        self.convs = nn.Sequential(*layers)
        head: list[nn.Module] = []
        for i, (d_in, d_out) in enumerate(zip(c.head[:-1], c.head[1:], strict=True)):
            head.append(nn.Linear(d_in * (lengths[-1] if i == 0 else 1), d_out))
            if i + 2 < len(c.head):
                head.append(nn.LeakyReLU(LEAKY_SLOPE))
        self.head = nn.Sequential(*head)

    def forward(self, audio: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        if self.config.velocity_scale > 0:
            # The first frame has no predecessor in the chunk: its difference is zero.
            velocity = torch.diff(pose, dim=1, prepend=pose[:, :1])
            pose = torch.cat([pose, velocity * self.config.velocity_scale], dim=-1)
        x = torch.cat([self.audio_net(audio), self.pose_net(pose)], dim=-1)
        x = self.convs(x.transpose(1, 2))
        return self.head(x.flatten(1)).squeeze(-1)


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
