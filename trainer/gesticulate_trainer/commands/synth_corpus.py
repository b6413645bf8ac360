"""`gesticulate-train synth-corpus`: generate the synthetic speech + gesture corpus."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gesticulate_trainer.features import FeatureExtractionError
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus
from gesticulate_trainer.synth.speech import SpeechError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "synth-corpus",
        help="generate the synthetic speech + gesture corpus (Takeuchi layout)",
        description=(
            "Writes audio<ID>.wav + gesture<ID>.bvh pairs (plus gesture<ID>.json labels and "
            "corpus.json) with procedural gestures aligned to the speech's prosody: rest in "
            "silence; preparation, stroke, hold and retraction; strokes on power and pitch "
            "peaks; six gesture families drawn at random. Speech comes from --speech folders "
            "and from espeak-ng. Seeded and reproducible; see trainer/README.md."
        ),
    )
    parser.add_argument("out", type=Path, help="output folder (must not hold a corpus yet)")
    parser.add_argument(
        "--minutes", type=float, default=60.0, help="minutes of motion to write (default 60)"
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--fps", type=float, default=20.0, help="frame rate of the BVH files (default 20)"
    )
    parser.add_argument(
        "--takes", type=int, default=2, help="gestures drawn per utterance (default 2)"
    )
    parser.add_argument(
        "--speech",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="folder of real WAV speech to use first (repeatable)",
    )
    parser.add_argument(
        "--no-espeak", action="store_true", help="use only the --speech folders, no espeak-ng"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.minutes <= 0 or args.fps <= 0 or args.takes < 1:
        print("gesticulate-train: --minutes and --fps must be > 0, --takes >= 1", file=sys.stderr)
        return 2
    config = CorpusConfig(
        minutes=args.minutes,
        seed=args.seed,
        fps=args.fps,
        takes=args.takes,
        speech_dirs=list(args.speech),
        espeak=not args.no_espeak,
    )
    try:
        summary = build_corpus(args.out, config, progress=not args.quiet)
    except (SpeechError, FeatureExtractionError, FileExistsError, ValueError) as error:
        print(f"gesticulate-train: {error}", file=sys.stderr)
        return 1
    print(
        f"{args.out}: {summary.files} files from {summary.utterances} utterances, "
        f"{summary.minutes:.1f} minutes"
    )
    for family, count in summary.units_per_family.items():
        print(f"  {family:8s} {count:6d} units")
    return 0
