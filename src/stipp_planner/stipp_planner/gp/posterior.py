r"""Exact GP posterior of the spatiotemporal field, updated one observation at a time.

Booth & Carpin, Methods A (eq. 4-6) with the separable kernel of Methods B (eq. 7). With
:math:`A = K(X, X) + \operatorname{diag}(\sigma_n^2)` and :math:`L L^T = A`, the latent field's
posterior at :math:`x_\star` is

.. math::

    \mu(x_\star) = m + k(x_\star, X) A^{-1} (y - m), \qquad
    \sigma^2(x_\star) = k(x_\star, x_\star) - \lVert L^{-1} k(X, x_\star) \rVert^2 .

Observations are appended by extending :math:`L` (:class:`~.linalg.IncrementalCholesky`,
:math:`O(n^2)` per observation). On a product grid (:class:`~.grid.QueryGrid`) the
cross-covariance factors as :math:`k(x_a, (s_i, t_j)) = \sigma^2 K_s[a, i] K_t[a, j]`, so the grid
mean is one :math:`(n_t \times n)(n \times n_s)` product and the grid variance is accumulated in
time chunks; no :math:`m \times m` (or, beyond a memory cap, :math:`n \times m`) array is formed.

Use this class for the map estimate (mean and variance of the field); use
:class:`~.information.InformationModel` for planning (information gain of candidate observations).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.conditioning import raised_noise
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel
from stipp_planner.gp.linalg import IncrementalCholesky
from stipp_planner.gp.validation import as_noise, as_points, as_values

__all__ = ["SpatioTemporalGP", "grid_variance_from_factor"]

#: Readings the conditioning guard judges one by one in a block before judging the rest at once.
_SEQUENTIAL_ROUNDS = 64
#: Largest temporary of the chunked grid variance [bytes].
_CHUNK_BYTES = 32 * 2**20


def grid_variance_from_factor(
    linv_apply: object,
    ks: np.ndarray,
    kt: np.ndarray,
    outputscale: float,
) -> np.ndarray:
    """Grid posterior variance ``sigma^2 - ||L^{-1} k(X, g)||^2`` from Kronecker factors.

    Args:
        linv_apply: Callable ``B -> L^{-1} B`` for ``B`` of shape ``(n, p)``.
        ks: Spatial factor, shape ``(n, n_s)``.
        kt: Temporal factor, shape ``(n, nt)``.
        outputscale: sigma^2 [field units^2].

    Returns:
        Posterior variances, shape ``(nt, n_s)`` [field units^2].
    """
    n, n_s = ks.shape
    nt = kt.shape[1]
    out = np.full((nt, n_s), outputscale)
    if n == 0:
        return out
    chunk = max(1, min(nt, _CHUNK_BYTES // (8 * n * n_s)))
    for j0 in range(0, nt, chunk):
        j1 = min(nt, j0 + chunk)
        cross = (kt[:, j0:j1, None] * ks[:, None, :]).reshape(n, -1)
        cross *= outputscale
        q = linv_apply(cross)  # type: ignore[operator]
        out[j0:j1] -= np.einsum("ap,ap->p", q, q).reshape(j1 - j0, n_s)
    return out


class PosteriorPredictions:
    """Predictions of an exact GP posterior held as a Cholesky factor and weights.

    Shared by :class:`SpatioTemporalGP` and
    :class:`~stipp_planner.gp.bounded.BoundedSpatioTemporalGP`, which differ only in which
    observations they keep. Subclasses provide ``_kernel``, ``_hyper``, ``_mean``, ``X``, ``y``,
    ``n_observations``, :meth:`_factorization`, and reset ``_alpha`` (the cached weights
    ``A^{-1} (y - m)``) to ``None`` whenever their observations change.
    """

    _kernel: SeparableKernel
    _hyper: GPHyperparameters
    _mean: float
    _alpha: np.ndarray | None
    n_observations: int
    X: np.ndarray
    y: np.ndarray

    @property
    def hyper(self) -> GPHyperparameters:
        """Hyperparameters (read-only)."""
        return self._hyper

    @property
    def mean(self) -> float:
        """Constant prior mean [field units]."""
        return self._mean

    def _factorization(self) -> Any:
        """The Cholesky factor of ``K(X, X) + noise`` (has ``solve`` and ``solve_lower``)."""
        raise NotImplementedError

    @property
    def _weights(self) -> np.ndarray:
        if self._alpha is None:
            self._alpha = self._factorization().solve(self.y - self._mean)
        return self._alpha

    def _training_inputs(self) -> np.ndarray:
        return self.X

    def _solve_lower(self, b: np.ndarray) -> np.ndarray:
        return self._factorization().solve_lower(b)

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
        """Posterior mean and variance of the latent field at arbitrary points.

        Args:
            X: Query points, shape ``(p, 3)``, columns ``x, y, t``.

        Returns:
            ``(mean, variance)``, each shape ``(p,)`` [field units, field units^2]; the variance
            is of the latent field f (add the noise variance for a new reading).

        Raises:
            InvalidInputError: On a wrong shape or NaN/inf.
        """
        xq = as_points(X, "X")
        if self.n_observations == 0:
            return np.full(xq.shape[0], self._mean), self._kernel.diag(xq)
        cross = self._kernel(self._training_inputs(), xq)
        mean = self._mean + cross.T @ self._weights
        q = self._solve_lower(cross)
        var = self._kernel.diag(xq) - np.einsum("ap,ap->p", q, q)
        return mean, np.maximum(var, 0.0)

    def predict_grid(self, grid: QueryGrid) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and variance on a product grid, using its Kronecker structure.

        Args:
            grid: The query grid.

        Returns:
            ``(mean, variance)``, each shape ``(nt, ny, nx)``.

        Raises:
            InvalidInputError: If ``grid`` is not a :class:`QueryGrid`.
        """
        if not isinstance(grid, QueryGrid):
            raise InvalidInputError(
                f"predict_grid: expected a QueryGrid, received {type(grid).__name__}"
            )
        s2 = self._hyper.outputscale
        if self.n_observations == 0:
            return np.full(grid.shape, self._mean), np.full(grid.shape, s2)
        ks, kt = self._kernel.grid_factors(self._training_inputs(), grid)
        mean = self._mean + s2 * (kt.T @ (self._weights[:, None] * ks))
        var = grid_variance_from_factor(self._solve_lower, ks, kt, s2)
        return mean.reshape(grid.shape), np.maximum(var, 0.0).reshape(grid.shape)



