"""SpatioTemporalGP against the dense reference: incremental vs batch, grid, duplicates, jitter."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.stats

from stipp_planner.errors import InvalidInputError, NumericalError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.linalg import cholesky_with_jitter
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.gp.reference import dense_posterior

HYPERS = [
    GPHyperparameters(30.0, 20.0),
    GPHyperparameters(100.0, 100.0, outputscale=2.0, noise_variance=0.05, spatial_nu=2.5),
    GPHyperparameters(50.0, 10.0, spatial_kernel="rbf", temporal_kernel="matern",
                      temporal_nu=0.5),
    GPHyperparameters(30.0, 20.0).spatial_only(),
]


def _data(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = np.column_stack([rng.uniform(0, 200, n), rng.uniform(0, 200, n), rng.uniform(0, 50, n)])
    return x, np.sin(x[:, 0] / 40.0) + 0.1 * x[:, 2] / 50.0 + rng.normal(0, 0.1, n)


@pytest.mark.parametrize("hyper", HYPERS, ids=lambda h: f"{h.spatial_kernel}-{h.temporal_kernel}")
def test_incremental_batch_and_dense_agree(hyper: GPHyperparameters) -> None:
    rng = np.random.default_rng(10)
    x, y = _data(rng, 40)
    noise = rng.uniform(0.005, 0.05, 40)
    q = np.column_stack([rng.uniform(0, 200, 30), rng.uniform(0, 200, 30),
                         rng.uniform(0, 60, 30)])
    batch = SpatioTemporalGP(hyper, mean=0.3)
    batch.add_observations(x, y, noise)
    inc = SpatioTemporalGP(hyper, mean=0.3)
    for i in range(0, 40, 3):  # one to three at a time
        inc.add_observations(x[i : i + 3], y[i : i + 3], noise[i : i + 3])
    ref_mean, ref_var = dense_posterior(hyper, x, y, q, mean=0.3, noise=noise)
    for gp in (batch, inc):
        mean, var = gp.predict(q)
        np.testing.assert_allclose(mean, ref_mean, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(var, ref_var, rtol=1e-10, atol=1e-13)
    assert inc.n_observations == 40
    np.testing.assert_array_equal(inc.X, x)
    np.testing.assert_array_equal(inc.noise_variances, noise)


@pytest.mark.parametrize("hyper", HYPERS[:2] + HYPERS[3:], ids=["m32-rbf", "m52-rbf", "none"])
def test_predict_grid_matches_dense_at_grid_points(hyper: GPHyperparameters) -> None:
    rng = np.random.default_rng(11)
    x, y = _data(rng, 25)
    grid = QueryGrid.regular((0, 200, 0, 150), (0, 60), nx=7, ny=5, nt=6)
    gp = SpatioTemporalGP(hyper, mean=-0.2)
    gp.add_observations(x, y)
    mean, var = gp.predict_grid(grid)
    assert mean.shape == var.shape == (6, 5, 7)
    ref_mean, ref_var = dense_posterior(hyper, x, y, grid.points(), mean=-0.2)
    np.testing.assert_allclose(mean.ravel(), ref_mean, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(var.ravel(), ref_var, rtol=1e-10, atol=1e-13)


def test_prior_without_observations() -> None:
    gp = SpatioTemporalGP(GPHyperparameters(30.0, 20.0, outputscale=1.5), mean=4.0)
    mean, var = gp.predict(np.zeros((3, 3)))
    np.testing.assert_array_equal(mean, 4.0)
    np.testing.assert_array_equal(var, 1.5)
    gm, gv = gp.predict_grid(QueryGrid.regular((0, 1, 0, 1), (0, 1), 2, 2, 2))
    assert np.all(gm == 4.0) and np.all(gv == 1.5)


def test_log_marginal_likelihood_matches_scipy() -> None:
    rng = np.random.default_rng(12)
    h = HYPERS[1]
    x, y = _data(rng, 30)
    gp = SpatioTemporalGP(h, mean=0.5)
    gp.add_observations(x[:10], y[:10])
    gp.add_observations(x[10:], y[10:])
    from stipp_planner.gp.kernels import SeparableKernel

    cov = SeparableKernel(h)(x, x) + h.noise_variance * np.eye(30)
    expected = scipy.stats.multivariate_normal(np.full(30, 0.5), cov).logpdf(y)
    assert gp.log_marginal_likelihood() == pytest.approx(expected, rel=1e-11)


def test_duplicate_inputs_act_like_one_reading_with_half_the_noise() -> None:
    h = GPHyperparameters(30.0, 20.0, noise_variance=0.04)
    q = np.array([[5.0, 5.0, 1.0], [40.0, 10.0, 3.0]])
    dup = SpatioTemporalGP(h)
    # Readings that agree within their noise (a contradicting pair, e.g. 1 and 3 with noise
    # 0.04, is a 7-sigma event the conditioning guard damps: gp.conditioning).
    dup.add_observations([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [1.8, 2.2])
    assert dup.conditioning_raised == 0
    one = SpatioTemporalGP(h)
    one.add_observations([[0.0, 0.0, 0.0]], [2.0], noise_variance=0.02)
    for a, b in zip(dup.predict(q), one.predict(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)


def test_jitter_warning_for_duplicates_with_vanishing_noise() -> None:
    h = GPHyperparameters(30.0, 20.0, noise_variance=1e-15)
    gp = SpatioTemporalGP(h)
    gp.add_observations([[0.0, 0.0, 0.0]], [1.0])
    with pytest.warns(RuntimeWarning, match=r"added jitter .* Fix: increase noise_variance"):
        gp.add_observations([[0.0, 0.0, 0.0]], [1.0])
    mean, var = gp.predict([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    assert np.all(np.isfinite(mean)) and np.all(var >= 0.0)
    assert mean[0] == pytest.approx(1.0, abs=1e-6)


def test_no_warning_for_well_conditioned_data() -> None:
    rng = np.random.default_rng(13)
    gp = SpatioTemporalGP(HYPERS[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gp.add_observations(*_data(rng, 50))


def test_cholesky_raises_numerical_error_when_jitter_cannot_help() -> None:
    with pytest.raises(NumericalError, match="expected a positive definite matrix"):
        cholesky_with_jitter(-np.eye(3), context="test matrix")


@pytest.mark.parametrize(
    ("x", "y", "noise", "message"),
    [
        (np.zeros((2, 2)), np.zeros(2), None, r"X: expected an array of shape \(k, 3\)"),
        (np.array([[0.0, np.nan, 1.0]]), [1.0], None, "X: expected finite values, received nan"),
        (np.zeros((2, 3)), np.zeros(3), None, r"y: expected shape \(2,\)"),
        (np.zeros((1, 3)), [np.inf], None, "y: expected finite values"),
        (np.zeros((1, 3)), [0.0], -0.1, "noise_variance: expected positive noise variances"),
        (np.zeros((2, 3)), [0.0, 0.0], [0.1], r"noise_variance: expected shape \(2,\)"),
        ("abc", [0.0], None, "X: expected a numeric array"),
    ],
)
def test_add_observations_error_paths(x: object, y: object, noise: object, message: str) -> None:
    gp = SpatioTemporalGP(HYPERS[0])
    with pytest.raises(InvalidInputError, match=message):
        gp.add_observations(x, y, noise)  # type: ignore[arg-type]
    assert gp.n_observations == 0


def test_constructor_and_query_error_paths() -> None:
    with pytest.raises(InvalidInputError, match="expected GPHyperparameters, received dict"):
        SpatioTemporalGP({"spatial_lengthscale": 1.0})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="expected a finite prior mean, received nan"):
        SpatioTemporalGP(HYPERS[0], mean=float("nan"))
    gp = SpatioTemporalGP(HYPERS[0])
    with pytest.raises(InvalidInputError, match=r"X: expected an array of shape \(k, 3\)"):
        gp.predict(np.zeros((4, 4)))
    with pytest.raises(InvalidInputError, match="predict_grid: expected a QueryGrid"):
        gp.predict_grid(np.zeros((4, 3)))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="read-only"):
        gp.X[...] = 1.0
