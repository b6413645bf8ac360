"""`gesticulate-train export`: write a generator for the Rust side (weights, manifest, golden)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gesticulate_trainer.export import (
    TINY_CONFIG,
    NormStats,
    Provenance,
    export_generator,
    random_generator,
)
from gesticulate_trainer.model import GeneratorConfig, parameter_count


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "export",
        help="export a generator: <name>.safetensors, <name>.json manifest, golden file",
        description=(
            "Writes <name>.safetensors (PyTorch names), the <name>.json manifest and "
            "<name>.golden.safetensors (inputs and eval-mode outputs of a few chunks) into OUT."
        ),
    )
    parser.add_argument("--random", action="store_true", help="export a randomly initialised model")
    parser.add_argument("--tiny", action="store_true", help="use the tiny test architecture")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--name", default="default", help="file name stem (default: default)")
    parser.add_argument("--dtype", choices=("f32", "f16"), default="f32")
    parser.add_argument("--seed", type=int, default=0, help="initialisation seed (--random)")
    parser.add_argument("--golden-chunks", type=int, default=4, help="chunks in the golden file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.random:
        print(
            "gesticulate-train export: only --random is available here; trained checkpoints are "
            "exported with gesticulate_trainer.export.export_generator",
            file=sys.stderr,
        )
        return 2
    if args.golden_chunks < 2:
        print("gesticulate-train export: --golden-chunks must be at least 2", file=sys.stderr)
        return 2
    config = TINY_CONFIG if args.tiny else GeneratorConfig()
    model = random_generator(config, args.seed)
    provenance = Provenance(
        kind="random-init",
        note=(
            f"randomly initialised (torch seed {args.seed}), not trained: a placeholder until a "
            "trained model is exported; normalisation statistics are placeholders too"
        ),
    )
    paths = export_generator(
        model,
        NormStats.placeholder(config.audio_dim, config.pose_dim),
        provenance,
        args.out,
        args.name,
        dtype=args.dtype,
        golden_chunks=args.golden_chunks,
    )
    print(f"exported {parameter_count(model)} parameters ({args.dtype}):")
    for path in paths.values():
        print(f"  {path}")
    return 0
