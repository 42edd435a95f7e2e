"""The bounded-cost GP policy (``stipp_planner.gp.bounded``) against the exact posterior.

Oracles: the closed form of the RBF window, the Matern correlation at the bisected radius, the
exact :class:`SpatioTemporalGP` (identical when nothing is merged or dropped; equal for
coincident readings, which merge exactly), and the invariants of the cap and the window.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.bounded import (
    BoundedPolicy,
    BoundedSpatioTemporalGP,
    correlation_radius,
    temporal_window,
)
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import matern_correlation
from stipp_planner.gp.posterior import SpatioTemporalGP

HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)


def stream(rng: np.random.Generator, t_end: float, rate: float, speed: float = 20.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """A vehicle on a bouncing straight line through [0, 500]^2, sampled at ``rate`` Hz."""
    t = np.arange(0.0, t_end, 1.0 / rate)
    x = np.abs((100.0 + speed * 0.8 * t) % 1000.0 - 500.0)
    y = np.abs((50.0 + speed * 0.6 * t) % 1000.0 - 500.0)
    X = np.column_stack([x, y, t])  # noqa: N806
    f = np.sin(x / 60.0) * np.cos(y / 80.0) + 0.3 * np.sin(t / 15.0)
    return X, f + rng.normal(0.0, 0.1, t.size)


def test_rbf_window_is_the_closed_form() -> None:
    for eps in (1e-2, 1e-3, 1e-6):
        w = temporal_window(HYPER, eps)
        assert w == pytest.approx(20.0 * math.sqrt(2.0 * math.log(1.0 / eps)), rel=1e-15)
        assert math.exp(-0.5 * (w / 20.0) ** 2) == pytest.approx(eps, rel=1e-12)
    assert temporal_window(HYPER.replace(temporal_kernel="none"), 1e-3) == math.inf


@pytest.mark.parametrize("nu", [0.5, 1.5, 2.5])
def test_matern_radius_hits_epsilon(nu: float) -> None:
    r = correlation_radius("matern", nu, 1e-3)
    assert float(matern_correlation(np.array(r), nu)) == pytest.approx(1e-3, rel=1e-9)
    hyper = HYPER.replace(temporal_kernel="matern", temporal_nu=nu)
    assert temporal_window(hyper, 1e-3) == pytest.approx(20.0 * r, rel=1e-15)


@pytest.mark.parametrize("kwargs,message", [
    ({"epsilon": 0.0}, "BoundedPolicy.epsilon: expected a number in (0, 1), received 0.0"),
    ({"epsilon": 1.0}, "BoundedPolicy.epsilon: expected a number in (0, 1), received 1.0"),
    ({"merge_fraction": -0.1}, "BoundedPolicy.merge_fraction: expected a number in [0, 1]"),
    ({"max_observations": 0}, "BoundedPolicy.max_observations: expected an integer >= 1"),
    ({"slack_fraction": 0.0}, "BoundedPolicy.slack_fraction: expected a finite number > 0"),
])
def test_policy_rejects_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(InvalidInputError) as exc:
        BoundedPolicy(**kwargs)
    assert message in str(exc.value)


def test_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="expected kind 'rbf' or 'matern', received 'x'"):
        correlation_radius("x", 1.5, 1e-3)
    with pytest.raises(InvalidInputError, match="expected a BoundedPolicy, received dict"):
        BoundedSpatioTemporalGP(HYPER, {})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="expected a finite prior mean"):
        BoundedSpatioTemporalGP(HYPER, mean=math.nan)
    gp = BoundedSpatioTemporalGP(HYPER)
    with pytest.raises(InvalidInputError):
        gp.add_observations(np.array([[1.0, 2.0, math.nan]]), np.array([0.0]))


def test_nothing_merged_or_dropped_equals_the_exact_posterior() -> None:
    rng = np.random.default_rng(0)
    X, y = stream(rng, 60.0, 0.5)  # noqa: N806 - 30 samples, 40 units apart, inside the window
    exact = SpatioTemporalGP(HYPER, conditioning_guard=False)  # the textbook posterior
    exact.add_observations(X, y)
    bounded = BoundedSpatioTemporalGP(HYPER, BoundedPolicy(merge_fraction=0.1))
    for i in range(0, len(y), 4):  # in blocks, as the mapper feeds it
        bounded.add_observations(X[i:i + 4], y[i:i + 4])
    assert bounded.n_observations == len(y) and bounded.stats["merged"] == 0
    grid = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (0.0, 60.0), nx=7, ny=6, nt=4)
    for a, b in zip(bounded.predict_grid(grid), exact.predict_grid(grid), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-11)


def test_coincident_readings_merge_exactly() -> None:
    rng = np.random.default_rng(1)
    pts = np.array([[100.0, 100.0, 1.0], [300.0, 200.0, 7.0], [400.0, 50.0, 13.0]])
    X = np.repeat(pts, 5, axis=0)  # noqa: N806
    y = rng.normal(size=15)
    noise = rng.uniform(0.005, 0.02, size=15)
    exact = SpatioTemporalGP(HYPER, conditioning_guard=False)  # the textbook posterior
    exact.add_observations(X, y, noise)
    bounded = BoundedSpatioTemporalGP(HYPER)
    bounded.add_observations(X, y, noise)
    assert bounded.n_observations == 3 and bounded.stats["merged"] == 12
    np.testing.assert_allclose(bounded.noise_variances,
                               [1.0 / np.sum(1.0 / noise[i:i + 5]) for i in (0, 5, 10)],
                               rtol=1e-12)
    q = np.column_stack([rng.uniform(0, 500, 20), rng.uniform(0, 500, 20), rng.uniform(0, 20, 20)])
    for a, b in zip(bounded.predict(q), exact.predict(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_merged_noise_adds_the_displacement_variance() -> None:
    a, b = np.array([10.0, 10.0, 0.2]), np.array([11.0, 10.5, 0.6])
    gp = BoundedSpatioTemporalGP(HYPER)
    gp.add_observations(np.vstack([a, b]), np.array([1.0, 2.0]), np.array([0.01, 0.03]))
    w = np.array([1 / 0.01, 1 / 0.03]) / (1 / 0.01 + 1 / 0.03)
    xc = w[0] * a + w[1] * b
    k = gp._kernel  # the oracle: the same kernel, written out for two members
    disp = (w[0] ** 2 + w[1] ** 2) + 2 * w[0] * w[1] * k(a[None], b[None])[0, 0] \
        - 2 * (w[0] * k(a[None], xc[None])[0, 0] + w[1] * k(b[None], xc[None])[0, 0]) + 1.0
    np.testing.assert_allclose(gp.X, xc[None], rtol=1e-12)
    np.testing.assert_allclose(gp.y, [w @ [1.0, 2.0]], rtol=1e-12)
    np.testing.assert_allclose(gp.noise_variances, [1 / (1 / 0.01 + 1 / 0.03) + disp],
                               rtol=1e-9)
    assert disp > 0


def test_one_at_a_time_equals_one_block() -> None:
    X, y = stream(np.random.default_rng(2), 30.0, 20.0)  # noqa: N806 - 600 samples, merged
    block = BoundedSpatioTemporalGP(HYPER)
    block.add_observations(X, y)
    single = BoundedSpatioTemporalGP(HYPER)
    for i in range(len(y)):
        single.add_observations(X[i:i + 1], y[i:i + 1])
    assert block.n_observations == single.n_observations < len(y) // 2
    q = X[::37] + np.array([3.0, -2.0, 0.5])
    for a, b in zip(block.predict(q), single.predict(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-10)


def test_window_drops_only_uncorrelated_data_and_stays_close_to_exact() -> None:
    X, y = stream(np.random.default_rng(3), 300.0, 1.0)  # noqa: N806 - 300 s, 1 Hz
    policy = BoundedPolicy(merge_fraction=0.0)
    gp = BoundedSpatioTemporalGP(HYPER, policy)
    w = temporal_window(HYPER, policy.epsilon)
    for i in range(0, len(y), 10):
        gp.add_observations(X[i:i + 10], y[i:i + 10])
        t_new = gp.t_newest
        assert gp.X[:, 2].min() >= t_new - (1 + policy.slack_fraction) * w - 1e-9
        assert gp.valid_from <= t_new
    assert gp.stats["rebuilds"] >= 3 and gp.n_observations < 0.5 * len(y)
    dropped = X[X[:, 2] < gp.t_cut]
    assert np.all(np.exp(-0.5 * ((gp.t_newest - dropped[:, 2]) / 20.0) ** 2) <= 1e-3)
    exact = SpatioTemporalGP(HYPER, conditioning_guard=False)  # the textbook posterior
    exact.add_observations(X, y)
    grid = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (gp.t_newest, gp.t_newest), nx=25,
                             ny=25, nt=1)
    (mb, vb), (me, ve) = gp.predict_grid(grid), exact.predict_grid(grid)
    assert np.sqrt(np.mean((mb - me) ** 2)) < 1e-3
    assert np.max(np.abs(vb - ve)) < 1e-3


def test_cap_bounds_observations_and_memory() -> None:
    rng = np.random.default_rng(4)
    policy = BoundedPolicy(max_observations=200, merge_fraction=0.0)
    gp = BoundedSpatioTemporalGP(HYPER, policy)
    for k in range(20):  # scattered points nothing can merge, 50 per second
        X = np.column_stack([rng.uniform(0, 500, 50), rng.uniform(0, 500, 50),  # noqa: N806
                             np.full(50, float(k))])
        gp.add_observations(X, rng.normal(size=50))
        assert gp.n_observations <= 200
    assert gp.stats["capped"] > 0 and gp.stats["absorbed"] == 1000
    assert gp.factor_bytes <= 32 * 200**2 * 8 // 8 * 8  # capacity doubling: <= (4 m)^2 doubles
    assert gp.t_cut > 0 and gp.X[:, 2].min() >= gp.t_cut


def test_late_sample_for_a_closed_bin_is_kept() -> None:
    gp = BoundedSpatioTemporalGP(HYPER)
    gp.add_observations(np.array([[10.0, 10.0, 0.0], [200.0, 200.0, 30.0]]), np.array([1.0, 2.0]))
    gp.add_observations(np.array([[10.5, 10.0, 0.1]]), np.array([1.5]))
    assert gp.n_observations == 3
    exact = SpatioTemporalGP(HYPER, conditioning_guard=False)  # the textbook posterior
    exact.add_observations(gp.X, gp.y, gp.noise_variances)
    q = np.array([[12.0, 11.0, 0.0]])
    np.testing.assert_allclose(gp.predict(q), exact.predict(q), rtol=1e-10)
