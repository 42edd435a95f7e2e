"""GPyTorch model: kernel and exact predictions vs ours, LOVE fix, hyperparameter fitting."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import gpytorch
import numpy as np
import pytest
import torch

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.gpytorch_model import (
    FitBounds,
    LoveVarianceBackend,
    build_covar_module,
    exact_gp_from_hyperparameters,
    fit_gp,
    fit_hyperparameters,
)
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.gp.reference import dense_variance

HYPERS = [
    GPHyperparameters(30.0, 20.0, outputscale=1.3, noise_variance=0.02),
    GPHyperparameters(60.0, 10.0, spatial_nu=0.5, temporal_kernel="matern", temporal_nu=2.5),
    GPHyperparameters(45.0, 30.0, spatial_kernel="rbf", spatial_nu=2.5),
    GPHyperparameters(30.0, 20.0).spatial_only(),
]
IDS = ["m32xrbf", "m12xm52", "rbfxrbf", "spatial-only"]


@pytest.fixture(autouse=True)
def _one_torch_thread():
    # Many small Cholesky steps: one intra-op thread avoids stalls on a shared 2-core machine.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _xy(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = np.column_stack([rng.uniform(0, 150, n), rng.uniform(0, 150, n), rng.uniform(0, 40, n)])
    return x, np.cos(x[:, 0] / 30.0) * np.exp(-x[:, 2] / 40.0) + rng.normal(0, 0.1, n)


@pytest.mark.parametrize("hyper", HYPERS, ids=IDS)
def test_gpytorch_kernel_equals_separable_kernel(hyper: GPHyperparameters) -> None:
    rng = np.random.default_rng(30)
    a, b = rng.uniform(0, 100, (9, 3)), rng.uniform(0, 100, (6, 3))
    module = build_covar_module(hyper)
    with torch.no_grad():
        k = module(torch.as_tensor(a), torch.as_tensor(b)).to_dense().numpy()
    np.testing.assert_allclose(k, SeparableKernel(hyper)(a, b), rtol=1e-12)


@pytest.mark.parametrize("hyper", HYPERS, ids=IDS)
def test_exact_predictions_match_gpytorch(hyper: GPHyperparameters) -> None:
    rng = np.random.default_rng(31)
    x, y = _xy(rng, 60)
    q = np.column_stack([rng.uniform(0, 150, 40), rng.uniform(0, 150, 40),
                         rng.uniform(0, 50, 40)])
    # The textbook posterior on both sides (the spatial-only model sees one reading of 60 as
    # a contradiction of its neighbours, which the mapper's conditioning guard would damp).
    ours = SpatioTemporalGP(hyper, mean=0.25, conditioning_guard=False)
    ours.add_observations(x, y)
    mean, var = ours.predict(q)
    model = exact_gp_from_hyperparameters(hyper, x, y, mean=0.25)
    with torch.no_grad(), gpytorch.settings.fast_pred_var(False):
        post = model(torch.as_tensor(q))
    np.testing.assert_allclose(mean, post.mean.numpy(), rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(var, post.variance.numpy(), rtol=1e-8, atol=1e-11)
    assert model.hyperparameters().to_dict() == pytest.approx(hyper.to_dict())


def test_love_diagonal_fix_keeps_the_mathematics() -> None:
    # Stock LOVE (full test-test covariance, affordable at 300 points) vs the diagonal form.
    rng = np.random.default_rng(32)
    hyper = HYPERS[0]
    x, _ = _xy(rng, 40)
    grid = QueryGrid.regular((0, 150, 0, 150), (0, 40), nx=10, ny=6, nt=5)
    fixed = LoveVarianceBackend(hyper, grid, hyper.noise_variance, dtype="float64")
    stock = exact_gp_from_hyperparameters(hyper, x)
    with torch.no_grad(), gpytorch.settings.fast_pred_var():
        v_stock = stock(torch.as_tensor(grid.points())).variance.numpy()
    v_fixed = fixed.variance(x)
    np.testing.assert_allclose(v_fixed, v_stock, rtol=1e-12)
    np.testing.assert_allclose(v_fixed, dense_variance(hyper, x, grid.points()), rtol=1e-9)
    assert fixed.variance(np.zeros((0, 3))).tolist() == [hyper.outputscale] * grid.size


def test_love_fixed_form_never_builds_the_test_test_matrix() -> None:
    # 40 x 40 x 10 = 16,000 test points: the stock m x m float32 matrix alone is 1 GB.
    code = textwrap.dedent(
        """
        import json, resource, numpy as np
        from stipp_planner.gp.gpytorch_model import LoveVarianceBackend
        from stipp_planner.gp.grid import QueryGrid
        from stipp_planner.gp.hyperparameters import GPHyperparameters
        grid = QueryGrid.regular((0, 100, 0, 100), (0, 10), nx=40, ny=40, nt=10)
        x = np.random.default_rng(0).uniform(0, 10, (30, 3))
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        v = LoveVarianceBackend(GPHyperparameters(30.0, 5.0), grid, 0.01).variance(x)
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(json.dumps({"grow_kb": after - before, "n": int(v.size)}))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ), check=True)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["n"] == 16_000
    assert res["grow_kb"] < 200_000  # < 200 MB, while the dense matrix would be 1,024 MB


