"""Pictures of motion with matplotlib: stick-figure strips, GIFs and a speech/motion timeline.

Views are drawn from the figure's front and from its left side. For the model skeleton (which
faces -Z) the front view looks along +Z, so the figure's left hand appears on the right of the
picture as it would to someone facing it; for other BVH files the front is taken as +Z.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from gesticulate_trainer.skeleton import FPS  # noqa: E402

FAMILY_COLOURS = {
    "still": "#bbbbbb",
    "beat": "#1f77b4",
    "open": "#2ca02c",
    "deictic": "#d62728",
    "nod": "#9467bd",
    "lean": "#ff7f0e",
}


def _views(points: np.ndarray, faces_minus_z: bool) -> tuple[np.ndarray, np.ndarray]:
    """Screen coordinates (..., 2) of the front and the side view."""
    if faces_minus_z:
        # Looking along +Z at a figure facing -Z: screen right is world -X.
        front = np.stack([-points[..., 0], points[..., 1]], axis=-1)
        side = np.stack([-points[..., 2], points[..., 1]], axis=-1)  # forward to the right
    else:
        front = np.stack([points[..., 0], points[..., 1]], axis=-1)
        side = np.stack([points[..., 2], points[..., 1]], axis=-1)
    return front, side


def _draw(ax: plt.Axes, pts2: np.ndarray, bones: list[tuple[int, int]], colour: str) -> None:
    for a, b in bones:
        ax.plot(pts2[[a, b], 0], pts2[[a, b], 1], color=colour, lw=2, solid_capstyle="round")
    ax.plot(pts2[:, 0], pts2[:, 1], "o", color=colour, ms=2)


def _limits(pts2: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    lo, hi = pts2.reshape(-1, 2).min(axis=0), pts2.reshape(-1, 2).max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.1 + 1.0
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def stick_strip(
    points: np.ndarray,
    bones: list[tuple[int, int]],
    frames: list[int],
    out: Path,
    fps: float = FPS,
    faces_minus_z: bool = True,
    trail_points: tuple[int, ...] = (),
    title: str = "",
) -> None:
    """A PNG strip: front view (top row) and side view (bottom row) of the chosen frames.

    `trail_points` (e.g. the hand tips) are drawn with their path over the preceding second.
    """
    front, side = _views(points, faces_minus_z)
    fig, axes = plt.subplots(2, len(frames), figsize=(1.6 * len(frames), 4.0), squeeze=False)
    limits = [_limits(front), _limits(side)]
    trail = int(round(fps))
    for col, k in enumerate(frames):
        for row, view in enumerate((front, side)):
            ax = axes[row, col]
            for p in trail_points:
                path = view[max(0, k - trail) : k + 1, p]
                ax.plot(path[:, 0], path[:, 1], color="#e377c2", lw=1, alpha=0.7)
            _draw(ax, view[k], bones, "#333333")
            ax.set_xlim(*limits[row][0])
            ax.set_ylim(*limits[row][1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"{k / fps:.2f} s", fontsize=8)
    axes[0, 0].set_ylabel("front", fontsize=8)
    axes[1, 0].set_ylabel("side", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def stick_gif(
    points: np.ndarray,
    bones: list[tuple[int, int]],
    out: Path,
    fps: float = FPS,
    faces_minus_z: bool = True,
    start: int = 0,
    end: int | None = None,
) -> None:
    """An animated GIF (front and side view side by side) of frames [start, end)."""
    front, side = _views(points, faces_minus_z)
    end = len(points) if end is None else min(end, len(points))
    fig, (ax_f, ax_s) = plt.subplots(1, 2, figsize=(5, 3))
    limits = [_limits(front[start:end]), _limits(side[start:end])]

    def frame(k: int) -> None:
        for ax, view, lim in ((ax_f, front, limits[0]), (ax_s, side, limits[1])):
            ax.clear()
            _draw(ax, view[k], bones, "#333333")
            ax.set_xlim(*lim[0])
            ax.set_ylim(*lim[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        ax_f.set_title(f"{k / fps:.2f} s", fontsize=8)

    anim = animation.FuncAnimation(fig, frame, frames=range(start, end))
    anim.save(out, writer=animation.PillowWriter(fps=min(fps, 25)))
    plt.close(fig)


def timeline(
    out: Path,
    speed_cm_s: np.ndarray,
    features: np.ndarray | None = None,
    speech: np.ndarray | None = None,
    peaks: np.ndarray | None = None,
    apexes: np.ndarray | None = None,
    units: list[dict] | None = None,
    title: str = "",
) -> None:
    """Speech power, effector speed, prosodic peaks, apexes and labelled gesture units (20 fps)."""
    t = np.arange(len(speed_cm_s)) / FPS
    rows = 2 if features is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(10, 1.8 * rows + 0.6), sharex=True, squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, speed_cm_s, color="#333333", lw=1)
    ax.set_ylabel("speed cm/s", fontsize=8)
    for unit in units or []:
        colour = FAMILY_COLOURS.get(unit["family"], "#dddddd")
        ax.axvspan(unit["start_s"], unit["end_s"], color=colour, alpha=0.25, lw=0)
        ax.text(unit["start_s"], ax.get_ylim()[1] * 0.9, unit["family"], fontsize=6, color=colour)
    if apexes is not None and len(apexes):
        ax.plot(apexes / FPS, speed_cm_s[apexes], "v", color="#d62728", ms=4, label="apex")
    if peaks is not None:
        for p in peaks:
            ax.axvline(p / FPS, color="#2ca02c", lw=0.6, alpha=0.7)
    if features is not None:
        ax2 = axes[1, 0]
        n = min(len(features), len(t))
        ax2.plot(t[:n], features[:n, 0], color="#1f77b4", lw=1)
        ax2.set_ylabel("power dB", fontsize=8)
        if speech is not None:
            lo, hi = ax2.get_ylim()
            ax2.fill_between(t[:n], lo, hi, where=speech[:n], color="#1f77b4", alpha=0.1, lw=0)
        if peaks is not None:
            for p in peaks:
                ax2.axvline(p / FPS, color="#2ca02c", lw=0.6, alpha=0.7)
    axes[-1, 0].set_xlim(0.0, len(speed_cm_s) / FPS)
    axes[-1, 0].set_xlabel("time s", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def family_sheet(
    examples: list[tuple[str, np.ndarray, list[int], int]],
    bones: list[tuple[int, int]],
    out: Path,
    trail_points: tuple[int, ...] = (),
    fps: float = FPS,
) -> None:
    """One row per gesture example: (label, points (frames, P, 3), frames to draw, apex frame).

    Each row shows the chosen frames from the front, then the apex from the side.
    """
    cols = max(len(f) for _, _, f, _ in examples) + 1
    fig, axes = plt.subplots(
        len(examples), cols, figsize=(1.25 * cols, 1.5 * len(examples)), squeeze=False
    )
    for row, (label, points, frames, apex) in enumerate(examples):
        front, side = _views(points, True)
        lim_f, lim_s = _limits(front[frames]), _limits(side[frames])
        for col in range(cols):
            ax = axes[row, col]
            ax.set_xticks([])
            ax.set_yticks([])
            if col < len(frames):
                k, view, lim = frames[col], front, lim_f
            elif col == cols - 1:
                k, view, lim = apex, side, lim_s
            else:
                ax.axis("off")
                continue
            for p in trail_points:
                path = view[max(0, k - int(fps)) : k + 1, p]
                ax.plot(path[:, 0], path[:, 1], color="#e377c2", lw=1, alpha=0.7)
            colour = FAMILY_COLOURS.get(label.split()[0], "#333333")
            _draw(ax, view[k], bones, colour if k == apex else "#333333")
            ax.set_xlim(*lim[0])
            ax.set_ylim(*lim[1])
            ax.set_aspect("equal")
            title = f"{k / fps:.2f} s" + (" apex" if k == apex else "")
            ax.set_title(title if col < cols - 1 else "side, apex", fontsize=6)
        axes[row, 0].set_ylabel(label, fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
