r"""Covariance functions of the spatiotemporal GP: Matern and RBF factors and their product.

Booth & Carpin, Methods B: the prior covariance is separable (eq. 7),

.. math::

    k((s, t), (s', t')) = \sigma^2 \, k_s(\lVert s - s' \rVert) \, k_t(|t - t'|),

with a Matern spatial factor (eq. 8; closed forms for :math:`\nu \in \{1/2, 3/2, 5/2\}`),

.. math::

    k_{1/2}(r) = e^{-r}, \quad
    k_{3/2}(r) = (1 + \sqrt{3} r) e^{-\sqrt{3} r}, \quad
    k_{5/2}(r) = (1 + \sqrt{5} r + \tfrac{5}{3} r^2) e^{-\sqrt{5} r},

where :math:`r = d / \ell`, and an RBF temporal factor :math:`k(r) = e^{-r^2 / 2}`. Either factor
may be Matern or RBF; ``temporal_kernel="none"`` makes :math:`k_t \equiv 1` (time ignored, the IIG
baseline). The conventions match GPyTorch's ``MaternKernel`` and ``RBFKernel`` (unit-variance
correlations, outputscale applied once by the product), so fitted values transfer unchanged.

Distances are computed from coordinate differences, not from the expansion
:math:`|a|^2 + |b|^2 - 2 a \cdot b`, so nearby points keep full relative precision.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.hyperparameters import MATERN_NUS, GPHyperparameters

if TYPE_CHECKING:
    from stipp_planner.gp.grid import QueryGrid

__all__ = [
    "SeparableKernel",
    "matern_correlation",
    "rbf_correlation",
    "spatial_distances",
]

_SQRT3 = float(np.sqrt(3.0))
_SQRT5 = float(np.sqrt(5.0))


def matern_correlation(r: np.ndarray, nu: float, out: np.ndarray | None = None) -> np.ndarray:
    """Matern correlation at scaled distance ``r = d / l`` (closed forms of eq. 8).

    Args:
        r: Non-negative scaled distances, any shape [dimensionless].
        nu: Smoothness, one of 0.5, 1.5, 2.5.
        out: Optional float64 buffer of ``r``'s shape for the result (may be ``r`` itself):
            the planner's large grid factors are computed without temporaries.

    Returns:
        Correlations in (0, 1], same shape as ``r`` (``out`` when given).

    Raises:
        InvalidInputError: If ``nu`` has no closed form here.
    """
    r = np.asarray(r, dtype=np.float64)
    if nu == 0.5:
        return np.exp(np.negative(r, out=out), out=out)
    if nu == 1.5:
        a = np.multiply(r, _SQRT3, out=out)
        e = np.exp(-a)
        a += 1.0  # (1 + a) exp(-a)
        a *= e
        return a
    if nu == 2.5:
        a = np.multiply(r, _SQRT5, out=out)
        e = np.exp(-a)
        square = a * a
        square /= 3.0
        a += 1.0  # (1 + a + a^2 / 3) exp(-a)
        a += square
        a *= e
        return a
    raise InvalidInputError(f"matern_correlation: expected nu in {MATERN_NUS}, received {nu!r}")


def rbf_correlation(r: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """RBF (squared-exponential) correlation ``exp(-r^2 / 2)`` at scaled distance ``r = d / l``.

    Args:
        r: Scaled distances, any shape [dimensionless].
        out: Optional float64 buffer of ``r``'s shape for the result (may be ``r`` itself).

    Returns:
        Correlations in (0, 1], same shape as ``r`` (``out`` when given).
    """
    r = np.asarray(r, dtype=np.float64)
    square = np.multiply(r, r, out=out)
    square *= -0.5
    return np.exp(square, out=out)


def spatial_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances between two sets of 2-D points.

    Args:
        a: Points, shape ``(p, 2)`` [map units].
        b: Points, shape ``(q, 2)`` [map units].

    Returns:
        Distances, shape ``(p, q)`` [map units].
    """
    dx = a[:, None, 0] - b[None, :, 0]
    dy = a[:, None, 1] - b[None, :, 1]
    return np.sqrt(dx * dx + dy * dy)


