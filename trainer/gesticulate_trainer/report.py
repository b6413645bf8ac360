"""The evaluation's report: `report.md` (the tables of both KDE protocols and the mode-coverage
measures), `results.json` and the Fig. 4/5-style speed plots, from what
`evaluate.evaluate_models` returns."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gesticulate_trainer import motion_stats
from gesticulate_trainer.evaluate import SPACES, SPEED_BINS_CM_S, speed_histogram
from gesticulate_trainer.skeleton import FPS
from gesticulate_trainer.synth.gestures import FAMILIES


def _fmt(stat: dict[str, float], digits: int = 2, scale: float = 1.0) -> str:
    mean, sem = stat["mean"] * scale, stat["sem"] * scale
    if math.isnan(sem):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {sem:.{digits}f}"


def _row(label: str, cells: list[str]) -> str:
    return f"| {label} | " + " | ".join(cells) + " |"


def _gap_by_family_lines(models: dict[str, Any]) -> list[str]:
    """The table of where each model's fixed-bandwidth gap lies, by gesture family."""
    parts = [m["gap_by_family"] for m in models.values() if "gap_by_family" in m]
    if not parts:
        return []
    families = [f for f in (*FAMILIES, "unknown") if any(f in p[s] for p in parts for s in SPACES)]
    lines = [
        "",
        "Where the fixed-bandwidth gap lies (nats): each gesture family's share, the reference's "
        "minus the model's log-likelihood summed over the family's ground-truth frames and "
        "divided by all frames, so a row adds up to its gap; the last column is the share of "
        "the gap held by the worst-scored tenth of the frames.",
        "",
        "| | " + " | ".join(families) + " | worst tenth |",
        "|---|" + "---|" * (len(families) + 1),
    ]
    for label, m in models.items():
        if "gap_by_family" not in m:
            continue
        for s in SPACES:
            g = m["gap_by_family"][s]
            cells = [f"{g[f]:.2f}" if f in g else "–" for f in families]
            lines.append(_row(f"{label}, {s}", [*cells, f"{100 * g['top_decile_share']:.0f} %"]))
    return lines


