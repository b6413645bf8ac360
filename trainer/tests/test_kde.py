"""The KDE protocol on data whose log-likelihood is known analytically."""

import math

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from gesticulate_trainer import kde


def gaussian_expected_ll(sigma: float, dim: int) -> float:
    """E[log N(x; 0, sigma^2 I)] for x ~ N(0, sigma^2 I): -d/2 log(2 pi sigma^2) - d/2."""
    return -0.5 * dim * math.log(2 * math.pi * sigma**2) - 0.5 * dim


def test_one_point_kde_is_the_gaussian_density():
    rng = np.random.default_rng(0)
    centre, query = rng.normal(size=(1, 3)), rng.normal(size=(5, 3))
    expected = multivariate_normal(centre[0], 0.7**2 * np.eye(3)).logpdf(query)
    np.testing.assert_allclose(kde.log_density(centre, query, 0.7), expected, rtol=1e-12)


def test_leave_one_out_drops_each_points_own_kernel():
    x = np.random.default_rng(1).normal(size=(7, 2))
    h = 0.5
    got = kde.log_density(x, x, h, leave_one_out=True)
    for i in range(len(x)):
        others = np.delete(x, i, axis=0)
        density = np.mean([multivariate_normal(o, h * h * np.eye(2)).pdf(x[i]) for o in others])
        assert got[i] == pytest.approx(math.log(density), rel=1e-10)


def test_folds_are_contiguous_like_kfold():
    assert kde.fold_bounds(10, 3) == [(0, 4), (4, 7), (7, 10)]


@pytest.mark.parametrize(("sigma", "dim"), [(1.0, 1), (3.0, 2), (0.01, 3)])
def test_kde_of_gaussian_samples_recovers_the_analytic_log_likelihood(sigma, dim):
    rng = np.random.default_rng(42)
    fit = rng.normal(scale=sigma, size=(2000, dim))
    query = rng.normal(scale=sigma, size=(2000, dim))
    score = kde.kde_score(fit, query)
    expected = gaussian_expected_ll(sigma, dim)
    # A KDE smooths the density (bias of order h^2), so it sits slightly below the truth.
    assert score.mean == pytest.approx(expected, abs=0.04 * dim + 3 * score.sem)
    assert score.mean < expected + 2 * score.sem
    assert not score.search.at_edge
    # Silverman's rule of thumb for the scale of the bandwidth.
    silverman = sigma * (4 / (dim + 2)) ** (1 / (dim + 4)) * len(fit) ** (-1 / (dim + 4))
    assert 0.4 * silverman < score.search.bandwidth < 2.5 * silverman


def test_grid_widens_when_the_optimum_sits_at_its_edge():
    rng = np.random.default_rng(3)
    small = kde.select_bandwidth(rng.normal(scale=0.001, size=(300, 2)))
    assert small.widened >= 2 and small.bandwidth < 0.01 and not small.at_edge
    assert min(small.grid) < 0.01
    large = kde.select_bandwidth(rng.normal(scale=300.0, size=(300, 2)))
    assert large.widened >= 1 and large.bandwidth > 10 and not large.at_edge
    capped = kde.select_bandwidth(rng.normal(scale=0.001, size=(300, 2)), max_widen=1)
    assert capped.widened == 1 and capped.at_edge


def test_a_wrong_model_scores_lower_than_the_right_one():
    rng = np.random.default_rng(5)
    truth = rng.normal(size=(1000, 2))
    right = kde.kde_score(rng.normal(size=(1000, 2)), truth).mean
    collapsed = kde.kde_score(rng.normal(scale=0.2, size=(1000, 2)), truth).mean
    shifted = kde.kde_score(rng.normal(loc=1.5, size=(1000, 2)), truth).mean
    assert right > shifted + 1.0 and right > collapsed + 1.0


@pytest.mark.parametrize(
    ("sigma", "bandwidth", "dim"), [(1.0, 0.5, 1), (2.0, 1.0, 3), (0.05, 0.02, 4)]
)
def test_fixed_bandwidth_kde_of_gaussians_gives_the_analytic_log_likelihood(sigma, bandwidth, dim):
    # At a fixed h the KDE of N(0, s^2 I) samples tends to N(0, (s^2 + h^2) I), whose expected
    # log-likelihood under N(0, s^2 I) queries is known in closed form.
    rng = np.random.default_rng(7)
    fit = rng.normal(scale=sigma, size=(4000, dim))
    query = rng.normal(scale=sigma, size=(3000, dim))
    score = kde.fixed_bandwidth_score(fit, query, bandwidth)
    expected = kde.gaussian_expected_log_likelihood(sigma, bandwidth, dim)
    assert score.bandwidth == bandwidth
    assert score.mean == pytest.approx(expected, abs=0.01 * dim + 3 * score.sem)
    # The bandwidth really is the one given: another one gives another (analytic) value.
    other = kde.fixed_bandwidth_score(fit, query, 3 * bandwidth)
    assert other.mean == pytest.approx(
        kde.gaussian_expected_log_likelihood(sigma, 3 * bandwidth, dim),
        abs=0.01 * dim + 3 * other.sem,
    )
    assert other.mean < score.mean - 0.05 * dim
