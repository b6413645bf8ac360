"""`gesticulate-train eval`: KDE and mode-coverage evaluation of checkpoints, with a report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gesticulate_trainer.checkpoint import (
    CheckpointError,
    checkpoint_config,
    load_checkpoint,
)
from gesticulate_trainer.config import ConfigError, load_config
from gesticulate_trainer.dataset import DatasetError, load_split, load_stats
from gesticulate_trainer.evaluate import (
    Model,
    evaluate_models,
    model_from_checkpoint,
)
from gesticulate_trainer.export import NormStats, load_exported
from gesticulate_trainer.report import write_report


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "eval",
        help="KDE (rotations, positions, velocities) and mode coverage of checkpoints",
        description=(
            "Synthesises the split with each checkpoint eval.generations times and writes "
            "results.json, report.md and Fig. 4/5-style plots. Give the WGAN first and the "
            "baseline after it to see them side by side."
        ),
    )
    parser.add_argument(
        "checkpoints",
        type=Path,
        nargs="+",
        help="checkpoint files (.pt) or exports (NAME.json, e.g. the bundled model)",
    )
    parser.add_argument("--dataset", type=Path, help="dataset (default: the first checkpoint's)")
    parser.add_argument("--split", default="test", choices=("train", "dev", "test"))
    parser.add_argument("--out", type=Path, help="report folder (default: RUN/eval-SPLIT)")
    parser.add_argument("--labels", help="comma-separated labels, one per checkpoint")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="eval.KEY=VALUE",
        help="override an evaluation setting, e.g. --set eval.generations=5",
    )
    parser.add_argument("--device", default="cpu", help="torch device (default: cpu)")
    parser.set_defaults(func=run)


def _default_label(path: Path, objective: str) -> str:
    kind = "WGAN" if objective == "wgan" else f"baseline ({objective})"
    return f"{kind}: {path.parent.name}/{path.name}"


def run(args: argparse.Namespace) -> int:
    def fail(message: str, code: int = 1) -> int:
        print(f"gesticulate-train eval: {message}", file=sys.stderr)
        return code

    labels = args.labels.split(",") if args.labels else None
    if args.checkpoints[0].suffix == ".json" and args.out is None:
        return fail("give --out when the first model is an export", 2)
    if labels is not None and len(labels) != len(args.checkpoints):
        return fail(f"{len(labels)} labels for {len(args.checkpoints)} checkpoints", 2)
    try:
        models = []
        config = None
        for i, path in enumerate(args.checkpoints):
            if path.suffix == ".json":
                generator, manifest = load_exported(path)
                kind = manifest["provenance"]["kind"]
                models.append(
                    Model(
                        labels[i] if labels else f"export: {path.name}",
                        generator,
                        NormStats(
                            manifest["audio"]["mean"],
                            manifest["audio"]["std"],
                            manifest["motion"]["mean"],
                            manifest["motion"]["std"],
                        ),
                        deterministic=kind == "trained-baseline",
                    )
                )
                continue
            state = load_checkpoint(path)
            cfg = checkpoint_config(state, path)
            if config is None:
                config = load_config(None, args.overrides, base=cfg)
            label = labels[i] if labels else _default_label(path, cfg.train.objective)
            models.append(model_from_checkpoint(state, cfg, label, path))
        if config is None:  # exports only: the defaults, and --dataset is needed
            config = load_config(None, args.overrides)
            if args.dataset is None:
                return fail("give --dataset when evaluating exports only", 2)
        dataset = args.dataset or Path(config.data.dataset)
        split = load_split(dataset, args.split)
        if not split.file_ids:
            return fail(f"{dataset}: the {args.split} split has no files")
        print(
            f"evaluating {len(models)} model(s) on {dataset} ({args.split}, {split.frames} frames)"
        )
        reference = load_split(dataset, "train") if args.split != "train" else None
        results = evaluate_models(
            models,
            split,
            config,
            device=args.device,
            progress=True,
            train_split=reference,
            constant=load_stats(dataset).motion_constant,
        )
    except (CheckpointError, ConfigError, DatasetError, OSError, KeyError) as error:
        return fail(str(error))
    out = args.out or args.checkpoints[0].parent / f"eval-{args.split}"
    report = write_report(results, out, "Gesticulate evaluation", args.split)
    print(report.read_text())
    print(f"wrote {report}")
    return 0
