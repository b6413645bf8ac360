"""Gaussian kernel density estimation for the paper's evaluation protocol.

The paper scores a model by the log-likelihood of held-out ground-truth frames under a Gaussian
KDE fitted on generated frames, its bandwidth chosen by 3-fold cross-validation over a grid
(the authors use scikit-learn's GridSearchCV over logspace(-1, 1, 20), whose folds are
contiguous, not shuffled). Consecutive motion frames are nearly identical, so shuffled folds
would leak neighbours into the held-out fold and pick a too-small bandwidth; we keep contiguous
folds. The authors' grid is too narrow for radians and centimetres alike, so the grid is
widened by a decade at a time while the best bandwidth sits at either end.

Kernel: isotropic N(0, h^2 I), so log p(q) = logsumexp_j(-|q - x_j|^2 / 2h^2) - log n
- d/2 log(2 pi h^2), in nats. Computed in float64 with torch, in blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

BLOCK_ROWS = 2048


def _squared_distances(query: torch.Tensor, data: torch.Tensor) -> torch.Tensor:
    """(m, n) squared Euclidean distances, never negative."""
    d2 = (query * query).sum(1, keepdim=True) - 2.0 * query @ data.T + (data * data).sum(1)[None, :]
    return d2.clamp_(min=0.0)


def _log_density_from_d2(d2: torch.Tensor, n: int, dim: int, bandwidth: float) -> torch.Tensor:
    log_norm = math.log(n) + 0.5 * dim * math.log(2.0 * math.pi * bandwidth * bandwidth)
    return torch.logsumexp(-d2 / (2.0 * bandwidth * bandwidth), dim=1) - log_norm


def log_density(
    data: np.ndarray, query: np.ndarray, bandwidth: float, leave_one_out: bool = False
) -> np.ndarray:
    """log p(query_i) (m,) under the KDE of `data` (n, d).

    With `leave_one_out`, `query` must be `data` and each point's own kernel is left out (the
    density is then over the other n - 1 points).
    """
    x = torch.as_tensor(np.asarray(data, dtype=np.float64))
    q = torch.as_tensor(np.asarray(query, dtype=np.float64))
    if x.ndim != 2 or q.ndim != 2 or x.shape[1] != q.shape[1]:
        raise ValueError(f"data {tuple(x.shape)} and query {tuple(q.shape)} must be (n, d), (m, d)")
    if leave_one_out and (q.shape != x.shape or len(x) < 2):
        raise ValueError("leave_one_out needs query == data with at least 2 points")
    n = len(x) - 1 if leave_one_out else len(x)
    out = []
    for a in range(0, len(q), BLOCK_ROWS):
        d2 = _squared_distances(q[a : a + BLOCK_ROWS], x)
        if leave_one_out:
            rows = torch.arange(d2.shape[0])
            d2[rows, rows + a] = math.inf
        out.append(_log_density_from_d2(d2, n, x.shape[1], bandwidth))
    return torch.cat(out).numpy()


def fold_bounds(n: int, folds: int) -> list[tuple[int, int]]:
    """Contiguous [start, end) folds as scikit-learn's KFold makes them (first folds longer)."""
    sizes = [n // folds + (1 if i < n % folds else 0) for i in range(folds)]
    bounds, start = [], 0
    for size in sizes:
        bounds.append((start, start + size))
        start += size
    return bounds


class _Folds:
    """Contiguous CV folds of one data set with their squared distances, computed once and
    reused for every bandwidth tried."""

    def __init__(self, data: np.ndarray, folds: int) -> None:
        x = torch.as_tensor(np.asarray(data, dtype=np.float64))
        if len(x) < folds:
            raise ValueError(f"{len(x)} points cannot be split into {folds} folds")
        self.dim = x.shape[1]
        self.parts = []
        for a, b in fold_bounds(len(x), folds):
            train = torch.cat([x[:a], x[b:]])
            self.parts.append((len(train), _squared_distances(x[a:b], train)))
        self.cache: dict[float, float] = {}

    def score(self, bandwidth: float) -> float:
        if bandwidth not in self.cache:
            per_fold = [
                _log_density_from_d2(d2, n, self.dim, bandwidth).mean().item()
                for n, d2 in self.parts
            ]
            self.cache[bandwidth] = float(np.mean(per_fold))
        return self.cache[bandwidth]


def cv_log_likelihood(data: np.ndarray, bandwidths: np.ndarray, folds: int = 3) -> np.ndarray:
    """Mean held-out log-likelihood per bandwidth over contiguous folds (GridSearchCV's score:
    the mean over folds of each fold's mean per-point log-likelihood)."""
    cv = _Folds(data, folds)
    return np.array([cv.score(float(h)) for h in bandwidths])


@dataclass(frozen=True)
class BandwidthSearch:
    bandwidth: float
    grid: tuple[float, ...]
    cv_scores: tuple[float, ...]
    widened: int  # how many decades were added to the starting grid
    at_edge: bool  # the optimum still sits at an end of the (widened) grid


def select_bandwidth(
    data: np.ndarray,
    grid_min: float = 0.1,
    grid_max: float = 10.0,
    points: int = 20,
    folds: int = 3,
    max_widen: int = 8,
) -> BandwidthSearch:
    """Bandwidth maximising the cross-validated log-likelihood, widening the grid at its edges.

    Each widening adds one decade below (optimum at the low end) or above (high end) at the
    same density of points as the starting grid.
    """
    per_decade = (points - 1) / max(math.log10(grid_max / grid_min), 1e-12)
    lo, hi = math.log10(grid_min), math.log10(grid_max)
    widened = 0
    cv = _Folds(data, folds)
    while True:
        count = int(round((hi - lo) * per_decade)) + 1
        grid = np.logspace(lo, hi, count)
        scores = np.array([cv.score(float(h)) for h in grid])
        scores = np.where(np.isfinite(scores), scores, -np.inf)
        best = int(np.argmax(scores))
        at_edge = best in (0, len(grid) - 1)
        if not at_edge or widened >= max_widen:
            return BandwidthSearch(
                float(grid[best]),
                tuple(map(float, grid)),
                tuple(map(float, scores)),
                widened,
                at_edge,
            )
        if best == 0:
            lo -= 1.0
        else:
            hi += 1.0
        widened += 1


@dataclass(frozen=True)
class KdeScore:
    """Mean log-likelihood (nats per frame) of the query under the KDE, its standard error over
    query points, and how the bandwidth was found."""

    mean: float
    sem: float
    search: BandwidthSearch

    def to_json(self) -> dict[str, float | bool | int]:
        return {
            "mean": self.mean,
            "sem": self.sem,
            "bandwidth": self.search.bandwidth,
            "widened": self.search.widened,
            "at_edge": self.search.at_edge,
        }


def kde_score(
    fit: np.ndarray,
    query: np.ndarray,
    grid_min: float = 0.1,
    grid_max: float = 10.0,
    points: int = 20,
    folds: int = 3,
    max_widen: int = 8,
    leave_one_out: bool = False,
) -> KdeScore:
    """The paper's score: KDE fitted on `fit` (bandwidth by CV on `fit`), mean log-likelihood of
    `query`. `leave_one_out` scores `fit` on itself without each point's own kernel."""
    search = select_bandwidth(fit, grid_min, grid_max, points, folds, max_widen)
    ll = log_density(fit, query, search.bandwidth, leave_one_out=leave_one_out)
    sem = float(ll.std(ddof=1) / math.sqrt(len(ll))) if len(ll) > 1 else float("nan")
    return KdeScore(float(ll.mean()), sem, search)


def even_subsample(x: np.ndarray, max_rows: int) -> np.ndarray:
    """At most `max_rows` rows, evenly spaced in time (keeps the folds contiguous in time)."""
    if len(x) <= max_rows:
        return x
    return x[np.linspace(0, len(x) - 1, max_rows).round().astype(np.int64)]


@dataclass(frozen=True)
class FixedScore:
    """Mean log-likelihood (nats per frame) of the query under the KDE at a given bandwidth,
    its standard error over query points, and each query point's log-likelihood (where a gap
    lies, `evaluate.gap_by_family`)."""

    mean: float
    sem: float
    bandwidth: float
    log_likelihoods: np.ndarray = field(repr=False, compare=False)

    def to_json(self) -> dict[str, float]:
        return {"mean": self.mean, "sem": self.sem, "bandwidth": self.bandwidth}


def fixed_bandwidth_score(fit: np.ndarray, query: np.ndarray, bandwidth: float) -> FixedScore:
    """KDE fitted on `fit` at `bandwidth` (no search), mean log-likelihood of `query`.

    The fair protocol: one bandwidth per space, chosen once (by CV on a reference, see
    `evaluate`), used for every model, so that a blurrier model cannot buy a wider kernel.
    """
    ll = log_density(fit, query, bandwidth)
    sem = float(ll.std(ddof=1) / math.sqrt(len(ll))) if len(ll) > 1 else float("nan")
    return FixedScore(float(ll.mean()), sem, float(bandwidth), ll)


def gaussian_expected_log_likelihood(sigma: float, bandwidth: float, dim: int) -> float:
    """E log p(q) for q ~ N(0, sigma^2 I) under the large-sample KDE of N(0, sigma^2 I) data at
    `bandwidth`, i.e. under N(0, (sigma^2 + h^2) I): -d/2 log(2 pi s2) - d/2 sigma^2 / s2."""
    s2 = sigma * sigma + bandwidth * bandwidth
    return -0.5 * dim * math.log(2.0 * math.pi * s2) - 0.5 * dim * sigma * sigma / s2
