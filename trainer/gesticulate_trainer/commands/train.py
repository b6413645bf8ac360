"""`gesticulate-train train`: train (or resume) a WGAN-GP or baseline model; optionally export.

Single process: `gesticulate-train train --dataset DS --run-dir RUN`. Data parallel:
`torchrun --nproc_per_node N -m gesticulate_trainer.cli train ...` (gloo on CPU, nccl on CUDA).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from gesticulate_trainer.checkpoint import (
    CheckpointError,
    checkpoint_config,
    export_checkpoint,
    export_critic,
    load_checkpoint,
)
from gesticulate_trainer.config import DEFAULT_CONFIG_PATH, ConfigError, load_config
from gesticulate_trainer.dataset import DatasetError
from gesticulate_trainer.train import TrainError, distributed_from_env, train


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train the WGAN-GP gesture model (or the L1/MSE baseline) on a prepared dataset",
        description=(
            "Trains on a dataset written by `prepare`. The run folder gets config.toml (the "
            "resolved configuration), log.jsonl, tensorboard/ (when tensorboard is installed), "
            "last.pt and best.pt (the best dev_fair_sum: the fixed-bandwidth dev-set KDE summed "
            "over rotations, positions and velocities). Under torchrun it runs data parallel."
        ),
    )
    parser.add_argument("--run-dir", type=Path, required=True, help="run folder")
    parser.add_argument(
        "--config", type=Path, help=f"TOML configuration (default: {DEFAULT_CONFIG_PATH.name})"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one setting (repeatable), e.g. --set train.n_critic=5",
    )
    parser.add_argument("--dataset", type=Path, help="prepared dataset folder (data.dataset)")
    parser.add_argument(
        "--resume",
        nargs="?",
        const="last",
        metavar="CHECKPOINT",
        help="continue a run exactly (default: RUN_DIR/last.pt); --set may change e.g. steps",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--export",
        type=Path,
        metavar="DIR",
        help="after training, export best.pt (else last.pt) as DIR/NAME.{safetensors,json}",
    )
    parser.add_argument("--name", default="default", help="export file stem (default: default)")
    parser.add_argument("--dtype", choices=("f32", "f16"), default="f32", help="export dtype")
    parser.add_argument(
        "--golden-dir", type=Path, help="move the exported golden file into this folder"
    )
    parser.add_argument(
        "--critic-dir",
        type=Path,
        metavar="DIR",
        help="with --export, also write the checkpoint's critic (in --dtype) as "
        "DIR/NAME.critic.safetensors, for train.init_critic",
    )
    parser.add_argument(
        "--evaluation",
        type=Path,
        metavar="RESULTS_JSON",
        help="results.json of `gesticulate-train eval` to record in the manifest's provenance",
    )
    parser.set_defaults(func=run)


def _fail(message: str, code: int = 1) -> int:
    print(f"gesticulate-train train: {message}", file=sys.stderr)
    return code


def evaluation_summary(results: dict) -> dict:
    """The compact form of eval's results.json that goes into a manifest: the paper protocol's
    KDE and, when the evaluation had the re-sampled corpus reference, the fixed-bandwidth
    gaps and the mode-coverage measures against it (mean, s.e. over generations)."""
    gt = results["ground_truth"]
    out: dict = {
        "split_frames": results["frames"],
        "ground_truth": {
            "kde_self": {s: round(v["mean"], 3) for s, v in gt["kde_self"].items()},
            "still_voiced": round(gt["still_voiced"], 4),
        },
        "models": {},
    }
    coverage = (
        "still_voiced",
        "still_silence",
        "median_speed_voiced_cm_s",
        "speed_hist_tv",
        "gesture_class_tv",
    )
    fair_only = ("still_silence", "median_speed_voiced_cm_s", "gesture_class_tv")

    def pair(value: dict) -> list[float]:
        return [round(value["mean"], 4), round(value["sem"], 4)]

    fair = results.get("fair")
    if fair is not None:
        ref = fair["reference"]
        out["reference"] = {
            "source": fair["source"],
            "kde_fixed": {s: round(v["mean"], 3) for s, v in ref["kde_fixed"].items()},
            **{k: round(ref[k]["mean"], 4) for k in coverage if k in ref},
        }
    for label, m in results["models"].items():
        entry = {
            "kde": {s: [round(v["mean"], 3), round(v["sem"], 3)] for s, v in m["kde"].items()},
            "still_voiced": round(m["still_voiced"]["mean"], 4),
            "speed_hist_tv": round(m["speed_hist_tv"]["mean"], 4),
            "diversity_cm": round(m["diversity_cm"], 3),
        }
        if "gap_fixed" in m:
            entry["gap_fixed"] = {s: round(v, 3) for s, v in m["gap_fixed"].items()}
            entry.update({k: pair(m[k]) for k in fair_only if k in m})
        out["models"][label] = entry
    return out


def run(args: argparse.Namespace) -> int:
    resume: Path | None = None
    try:
        if args.resume is not None:
            if args.config is not None:
                return _fail("--config cannot change a resumed run; use --set", 2)
            resume = args.run_dir / "last.pt" if args.resume == "last" else Path(args.resume)
            base = checkpoint_config(load_checkpoint(resume), resume)
            overrides = list(args.overrides)
            if args.dataset is not None:
                overrides.append(f"data.dataset={json.dumps(str(args.dataset))}")
            config = load_config(None, overrides, base=base)
        else:
            overrides = list(args.overrides)
            if args.dataset is not None:
                overrides.append(f"data.dataset={json.dumps(str(args.dataset))}")
            config = load_config(args.config or DEFAULT_CONFIG_PATH, overrides)
        evaluation = None
        if args.evaluation is not None:
            try:
                evaluation = evaluation_summary(json.loads(args.evaluation.read_text()))
            except (OSError, ValueError, KeyError) as error:
                return _fail(f"{args.evaluation}: not an eval results.json ({error})")
        summary = train(config, args.run_dir, resume=resume, progress=not args.quiet)
    except (ConfigError, CheckpointError, DatasetError, TrainError) as error:
        return _fail(str(error))
    if not distributed_from_env().is_main:
        return 0
    print(
        f"{args.run_dir}: step {summary['step']} ({summary['steps_this_run']} this run, "
        f"{summary['steps_per_s']:.2f} steps/s); best dev KDE {summary['best']['value']} at "
        f"step {summary['best']['step']}"
    )
    if args.export is not None:
        best = args.run_dir / "best.pt"
        source = best if best.is_file() else args.run_dir / "last.pt"
        paths = export_checkpoint(source, args.export, args.name, args.dtype, evaluation)
        if args.golden_dir is not None:
            args.golden_dir.mkdir(parents=True, exist_ok=True)
            target = args.golden_dir / paths["golden"].name
            shutil.move(str(paths["golden"]), target)
            paths["golden"] = target
        if args.critic_dir is not None:
            paths["critic"] = export_critic(source, args.critic_dir, args.name, args.dtype)
        print(f"exported {source}:")
        for path in paths.values():
            print(f"  {path}")
    return 0
