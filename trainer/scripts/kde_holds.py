"""How the fixed-bandwidth KDE gap answers to holds: the corpus generator itself, livelier and
stiller, scored like a model against the re-sampled reference.

    OMP_NUM_THREADS=1 trainer/.venv/bin/python trainer/scripts/kde_holds.py DATASET [--split test]

Prints, for the split's re-sampled reference (`eval.reference_seed`, 3 generations), the same
generator with other seeds, one without "still" units or long holds, and one with 40 % still
units and long holds at 90 %: the gaps on rotations / positions / velocities and the share of
voiced and of silent frames held still. DATASET is a prepared synthetic corpus (it needs the
generator that made it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gesticulate_trainer import evaluate
from gesticulate_trainer.config import load_config
from gesticulate_trainer.dataset import load_split, load_stats
from gesticulate_trainer.synth import gestures

OTHER_SEED = 77


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--split", default="test", choices=("train", "dev", "test"))
    args = parser.parse_args()
    config = load_config(None, [f'data.dataset="{args.dataset}"'])
    split = load_split(args.dataset, args.split)
    ref = evaluate.FairReference.build(split, load_stats(args.dataset).motion_constant, config)
    gens = len(ref.generations)

    def mean_scores(generations: list[list[np.ndarray]]) -> dict[str, float]:
        scores = [ref.score(g, config) for g in generations]
        return {s: float(np.mean([x[s] for x in scores])) for s in evaluate.SPACES}

    base = mean_scores(ref.generations)
    voiced, silence = evaluate.voiced_masks(split), evaluate.silence_masks(split)

    def report(name: str, generations: list[list[np.ndarray]]) -> None:
        scores = mean_scores(generations)
        gaps = " / ".join(f"{base[s] - scores[s]:.2f}" for s in evaluate.SPACES)
        still_v = np.mean(
            [evaluate.still_fraction(evaluate.speeds(g), voiced) for g in generations]
        )
        still_s = np.mean(
            [evaluate.still_fraction(evaluate.speeds(g), silence) for g in generations]
        )
        print(f"{name}: gaps {gaps}, still voiced {still_v:.1%}, in silence {still_s:.1%}")

    report("reference", ref.generations)
    report(
        f"the generator, seed {OTHER_SEED}", evaluate.reference_generations(split, gens, OTHER_SEED)
    )
    probabilities, long_hold = dict(gestures.FAMILY_PROBABILITIES), gestures.P_LONG_HOLD
    variants = {
        "livelier (no still units, no long holds)": (
            {"still": 0.0, "beat": probabilities["beat"] + probabilities["still"]},
            0.0,
        ),
        "stiller (40 % still units, long holds 90 %)": (
            {
                "still": 0.40,
                "beat": probabilities["beat"] - 0.14,
                "open": probabilities["open"] - 0.14,
            },
            0.9,
        ),
    }
    try:
        for name, (changes, hold) in variants.items():
            gestures.FAMILY_PROBABILITIES.update({**probabilities, **changes})
            gestures.P_LONG_HOLD = hold
            report(name, evaluate.reference_generations(split, gens, OTHER_SEED))
    finally:
        gestures.FAMILY_PROBABILITIES.update(probabilities)
        gestures.P_LONG_HOLD = long_hold


if __name__ == "__main__":
    main()