class SpatioTemporalGP(PosteriorPredictions):
    """Exact GP regression of a field over ``(x, y, t)`` with incremental updates.

    Args:
        hyper: Kernel and noise hyperparameters.
        mean: Constant prior mean m of the field [field units].
        conditioning_guard: Raise the noise of readings that would blow up the mean
            (:mod:`~stipp_planner.gp.conditioning`); False gives the textbook posterior for
            the noise variances as given (reference comparisons).

    Raises:
        InvalidInputError: If ``hyper`` is not a :class:`GPHyperparameters` or ``mean`` is not
            finite.
    """

    def __init__(self, hyper: GPHyperparameters, mean: float = 0.0,
                 conditioning_guard: bool = True) -> None:
        if not isinstance(hyper, GPHyperparameters):
            raise InvalidInputError(
                f"SpatioTemporalGP: expected GPHyperparameters, received {type(hyper).__name__}"
            )
        if isinstance(mean, bool) or not np.isscalar(mean) or not math.isfinite(float(mean)):
            raise InvalidInputError(
                f"SpatioTemporalGP: expected a finite prior mean, received {mean!r}"
            )
        self._hyper = hyper
        self._kernel = SeparableKernel(hyper)
        self._mean = float(mean)
        self._chol = IncrementalCholesky()
        self._x = np.zeros((0, 3))
        self._y = np.zeros(0)
        self._noise = np.zeros(0)
        self._alpha: np.ndarray | None = None
        self._z = np.zeros(0)  # L^{-1} (y - m): standardized innovations, in order
        #: Readings whose noise variance the conditioning guard raised (gp.conditioning).
        self.conditioning_raised = 0
        self._guard = bool(conditioning_guard)

    @property
    def kernel(self) -> SeparableKernel:
        """The separable prior kernel."""
        return self._kernel

    @property
    def X(self) -> np.ndarray:  # noqa: N802 - the conventional name of the design matrix
        """Observation inputs, shape ``(n, 3)``, columns ``x, y, t`` (a read-only view)."""
        view = self._x.view()
        view.setflags(write=False)
        return view

    @property
    def y(self) -> np.ndarray:
        """Observed values, shape ``(n,)`` (a read-only view)."""
        view = self._y.view()
        view.setflags(write=False)
        return view

    @property
    def noise_variances(self) -> np.ndarray:
        """Noise variance of each observation, shape ``(n,)`` [field units^2]."""
        view = self._noise.view()
        view.setflags(write=False)
        return view

    @property
    def n_observations(self) -> int:
        """Number of observations so far."""
        return int(self._y.size)

    @property
    def factor_capacity(self) -> int:
        """Rows of the Cholesky buffer (its memory is ``8 * factor_capacity**2`` bytes)."""
        return self._chol.capacity

    def add_observations(
        self,
        X: np.ndarray,  # noqa: N803
        y: np.ndarray,
        noise_variance: np.ndarray | float | None = None,
    ) -> None:
        """Append observations, extending the Cholesky factor in ``O(n^2)`` each.

        Duplicate inputs are fine: with positive noise they are ordinary observations (two
        readings at one point act like one reading with half the noise variance). A reading
        whose update would move the mean by more than two prior standard deviations through an
        ill-conditioned Gram matrix (a contradicting near-duplicate with a tiny noise variance)
        gets its noise variance raised (:mod:`~stipp_planner.gp.conditioning`, counted in
        :attr:`conditioning_raised`; :attr:`noise_variances` holds the raised values).

        Args:
            X: Inputs, shape ``(k, 3)``, columns ``x, y, t`` [map units, time units].
            y: Observed values, shape ``(k,)`` [field units].
            noise_variance: Per-observation noise variance, a scalar or shape ``(k,)``;
                ``None`` uses ``hyper.noise_variance`` [field units^2].

        Raises:
            InvalidInputError: On wrong shapes, NaN/inf, or a non-positive noise variance.
            NumericalError: If the Gram matrix is singular even with jitter.
        """
        x_new = as_points(X, "X")
        k = x_new.shape[0]
        y_new = as_values(y, "y", k)
        noise = as_noise(noise_variance, "noise_variance", k, self._hyper.noise_variance)
        if k == 0:
            return
        with np.errstate(over="ignore", invalid="ignore"):
            cross = self._kernel(self._x, x_new)
            block = self._kernel(x_new, x_new)
        if not (np.all(np.isfinite(cross)) and np.all(np.isfinite(block))):
            raise InvalidInputError(
                "X: the kernel of these inputs is not finite (coordinates so large that their "
                f"distances overflow: max |X| {float(np.max(np.abs(x_new))):g}); expected "
                "positions and times of plausible magnitude (gp.validation.ValueLimits)")
        n0, resid, asked = self._chol.n, y_new - self._mean, noise
        noise, z, j = noise.copy(), self._z, 0  # readings before j: in, with final noise
        for rounds in range(_SEQUENTIAL_ROUNDS + 1):
            noisy = block[j:, j:].copy()
            noisy[np.diag_indices(k - j)] += noise[j:]
            self._chol.append(np.vstack([cross[:, j:], block[:j, j:]]), noisy)
            rows = self._chol.lower[n0 + j:, :]
            lower_s = rows[:, n0 + j:]
            z_rest = scipy.linalg.solve_triangular(lower_s, resid[j:] - rows[:, :n0 + j] @ z,
                                                   lower=True)
            raised = None if rounds == _SEQUENTIAL_ROUNDS or not self._guard else raised_noise(
                np.diagonal(lower_s).copy(), z_rest, noise[j:], self._hyper.outputscale)
            if raised is None:
                z = np.concatenate([z, z_rest])
                break
            # The first judged reading, given the final noise of those before it (so pieces
            # and one block give the same map); after many, the rest are judged at once.
            first = int(np.flatnonzero(raised > noise[j:])[0])
            z = np.concatenate([z, z_rest[:first]])
            self._chol.truncate(n0 + j + first)
            if rounds == _SEQUENTIAL_ROUNDS - 1:
                noise[j + first:] = raised[first:]
            else:
                noise[j + first] = raised[first]
            j += first
        self.conditioning_raised += int(np.count_nonzero(noise > asked))
        self._z = z
        self._x = np.vstack([self._x, x_new])
        self._y = np.concatenate([self._y, y_new])
        self._noise = np.concatenate([self._noise, noise])
        self._alpha = None

    def _factorization(self) -> IncrementalCholesky:
        return self._chol

    def log_marginal_likelihood(self) -> float:
        """Log marginal likelihood ``log p(y | X, theta)`` of the observations [nats].

        Returns:
            ``-1/2 (y - m)^T A^{-1} (y - m) - 1/2 log det A - n/2 log(2 pi)``.
        """
        n = self.n_observations
        resid = self._y - self._mean
        quad = float(resid @ self._weights)
        return -0.5 * quad - 0.5 * self._chol.logdet() - 0.5 * n * math.log(2.0 * math.pi)
