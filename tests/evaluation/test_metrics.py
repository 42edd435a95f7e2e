"""Final-map metrics against hand-computed values and a dense GP reference written here."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.evaluation import evaluate_map, evaluate_samples, final_map
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters

# truth (nt=2, ny=1, nx=2) with one land cell at t0; the map and its variance.
TRUTH = np.array([[[1.0, np.nan]], [[2.0, 4.0]]])
MEAN = np.array([[[0.0, 5.0]], [[2.0, 1.0]]])
VAR = np.array([[[1.0, 9.0]], [[0.5, 2.0]]])
TIMES = np.array([0.0, 100.0])


def test_hand_computed_metrics_exclude_land() -> None:
    m = evaluate_map(MEAN, VAR, TRUTH, TIMES)
    # t0: only cell 0 counts: error 1, variance 1.  t1: errors 0 and 3, variances 0.5 and 2.
    assert m.rmse_per_time == pytest.approx([1.0, math.sqrt(4.5)], rel=1e-15)
    assert m.rmse_t_max == pytest.approx(math.sqrt(4.5), rel=1e-15)
    assert m.rmse_all == pytest.approx((1.0 + math.sqrt(4.5)) / 2, rel=1e-15)
    assert m.variance_per_time == pytest.approx([1.0, 1.25], rel=1e-15)
    assert m.mean_variance_t_max == pytest.approx(1.25, rel=1e-15)
    assert m.mean_variance_all == pytest.approx(1.125, rel=1e-15)
    nlpd0 = 0.5 * math.log(2 * math.pi) + 0.5
    nlpd1 = 0.5 * (0.5 * math.log(2 * math.pi * 0.5) + 0.5 * math.log(2 * math.pi * 2) + 9 / 4)
    assert m.nlpd_per_time == pytest.approx([nlpd0, nlpd1], rel=1e-14)
    assert m.nlpd_t_max == pytest.approx(nlpd1, rel=1e-14)
    assert m.nlpd_all == pytest.approx((nlpd0 + nlpd1) / 2, rel=1e-14)
    assert m.valid_cells.tolist() == [1, 2]
    assert m.t_max == 100.0 and m.grid_shape == (2, 1, 2)


def test_nlpd_with_noise_adds_the_noise_variance() -> None:
    m = evaluate_map(MEAN, VAR, TRUTH, TIMES, noise_variance=0.25)
    nlpd0 = 0.5 * math.log(2 * math.pi * 1.25) + 1 / (2 * 1.25)
    assert m.nlpd_per_time[0] == pytest.approx(nlpd0, rel=1e-14)
    assert m.noise_in_nlpd
    # RMSE and variance do not depend on it.
    assert m.rmse_all == evaluate_map(MEAN, VAR, TRUTH, TIMES).rmse_all


def test_to_dict_is_json_with_every_metric_and_curve() -> None:
    d = json.loads(json.dumps(evaluate_map(MEAN, VAR, TRUTH, TIMES).to_dict(),
                              allow_nan=False))
    assert d["rmse_t_max"] == pytest.approx(math.sqrt(4.5))
    assert d["curves"]["times"] == [0.0, 100.0]
    assert d["curves"]["valid_cells"] == [1, 2]
    assert set(d) >= {"rmse_t_max", "rmse_all", "mean_variance_t_max", "mean_variance_all",
                      "nlpd_t_max", "nlpd_all", "curves", "n_samples", "hyperparameters"}


def _dense_reference(X: np.ndarray, y: np.ndarray, noise: float, hyper: GPHyperparameters,
                     pts: np.ndarray, prior_mean: float) -> tuple[np.ndarray, np.ndarray]:
    """Textbook GP regression (Rasmussen & Williams eq. 2.23-2.24), Matern-3/2 x RBF."""
    def k(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.sqrt(((a[:, None, :2] - b[None, :, :2]) ** 2).sum(-1))
        r = math.sqrt(3.0) * d / hyper.spatial_lengthscale
        dt = a[:, None, 2] - b[None, :, 2]
        return (hyper.outputscale * (1 + r) * np.exp(-r)
                * np.exp(-0.5 * dt**2 / hyper.temporal_lengthscale**2))
    gram = k(X, X) + noise * np.eye(len(X))
    cross = k(pts, X)
    mean = prior_mean + cross @ np.linalg.solve(gram, y - prior_mean)
    var = hyper.outputscale - np.einsum("ij,ji->i", cross, np.linalg.solve(gram, cross.T))
    return mean, var


def test_evaluate_samples_matches_a_dense_reference() -> None:
    rng = np.random.default_rng(7)
    hyper = GPHyperparameters(spatial_lengthscale=100.0, temporal_lengthscale=20.0,
                              outputscale=1.3, noise_variance=0.01)
    grid = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (0.0, 100.0), nx=6, ny=5, nt=7)
    samples = np.column_stack([rng.uniform(0, 500, 15), rng.uniform(0, 500, 15),
                               np.linspace(0, 100, 15), rng.normal(size=15)])
    truth = rng.normal(size=grid.shape)
    truth[:, 0, 0] = np.nan  # a land cell
    m = evaluate_samples(samples, None, hyper, truth, grid, prior_mean=0.2)

    ref_mean, ref_var = _dense_reference(samples[:, :3], samples[:, 3], 0.01, hyper,
                                         grid.points(), 0.2)
    ref_mean, ref_var = ref_mean.reshape(grid.shape), ref_var.reshape(grid.shape)
    np.testing.assert_allclose(m.mean, ref_mean, rtol=0, atol=1e-9)
    np.testing.assert_allclose(m.variance, ref_var, rtol=0, atol=1e-9)
    valid = np.isfinite(truth)
    for k in range(grid.nt):
        v = valid[k]
        rmse = math.sqrt(np.mean((ref_mean[k][v] - truth[k][v]) ** 2))
        assert m.rmse_per_time[k] == pytest.approx(rmse, rel=1e-9)
        assert m.variance_per_time[k] == pytest.approx(ref_var[k][v].mean(), rel=1e-9)
    assert m.rmse_t_max == m.rmse_per_time[-1]
    assert m.n_samples == 15 and m.hyperparameters == hyper


def _dense_kernel(a: np.ndarray, b: np.ndarray, ls: float, lt: float) -> np.ndarray:
    d = np.sqrt(((a[:, None, :2] - b[None, :, :2]) ** 2).sum(-1))
    r = math.sqrt(3.0) * d / ls
    return (1 + r) * np.exp(-r) * np.exp(-0.5 * (a[:, None, 2] - b[None, :, 2]) ** 2 / lt**2)


def test_per_sample_noise_is_used() -> None:
    hyper = GPHyperparameters(spatial_lengthscale=50.0, temporal_lengthscale=40.0)
    grid = QueryGrid.regular((0.0, 100.0, 0.0, 100.0), (0.0, 10.0), nx=3, ny=3, nt=2)
    samples = np.array([[50.0, 50.0, 5.0, 1.0], [20.0, 80.0, 5.0, -1.0]])
    noise = np.array([0.01, 4.0])
    mean, var = final_map(samples, noise, hyper, grid)
    x, pts = samples[:, :3], grid.points()
    gram = _dense_kernel(x, x, 50.0, 40.0) + np.diag(noise)
    cross = _dense_kernel(pts, x, 50.0, 40.0)
    np.testing.assert_allclose(mean.ravel(), cross @ np.linalg.solve(gram, samples[:, 3]),
                               atol=1e-10)
    ref_var = 1.0 - np.einsum("ij,ji->i", cross, np.linalg.solve(gram, cross.T))
    np.testing.assert_allclose(var.ravel(), ref_var, atol=1e-10)
    # One shared noise differs: the per-sample values were used.
    assert not np.allclose(final_map(samples, 0.01, hyper, grid)[0], mean)


def test_no_samples_gives_the_prior() -> None:
    hyper = GPHyperparameters(spatial_lengthscale=50.0, temporal_lengthscale=50.0,
                              outputscale=2.0)
    grid = QueryGrid.regular((0.0, 100.0, 0.0, 100.0), (0.0, 10.0), nx=2, ny=2, nt=3)
    truth = np.ones(grid.shape)
    m = evaluate_samples(np.zeros((0, 4)), None, hyper, truth, grid)
    assert m.rmse_all == pytest.approx(1.0) and m.mean_variance_all == pytest.approx(2.0)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"mean": np.zeros((2, 1, 3))}, r"mean: expected shape \(2, 1, 2\), received \(2, 1, 3\)"),
    ({"truth": np.full((2, 1, 2), np.nan)}, r"time index 0 \(t = 0 s\) has no finite cell"),
    ({"variance": -VAR}, r"variance: expected finite values >= 0 where the truth is finite"),
    ({"mean": np.where(MEAN == 2.0, np.nan, MEAN)},
     r"mean: expected finite values where the truth is finite, received nan at index \(1, 0, 0\)"),
    ({"times": np.array([5.0, 5.0])}, r"times: expected 2 finite increasing values"),
    ({"noise_variance": 0.0}, r"noise_variance: expected a positive finite value or None"),
])
def test_evaluate_map_errors(kwargs: dict, match: str) -> None:
    args = {"mean": MEAN, "variance": VAR, "truth": TRUTH, "times": TIMES} | kwargs
    with pytest.raises(InvalidInputError, match=match):
        evaluate_map(**args)


def test_nan_in_map_at_land_cells_is_fine() -> None:
    mean = MEAN.copy()
    mean[0, 0, 1] = np.nan  # the land cell
    assert evaluate_map(mean, VAR, TRUTH, TIMES).rmse_t_max == pytest.approx(math.sqrt(4.5))


def test_zero_variance_warns_and_floors() -> None:
    var = VAR.copy()
    var[1, 0, 0] = 0.0
    with pytest.warns(RuntimeWarning, match="predictive variance below 1e-12"):
        m = evaluate_map(MEAN, var, TRUTH, TIMES)
    assert math.isfinite(m.nlpd_t_max)


def test_evaluate_samples_errors() -> None:
    hyper = GPHyperparameters(spatial_lengthscale=50.0, temporal_lengthscale=50.0)
    grid = QueryGrid.regular((0.0, 100.0, 0.0, 100.0), (0.0, 10.0), nx=2, ny=2, nt=3)
    with pytest.raises(InvalidInputError, match=r"samples: expected shape \(n, 4\)"):
        evaluate_samples(np.zeros((3, 3)), None, hyper, np.ones(grid.shape), grid)
    with pytest.raises(InvalidInputError, match=r"truth: expected shape \(3, 2, 2\)"):
        evaluate_samples(np.zeros((0, 4)), None, hyper, np.ones((3, 2, 3)), grid)
    with pytest.raises(InvalidInputError, match="grid: expected a QueryGrid"):
        evaluate_samples(np.zeros((0, 4)), None, hyper, np.ones(grid.shape), (2, 2, 3))
    with pytest.raises(InvalidInputError, match="expected finite values"):
        evaluate_samples(np.array([[1.0, np.nan, 0.0, 1.0]]), None, hyper,
                         np.ones(grid.shape), grid)
