"""Export of a generator for the Rust side (docs/DESIGN.md 7).

Writes three files into a folder:
- `<name>.safetensors`: the generator's `state_dict` (PyTorch names), fp32 or f16;
- `<name>.json`: the manifest (format version, rates, chunking, feature names, joints, dims,
  normalisation statistics, provenance, sha256 of the weights file);
- `<name>.golden.safetensors`: a few chunks of normalised inputs, z, seed poses and the
  generator's eval-mode outputs, which the Rust CPU reference and WGSL kernels are tested against.

For f16 export the golden outputs are computed with the f16-rounded weights (widened back to
f32), which is exactly what the Rust loader hands the generator.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import save_file

from gesticulate_trainer.features import MODEL_FEATURE_NAMES
from gesticulate_trainer.model import Generator, GeneratorConfig

FORMAT = "gesticulate-model"
FORMAT_VERSION = 1
GOLDEN_FORMAT = "gesticulate-golden"
SAMPLE_RATE_HZ = 16_000
FEATURE_HOP_S = 0.01
FPS = 20

# The model's 12 joints with parent and rest offset (cm), as in the Takeuchi et al. 2017 BVH
# hierarchy; mirrors crates/gesture-model/src/skeleton.rs, which the Rust loader checks against.
MODEL_JOINTS: tuple[tuple[str, str, tuple[float, float, float]], ...] = (
    ("Spine", "Hips", (0.0, 4.744019, 0.0)),
    ("Spine1", "Spine", (0.0, 11.747704, 0.0)),
    ("Neck", "Spine1", (0.0, 11.699501, -1.06359)),
    ("Head", "Neck", (0.0, 8.099556, 1.15708)),
    ("LeftShoulder", "Spine1", (-2.32396, 10.457596, 0.333555)),
    ("LeftArm", "LeftShoulder", (-7.10262, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (-15.3019, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (-17.165703, 0.0, 0.0)),
    ("RightShoulder", "Spine1", (2.286459, 10.457596, 0.333558)),
    ("RightArm", "RightShoulder", (7.102619, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (15.301899, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (17.165699, 0.0, 0.0)),
)

# Small architecture for fast tests of the loader, the CPU reference and the WGSL kernels. Its
# widths are multiples of 4 like the default's, so the GPU path runs it unchanged.
TINY_CONFIG = GeneratorConfig(
    audio_hidden=8, audio_out=8, noise_hidden=8, noise_out=8, gru_hidden=16, out_hidden=8
)


@dataclass
class NormStats:
    """Per-dimension mean/std of audio features and of motion (rotation vectors, radians)."""

    audio_mean: list[float]
    audio_std: list[float]
    motion_mean: list[float]
    motion_std: list[float]

    @staticmethod
    def placeholder(audio_dim: int = 3, pose_dim: int = 36) -> NormStats:
        """Plausible statistics for an untrained model (speech power, F0, voicing; small poses)."""
        audio_mean = [-30.0, 55.0, 0.5][:audio_dim]
        audio_std = [12.0, 6.0, 0.45][:audio_dim]
        return NormStats(audio_mean, audio_std, [0.0] * pose_dim, [0.2] * pose_dim)


@dataclass
class Provenance:
    """Where the weights came from; goes verbatim into the manifest."""

    kind: str
    corpus: str | None = None
    steps: int = 0
    date: str = field(default_factory=lambda: _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d"))
    evaluation: dict[str, Any] = field(default_factory=dict)
    note: str = ""


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def manifest_dict(
    config: GeneratorConfig,
    stats: NormStats,
    provenance: Provenance,
    weights_file: str,
    weights_sha256: str,
    dtype: str,
) -> dict[str, Any]:
    if len(stats.audio_mean) != config.audio_dim or len(stats.motion_mean) != config.pose_dim:
        raise ValueError("normalisation statistics do not match the architecture")
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "weights_file": weights_file,
        "weights_sha256": weights_sha256,
        "dtype": dtype,
        "audio": {
            "sample_rate_hz": SAMPLE_RATE_HZ,
            "feature_hop_s": FEATURE_HOP_S,
            "fps": FPS,
            "feature_names": list(MODEL_FEATURE_NAMES[: config.audio_dim]),
            "mean": list(map(float, stats.audio_mean)),
            "std": list(map(float, stats.audio_std)),
        },
        "motion": {
            "fps": FPS,
            "representation": "rotation_vector_rad",
            "joints": [
                {"name": n, "parent": p, "rest_offset_cm": list(o)} for n, p, o in MODEL_JOINTS
            ],
            "mean": list(map(float, stats.motion_mean)),
            "std": list(map(float, stats.motion_std)),
        },
        "chunk": {
            "chunk_frames": config.chunk_frames,
            "seed_frames": config.seed_frames,
            "hop_frames": config.hop,
            "overlap": config.overlap,
        },
        "architecture": config.to_dict(),
        "provenance": {
            "kind": provenance.kind,
            "corpus": provenance.corpus,
            "steps": provenance.steps,
            "date": provenance.date,
            "evaluation": provenance.evaluation,
            "note": provenance.note,
        },
    }


def golden_inputs(
    config: GeneratorConfig, chunks: int, generator: torch.Generator
) -> dict[str, torch.Tensor]:
    """Normalised inputs for the golden chunks; chunk 0 has an all-zero seed like a first chunk."""
    t, s = config.chunk_frames, config.seed_frames
    audio = torch.randn(chunks, t, config.audio_dim, generator=generator)
    z = torch.randn(chunks, config.noise_dim, generator=generator)
    seed = torch.zeros(chunks, t, config.pose_dim)
    seed[1:, :s] = torch.randn(chunks - 1, s, config.pose_dim, generator=generator)
    return {"audio": audio, "z": z, "seed": seed}


def export_generator(
    model: Generator,
    stats: NormStats,
    provenance: Provenance,
    out_dir: Path,
    name: str,
    dtype: str = "f32",
    golden_chunks: int = 4,
    golden_seed: int = 1234,
) -> dict[str, Path]:
    """Writes weights, manifest and golden file; returns their paths."""
    if dtype not in ("f32", "f16"):
        raise ValueError(f"dtype must be f32 or f16, not {dtype}")
    out_dir.mkdir(parents=True, exist_ok=True)
    torch_dtype = torch.float16 if dtype == "f16" else torch.float32
    state = {k: v.detach().to(torch_dtype).contiguous() for k, v in model.state_dict().items()}
    weights_path = out_dir / f"{name}.safetensors"
    save_file(state, str(weights_path))

    # Golden outputs from exactly the weights written (f16-rounded when exporting f16).
    reference = Generator(model.config)
    reference.load_state_dict({k: v.to(torch.float32) for k, v in state.items()})
    reference.eval()
    inputs = golden_inputs(model.config, golden_chunks, torch.Generator().manual_seed(golden_seed))
    with torch.no_grad():
        output = reference(inputs["audio"], inputs["z"], inputs["seed"])
    sha = sha256_file(weights_path)
    golden_path = out_dir / f"{name}.golden.safetensors"
    save_file(
        {**inputs, "output": output.contiguous()},
        str(golden_path),
        metadata={"format": GOLDEN_FORMAT, "weights_sha256": sha, "model": name},
    )

    manifest = manifest_dict(model.config, stats, provenance, weights_path.name, sha, dtype)
    manifest_path = out_dir / f"{name}.json"
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    # safetensors writes owner-only files; exports are meant to be served and shared.
    for path in (weights_path, golden_path, manifest_path):
        path.chmod(0o644)
    return {"weights": weights_path, "manifest": manifest_path, "golden": golden_path}


def random_generator(config: GeneratorConfig, seed: int) -> Generator:
    """A randomly initialised generator (PyTorch's default init), reproducible from `seed`."""
    torch.manual_seed(seed)
    model = Generator(config)
    # PyTorch initialises LayerNorm to the identity; perturb it so that exports (and the goldens
    # the Rust side is tested against) exercise the affine part too.
    with torch.no_grad():
        for norm in (model.norm1, model.norm2):
            norm.weight.add_(0.1 * torch.randn_like(norm.weight))
            norm.bias.add_(0.1 * torch.randn_like(norm.bias))
    return model.eval()


def load_exported(manifest_path: Path) -> tuple[Generator, dict[str, Any]]:
    """Reloads an export (for round-trip tests and for PyTorch benchmarks)."""
    from safetensors.torch import load_file

    manifest = json.loads(manifest_path.read_text())
    chunk = manifest["chunk"]
    config = GeneratorConfig(
        **manifest["architecture"],
        overlap=chunk.get("overlap", GeneratorConfig.overlap),
        hop_frames=int(chunk["hop_frames"]),
    )
    weights = load_file(str(manifest_path.parent / manifest["weights_file"]))
    model = Generator(config)
    model.load_state_dict({k: v.to(torch.float32) for k, v in weights.items()})
    return model.eval(), manifest


def numpy_golden(path: Path) -> dict[str, np.ndarray]:
    from safetensors.numpy import load_file

    return load_file(str(path))