def test_fit_recovers_lengthscales_from_prior_samples() -> None:
    # Tolerance: both lengthscales within 25% of the truth (n = 300 samples from the prior).
    true = GPHyperparameters(80.0, 25.0, outputscale=1.0, noise_variance=0.01)
    rng = np.random.default_rng(102)
    n = 300
    x = np.column_stack([rng.uniform(0, 500, n), rng.uniform(0, 500, n), rng.uniform(0, 100, n)])
    cov = SeparableKernel(true)(x, x) + true.noise_variance * np.eye(n)
    y = np.linalg.cholesky(cov) @ rng.standard_normal(n)
    init = GPHyperparameters(200.0, 60.0, outputscale=0.5, noise_variance=0.1)
    fit = fit_gp(x, y, init=init, iterations=150, lr=0.05)
    assert fit.hyper.spatial_lengthscale == pytest.approx(80.0, rel=0.25)
    assert fit.hyper.temporal_lengthscale == pytest.approx(25.0, rel=0.25)
    assert fit.loss == min(fit.losses) and fit.losses[0] > fit.loss
    # Warm start: zero iterations return the starting values; a few more do not get worse.
    warm = fit_gp(x, y, init=fit.hyper, iterations=0, init_mean=fit.mean)
    assert warm.hyper.spatial_lengthscale == pytest.approx(fit.hyper.spatial_lengthscale,
                                                           rel=1e-2)
    assert warm.loss == pytest.approx(fit.loss, rel=1e-3)
    more = fit_hyperparameters(x, y, init=fit.hyper, iterations=10, lr=0.01)
    assert isinstance(more, GPHyperparameters) and more.temporal_kernel == "rbf"


def test_fit_respects_bounds_and_caps_points() -> None:
    rng = np.random.default_rng(33)
    x, y = _xy(rng, 120)
    bounds = FitBounds((5.0, 20.0), (1.0, 100.0), (0.1, 10.0), (1e-3, 1.0))
    fit = fit_gp(x, y, iterations=40, lr=0.2, bounds=bounds, max_points=50)
    assert fit.n_points == 50
    assert 5.0 <= fit.hyper.spatial_lengthscale <= 20.0
    assert 1e-3 <= fit.hyper.noise_variance <= 1.0
    sub = fit_gp(x, y, iterations=2, max_points=40, rng=np.random.default_rng(0),
                 lengthscale_prior_std=1.0, learn_mean=False, init_mean=0.0)
    assert sub.n_points == 40 and sub.mean == 0.0
    spatial = fit_gp(x, y, init=HYPERS[3], iterations=5)
    assert spatial.hyper.temporal_kernel == "none"


def test_fit_error_paths() -> None:
    x, y = _xy(np.random.default_rng(34), 10)
    with pytest.raises(InvalidInputError, match="expected at least 2 observations, received 1"):
        fit_gp(x[:1], y[:1])
    with pytest.raises(InvalidInputError, match="expected iterations an int >= 0"):
        fit_gp(x, y, iterations=-1)
    with pytest.raises(InvalidInputError, match="expected lr a positive number"):
        fit_gp(x, y, lr=0.0)
    with pytest.raises(InvalidInputError, match="y: expected finite values"):
        fit_gp(x, np.full(10, np.nan))
    with pytest.raises(InvalidInputError, match="expected init a GPHyperparameters or None"):
        fit_gp(x, y, init={"spatial_lengthscale": 1.0})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="FitBounds.outputscale: expected 0 < low < high"):
        FitBounds((1.0, 2.0), (1.0, 2.0), (2.0, 1.0), (1.0, 2.0))