def report_markdown(results: dict[str, Any], title: str, split_name: str) -> str:
    gt = results["ground_truth"]
    models = results["models"]
    fair = results.get("fair", {})
    ref = fair.get("reference")
    dash = ["–"] * len(SPACES)

    def fixed(m: dict[str, Any]) -> list[str]:
        return [_fmt(m["kde_fixed"][s]) for s in SPACES] if "kde_fixed" in m else dash

    bw = fair.get("bandwidths", {})
    lines = [
        f"# {title}",
        "",
        f"Split `{split_name}`: {results['files']} files, {results['frames']} frames "
        f"({results['frames'] / FPS / 60:.1f} min at {FPS} fps). Model rows: mean ± standard "
        "error over generations with different noise.",
        "",
        "## KDE log-likelihood of the ground truth (nats per frame, higher is better)",
        "",
        "Fixed bandwidth (the fair protocol): a KDE of each generation at one bandwidth per space, "
        f"chosen once by CV on the {fair.get('source', '?')} ("
        + ", ".join(f"{s} {bw[s]:.3g}" for s in SPACES if s in bw)
        + f"), the same for every row; rotations on the {len(fair.get('live_rotation_dims', []))} "
        "live dimensions. Paper protocol: the bandwidth by CV on each row's own frames, all 36 "
        "rotation dimensions.",
        "",
        "| | "
        + " | ".join(f"{s} fixed" for s in SPACES)
        + " | "
        + " | ".join(f"{s} paper" for s in SPACES)
        + " |",
        "|---|" + "---|" * (2 * len(SPACES)),
        _row("ground truth on itself", dash + [f"{gt['kde_self'][s]['mean']:.2f}" for s in SPACES]),
        _row(
            "ground truth, leave-one-out",
            dash + [f"{gt['kde_leave_one_out'][s]['mean']:.2f}" for s in SPACES],
        ),
    ]
    if "kde_train_split" in gt:
        lines.append(
            _row(
                "ground truth of the train split",
                dash + [f"{gt['kde_train_split'][s]['mean']:.2f}" for s in SPACES],
            )
        )
    if ref is not None:
        lines.append(_row("re-sampled corpus generator (reference)", fixed(ref) + dash))
    for label, m in models.items():
        lines.append(_row(label, fixed(m) + [_fmt(m["kde"][s]) for s in SPACES]))
    for label, m in models.items():
        paper_gap = [f"{gt['kde_self'][s]['mean'] - m['kde'][s]['mean']:.2f}" for s in SPACES]
        fixed_gap = [f"{m['gap_fixed'][s]:.2f}" for s in SPACES] if "gap_fixed" in m else dash
        lines.append(
            _row(f"gap to {label} (fixed: reference; paper: GT on itself)", fixed_gap + paper_gap)
        )
    lines += _gap_by_family_lines(models)
    lines += [
        "",
        "Paper-protocol bandwidths (CV on generated frames): "
        + "; ".join(
            f"{label}: "
            + ", ".join(f"{s} {np.mean(m['kde'][s]['bandwidths']):.3g}" for s in SPACES)
            for label, m in models.items()
        ),
        "",
        "## Mode coverage",
        "",
        "| | still while voiced (%) | still in silence (%) | median speed voiced (cm/s) "
        "| speed histogram TV | speed W1 (cm/s) | diversity (cm) |",
        "|---|---|---|---|---|---|---|",
        f"| ground truth | {100 * gt['still_voiced']:.1f} | "
        f"{100 * gt.get('still_silence', float('nan')):.1f} | "
        f"{gt.get('median_speed_voiced_cm_s', float('nan')):.1f} | 0 | 0 | "
        f"{gt['diversity_cm']:.2f} |",
    ]
    rows = ([("re-sampled corpus generator (reference)", ref)] if ref is not None else []) + list(
        models.items()
    )
    for label, m in rows:
        lines.append(
            f"| {label} | {_fmt(m['still_voiced'], 1, 100.0)} | "
            f"{_fmt(m['still_silence'], 1, 100.0) if 'still_silence' in m else '–'} | "
            f"{_fmt(m['median_speed_voiced_cm_s'], 1) if 'median_speed_voiced_cm_s' in m else '–'}"
            f" | {_fmt(m['speed_hist_tv'], 3)} | {_fmt(m['speed_w1_cm_s'], 1)} | "
            f"{m['diversity_cm']:.2f} |"
        )
    if "gesture_classes" in gt:
        names = list(gt["gesture_classes"])
        lines += [
            "",
            "## Gesture classes (share of 1.5 s windows, classifier fitted on the train split)",
            "",
            "| | " + " | ".join(names) + " | TV to ground truth |",
            "|---|" + "---|" * (len(names) + 1),
            "| ground truth | "
            + " | ".join(f"{100 * gt['gesture_classes'][c]:.1f}%" for c in names)
            + " | 0 |",
        ]
        for label, m in rows:
            if "gesture_classes" in m:
                lines.append(
                    f"| {label} | "
                    + " | ".join(f"{100 * m['gesture_classes'][c]:.1f}%" for c in names)
                    + f" | {_fmt(m['gesture_class_tv'], 3)} |"
                )
    lines += [
        "",
        f"Still: effector speed below {motion_stats.STILL_SPEED_CM_S} cm/s; silence: at least "
        f"{motion_stats.SILENCE_MARGIN_S} s from speech. The reference's TVs are the floors a "
        "perfect model reaches. Diversity: hand-tip distance between two generations for the "
        "same audio (ground truth: between takes of the same utterance).",
        "",
        "![Effector speed distribution](fig4_speed_histogram.png)",
        "",
        "![Effector speed over time](fig5_speed_over_time.png)",
        "",
    ]
    return "\n".join(lines)


def plot_figures(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Fig. 4-like speed histograms and a Fig. 5-like speed-over-time plot of the first file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plots = results["_plots"]
    truth, models = plots["truth_speed"], plots["models"]

    def figure(
        name: str, size: tuple[float, float], x: np.ndarray, curve: Any, labels: dict
    ) -> Path:
        fig, ax = plt.subplots(figsize=size)
        ax.plot(x, curve(truth), "k-", lw=2, label="ground truth")
        for label, speed in models.items():
            ax.plot(x, curve(speed), lw=1.5, label=label)
        ax.set(**labels)
        ax.legend()
        fig.tight_layout()
        path = out_dir / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    centres = 0.5 * (SPEED_BINS_CM_S[1:] + SPEED_BINS_CM_S[:-1])
    histogram = {
        "xlabel": "effector speed (cm/s)",
        "ylabel": "fraction of frames",
        "yscale": "log",
        "title": "Speed distribution",
    }
    over_time = {
        "xlabel": "time (s)",
        "ylabel": "effector speed (cm/s)",
        "title": "Per-frame speed, first file of the split",
    }
    return [
        figure("fig4_speed_histogram.png", (7, 4), centres, speed_histogram, histogram),
        figure(
            "fig5_speed_over_time.png",
            (9, 3.5),
            np.arange(len(truth[0])) / FPS,
            lambda speeds: speeds[0],
            over_time,
        ),
    ]


def write_report(results: dict[str, Any], out_dir: Path, title: str, split_name: str) -> Path:
    """Writes results.json, report.md and the two figures into `out_dir`; returns report.md."""
    out_dir.mkdir(parents=True, exist_ok=True)
    clean = {k: v for k, v in results.items() if k != "_plots"}
    (out_dir / "results.json").write_text(json.dumps(clean, indent=1) + "\n")
    plot_figures(results, out_dir)
    path = out_dir / "report.md"
    path.write_text(report_markdown(results, title, split_name))
    return path
