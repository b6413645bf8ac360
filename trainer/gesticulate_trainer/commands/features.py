"""`gesticulate-train features`: model features of a WAV file, through the Rust extractor."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from gesticulate_trainer.features import MODEL_FEATURE_NAMES, FeatureExtractionError, model_features


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "features",
        help="print the 20 fps model features of a WAV file",
        description=(
            "Runs the project's Rust extractor (`gesticulate features --rate 20`) on a WAV file "
            "and prints a summary, or saves the (frames, 3) array as .npy."
        ),
    )
    parser.add_argument("wav", type=Path, help="input WAV file")
    parser.add_argument("--out", type=Path, help="save the features as a .npy file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        feats = model_features(args.wav)
    except FeatureExtractionError as error:
        print(f"gesticulate-train: {error}", file=sys.stderr)
        return 1
    if args.out:
        np.save(args.out, feats)
    print(f"{args.wav}: {len(feats)} frames at 20 fps ({len(feats) / 20:.2f} s)")
    for i, name in enumerate(MODEL_FEATURE_NAMES):
        col = feats[:, i]
        print(f"  {name:16s} mean {col.mean():8.3f}  std {col.std():7.3f}")
    return 0