class SeparableKernel:
    """The product kernel sigma^2 k_s k_t of eq. 7 on inputs with columns ``(x, y, t)``.

    Args:
        hyper: Hyperparameters (kernel choices, lengthscales, outputscale).
    """

    def __init__(self, hyper: GPHyperparameters) -> None:
        if not isinstance(hyper, GPHyperparameters):
            raise InvalidInputError(
                f"SeparableKernel: expected GPHyperparameters, received {type(hyper).__name__}"
            )
        self.hyper = hyper

    def _spatial_from_distance(self, d: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        h = self.hyper
        r = np.divide(d, h.spatial_lengthscale, out=out)
        if h.spatial_kernel == "rbf":
            return rbf_correlation(r, out=r)
        return matern_correlation(r, h.spatial_nu, out=r)

    def spatial(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Spatial correlation factor k_s between 2-D points.

        Args:
            a: Points, shape ``(p, 2)`` [map units].
            b: Points, shape ``(q, 2)`` [map units].

        Returns:
            Correlations, shape ``(p, q)``.
        """
        return self._spatial_from_distance(spatial_distances(a, b))

    def spatial_to_grid(self, a: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Spatial correlation between points and the cells of a product grid ``ys x xs``.

        Uses the grid's product structure for the squared distances (dx^2 + dy^2 by broadcasting).

        Args:
            a: Points, shape ``(p, 2)`` [map units].
            xs: Grid x coordinates, shape ``(nx,)`` [map units].
            ys: Grid y coordinates, shape ``(ny,)`` [map units].

        Returns:
            Correlations, shape ``(p, ny * nx)``, column index ``iy * nx + ix``.
        """
        dx = a[:, 0, None] - xs[None, :]
        dy = a[:, 1, None] - ys[None, :]
        # In place in one output buffer: the planner calls this for every batch of candidates,
        # and each fresh temporary of this size costs page faults.
        out = np.empty((a.shape[0], ys.size, xs.size))
        np.add((dy * dy)[:, :, None], (dx * dx)[:, None, :], out=out)
        np.sqrt(out, out=out)
        return self._spatial_from_distance(out, out=out).reshape(a.shape[0], xs.size * ys.size)

    def temporal(self, ta: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """Temporal correlation factor k_t (all ones for ``temporal_kernel="none"``).

        Args:
            ta: Times, shape ``(p,)`` [time units].
            tb: Times, shape ``(q,)`` [time units].

        Returns:
            Correlations, shape ``(p, q)``.
        """
        h = self.hyper
        ta = np.asarray(ta, dtype=np.float64).reshape(-1)
        tb = np.asarray(tb, dtype=np.float64).reshape(-1)
        if h.temporal_kernel == "none":
            return np.ones((ta.size, tb.size))
        r = np.abs(ta[:, None] - tb[None, :]) / h.temporal_lengthscale
        if h.temporal_kernel == "rbf":
            return rbf_correlation(r)
        return matern_correlation(r, h.temporal_nu)

    def grid_factors(self, x: np.ndarray, grid: QueryGrid) -> tuple[np.ndarray, np.ndarray]:
        """Kronecker factors of the cross-covariance between inputs and a product grid.

        ``k(x_a, (s_i, t_j)) = outputscale * Ks[a, i] * Kt[a, j]``: nothing of size
        ``n x m`` is formed.

        Args:
            x: Inputs, shape ``(n, 3)``, columns ``x, y, t``.
            grid: The query grid.

        Returns:
            ``(Ks, Kt)`` of shapes ``(n, ny * nx)`` and ``(n, nt)`` (correlations, no outputscale).
        """
        return self.spatial_to_grid(x[:, :2], grid.xs, grid.ys), self.temporal(x[:, 2], grid.ts)

    def __call__(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """Full covariance matrix sigma^2 k_s(s, s') k_t(t, t').

        Args:
            x1: Inputs, shape ``(p, 3)``, columns ``x, y, t``.
            x2: Inputs, shape ``(q, 3)``, columns ``x, y, t``.

        Returns:
            Covariances, shape ``(p, q)`` [field units^2].
        """
        ks = self.spatial(x1[:, :2], x2[:, :2])
        ks *= self.temporal(x1[:, 2], x2[:, 2])
        ks *= self.hyper.outputscale
        return ks

    def diag(self, x: np.ndarray) -> np.ndarray:
        """Prior variances k(x, x) = sigma^2 (the correlations are 1 at distance 0).

        Args:
            x: Inputs, shape ``(p, 3)``.

        Returns:
            Variances, shape ``(p,)`` [field units^2].
        """
        return np.full(x.shape[0], self.hyper.outputscale)
