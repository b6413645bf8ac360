"""`gesticulate-train`: the trainer's command-line entry point.

Each subcommand lives in its own module, which exposes `register(subparsers)`; the module adds
its parser and sets `func` to the function that runs it (taking the parsed arguments, returning
an exit code).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# Modules that provide subcommands, in the order `--help` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "gesticulate_trainer.commands.features",
    "gesticulate_trainer.commands.export",
    "gesticulate_trainer.commands.synth_corpus",
    "gesticulate_trainer.commands.prepare",
    "gesticulate_trainer.commands.inspect",
    "gesticulate_trainer.commands.train",
    "gesticulate_trainer.commands.eval",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gesticulate-train",
        description="Gesticulate trainer: corpus preparation, training, evaluation and export.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("gesticulate-train: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
