"""Kernels against closed forms: Matern (eq. 8, Bessel form), RBF, separable product (eq. 7)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.special

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel, matern_correlation, rbf_correlation


def _matern_bessel(d: np.ndarray, nu: float, ell: float) -> np.ndarray:
    """Eq. 8 with sigma^2 = 1: 2^(1-nu)/Gamma(nu) (sqrt(2 nu) d / l)^nu K_nu(sqrt(2 nu) d / l)."""
    z = np.sqrt(2.0 * nu) * d / ell
    return 2.0 ** (1.0 - nu) / scipy.special.gamma(nu) * z**nu * scipy.special.kv(nu, z)


@pytest.mark.parametrize("nu", [0.5, 1.5, 2.5])
def test_matern_closed_forms_match_bessel_formula(nu: float) -> None:
    d = np.linspace(0.01, 400.0, 301)
    ell = 37.0
    np.testing.assert_allclose(matern_correlation(d / ell, nu), _matern_bessel(d, nu, ell),
                               rtol=1e-11, atol=1e-300)
    assert matern_correlation(np.array(0.0), nu) == 1.0


def test_rbf_closed_form_and_matern_limit() -> None:
    r = np.linspace(0.0, 6.0, 61)
    np.testing.assert_allclose(rbf_correlation(r), np.exp(-0.5 * r**2), rtol=1e-15)
    # Matern approaches RBF as nu grows: nu = 5/2 is closer than 3/2, which is closer than 1/2.
    errs = [np.max(np.abs(matern_correlation(r, nu) - rbf_correlation(r))) for nu in
            (0.5, 1.5, 2.5)]
    assert errs[0] > errs[1] > errs[2]


def test_matern_unknown_nu() -> None:
    with pytest.raises(InvalidInputError, match=r"expected nu in \(0.5, 1.5, 2.5\), received 3.5"):
        matern_correlation(np.ones(3), 3.5)


@pytest.mark.parametrize(
    ("spatial", "s_nu", "temporal", "t_nu"),
    [("matern", 1.5, "rbf", 1.5), ("matern", 0.5, "matern", 2.5), ("rbf", 1.5, "matern", 0.5),
     ("matern", 2.5, "none", 1.5)],
)
def test_separable_product_matches_pointwise_formula(
    spatial: str, s_nu: float, temporal: str, t_nu: float
) -> None:
    rng = np.random.default_rng(3)
    h = GPHyperparameters(40.0, 15.0, outputscale=2.3, spatial_kernel=spatial, spatial_nu=s_nu,
                          temporal_kernel=temporal, temporal_nu=t_nu)
    a = rng.uniform(0, 100, (7, 3))
    b = rng.uniform(0, 100, (5, 3))
    expected = np.empty((7, 5))
    for i in range(7):
        for j in range(5):
            d = float(np.hypot(*(a[i, :2] - b[j, :2])))
            ks = (np.exp(-0.5 * (d / 40.0) ** 2) if spatial == "rbf"
                  else _matern_bessel(np.array([d]), s_nu, 40.0)[0])
            dt = abs(a[i, 2] - b[j, 2])
            if temporal == "none":
                kt = 1.0
            elif temporal == "rbf":
                kt = np.exp(-0.5 * (dt / 15.0) ** 2)
            else:
                kt = _matern_bessel(np.array([dt]), t_nu, 15.0)[0]
            expected[i, j] = 2.3 * ks * kt
    kern = SeparableKernel(h)
    np.testing.assert_allclose(kern(a, b), expected, rtol=1e-11)
    np.testing.assert_array_equal(kern.diag(a), np.full(7, 2.3))
    gram = kern(a, a)
    np.testing.assert_allclose(gram, gram.T, rtol=0, atol=0)
    assert np.linalg.eigvalsh(gram).min() > 0.0


def test_spatial_only_ignores_time() -> None:
    kern = SeparableKernel(GPHyperparameters(40.0, 15.0).spatial_only())
    a = np.array([[1.0, 2.0, 0.0]])
    b = np.array([[11.0, 2.0, 0.0], [11.0, 2.0, 1e6]])
    k = kern(a, b)
    assert k[0, 0] == k[0, 1]


def test_grid_factors_are_the_kronecker_factors_of_the_cross_covariance() -> None:
    rng = np.random.default_rng(4)
    grid = QueryGrid.regular((0, 90, 0, 60), (0, 20), nx=5, ny=4, nt=3)
    h = GPHyperparameters(25.0, 8.0, outputscale=1.7)
    kern = SeparableKernel(h)
    x = rng.uniform(0, 60, (6, 3))
    ks, kt = kern.grid_factors(x, grid)
    full = kern(x, grid.points()).reshape(6, grid.nt, grid.n_spatial)
    np.testing.assert_allclose(1.7 * kt[:, :, None] * ks[:, None, :], full, rtol=1e-13)


@pytest.mark.parametrize("kind", [dict(spatial_nu=0.5), dict(spatial_nu=1.5),
                                  dict(spatial_nu=2.5), dict(spatial_kernel="rbf")])
def test_grid_spatial_factor_matches_the_pointwise_kernel(kind: dict) -> None:
    # spatial_to_grid computes in place from the grid's product structure: same values as the
    # pointwise kernel on the grid's cells, for every spatial kernel.
    rng = np.random.default_rng(5)
    grid = QueryGrid.regular((0, 90, 0, 60), (0, 20), nx=6, ny=4, nt=2)
    kern = SeparableKernel(GPHyperparameters(25.0, 8.0, **kind))
    a = rng.uniform(-10, 100, (7, 2))
    cells = np.column_stack([np.tile(grid.xs, grid.ny), np.repeat(grid.ys, grid.nx)])
    np.testing.assert_allclose(kern.spatial_to_grid(a, grid.xs, grid.ys), kern.spatial(a, cells),
                               rtol=1e-14, atol=1e-16)
