"""Steps per second of trainer variants, measured in one process, interleaved, one thread.

    OMP_NUM_THREADS=1 trainer/.venv/bin/python trainer/scripts/bench_steps.py DATASET \
        [--steps 4] [--rounds 3] [--set train.batch_size=64 ...]

Each variant is a Trainer on the same dataset and config (the default, batch 64 and n_critic 5
unless --set says otherwise) with its own overrides; after one untimed step each, the variants
take turns for `rounds` rounds of `steps` steps, so that load from other work on the machine
falls on all of them alike. Prints seconds per step (median over rounds) and the speed-up
against the first variant, the trainer before issue 13 (train-mode fakes, the penalty in the
joint forward).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch

from gesticulate_trainer.config import load_config
from gesticulate_trainer.train import Trainer

VARIANTS: dict[str, list[str]] = {
    "before (train-mode fakes, joint GP forward)": [
        "train.fake_mode=train",
        "train.gp_forward=joint",
    ],
    "GP on its own forward": ["train.gp_forward=separate"],
    "GP on its own forward, sub-batch 16": ["train.gp_forward=separate", "train.gp_batch=16"],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = [
        f'data.dataset="{args.dataset}"',
        "train.batch_size=64",
        "train.n_critic=5",
        "train.threads=1",
        *args.overrides,
    ]
    with tempfile.TemporaryDirectory() as tmp:
        trainers = {}
        for name, extra in VARIANTS.items():
            config = load_config(None, [*base, *extra])
            trainers[name] = Trainer(config, Path(tmp) / str(len(trainers)), progress=False)
            trainers[name].train_step()  # untimed: first-call allocations
        times: dict[str, list[float]] = {name: [] for name in VARIANTS}
        for _ in range(args.rounds):
            for name, trainer in trainers.items():
                start = time.perf_counter()
                for _ in range(args.steps):
                    trainer.train_step()
                times[name].append((time.perf_counter() - start) / args.steps)
    first = statistics.median(times[next(iter(VARIANTS))])
    print(f"{'variant':48} s/step  steps/s  speed-up  (rounds: s/step)")
    for name, values in times.items():
        t = statistics.median(values)
        rounds = " ".join(f"{v:.2f}" for v in values)
        print(f"{name:48} {t:6.2f}  {1 / t:7.3f}  {first / t:7.2f}x  ({rounds})")


if __name__ == "__main__":
    main()
