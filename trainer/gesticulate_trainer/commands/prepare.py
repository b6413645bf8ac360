"""`gesticulate-train prepare`: BVH + WAV corpus folder -> training dataset."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gesticulate_trainer.bvh import BvhError
from gesticulate_trainer.prepare import PrepareError, prepare


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "prepare",
        help="turn a folder of BVH + WAV pairs into a train/dev/test dataset",
        description=(
            "Reads gesture<ID>.bvh + audio<ID>.wav pairs (Takeuchi layout) or same-named "
            ".bvh + .wav pairs, resamples motion to 20 fps (slerp), extracts the 20 fps audio "
            "features with the Rust extractor, aligns them, splits by file (grouped by "
            "utterance, seeded) and writes {train,dev,test}.npz, stats.json, dataset.json and "
            "summary.json."
        ),
    )
    parser.add_argument("corpus", type=Path, help="folder of BVH + WAV pairs")
    parser.add_argument("out", type=Path, help="output dataset folder")
    parser.add_argument("--dev-fraction", type=float, default=0.1, help="default 0.1")
    parser.add_argument("--test-fraction", type=float, default=0.1, help="default 0.1")
    parser.add_argument("--split-seed", type=int, default=0, help="default 0")
    parser.add_argument(
        "--skip-bad", action="store_true", help="skip unreadable pairs instead of stopping"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    fractions = (args.dev_fraction, args.test_fraction)
    if min(fractions) < 0 or sum(fractions) >= 1:
        print("gesticulate-train: dev and test fractions must be >= 0, sum < 1", file=sys.stderr)
        return 2
    try:
        summary = prepare(
            args.corpus,
            args.out,
            dev_fraction=args.dev_fraction,
            test_fraction=args.test_fraction,
            split_seed=args.split_seed,
            skip_bad=args.skip_bad,
            progress=not args.quiet,
        )
    except (PrepareError, BvhError) as error:
        print(f"gesticulate-train: {error}", file=sys.stderr)
        return 1
    for problem in summary["skipped"]:
        print(f"skipped: {problem}", file=sys.stderr)
    for warning in summary["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"{args.out}: dataset from {args.corpus}")
    for split, s in {**summary["splits"], "total": summary["total"]}.items():
        print(f"  {split:5s} {s['files']:5d} files {s['frames']:9d} frames {s['hours']:8.3f} h")
    return 0
