r"""Cholesky factors for the exact GP: a jitter policy and an incrementally extended factor.

Booth & Carpin, eq. 5-6: the posterior needs :math:`[K(X, X) + \sigma_n^2 I]^{-1}`. Observations
arrive one (or a few) at a time during a survey, so the lower Cholesky factor :math:`L` is extended
by a block row rather than refactored,

.. math::

    L_{new} = \begin{bmatrix} L & 0 \\ B^T & L_S \end{bmatrix}, \quad
    B = L^{-1} K_{old,new}, \quad L_S L_S^T = K_{new,new} - B^T B,

which costs :math:`O(n^2 k)` for :math:`k` new observations instead of :math:`O(n^3)`.

Jitter policy: a pivot whose square is below ``1e-12`` times the prior variance scale (the largest
diagonal entry of the new block) is treated as numerically singular (duplicate inputs with a
vanishing noise variance are the usual cause). The factorisation is then retried with a jitter of
``1e-10, 1e-9, ..., 1e-4`` times that scale added to the new block only, and a
:class:`RuntimeWarning` says how much was added and how to avoid it. If even the largest jitter
fails, :class:`~stipp_planner.errors.NumericalError` is raised.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

from stipp_planner.errors import NumericalError

__all__ = ["IncrementalCholesky", "cholesky_with_jitter"]

#: Squared pivots below this fraction of the largest diagonal entry count as singular.
PIVOT_FLOOR = 1e-12
#: Jitter levels tried, as fractions of the mean diagonal.
JITTER_LEVELS = tuple(10.0**e for e in range(-10, -3))


def _try_cholesky(a: np.ndarray, scale: float) -> np.ndarray | None:
    try:
        lower = np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        return None
    diag = np.diagonal(lower)
    if not np.all(np.isfinite(diag)) or np.any(diag * diag <= PIVOT_FLOOR * scale):
        return None
    return lower


def cholesky_with_jitter(
    a: np.ndarray, context: str = "Gram matrix", scale: float | None = None
) -> tuple[np.ndarray, float]:
    """Lower Cholesky factor of a symmetric positive (semi-)definite matrix, with jitter if needed.

    Args:
        a: Symmetric matrix, shape ``(k, k)`` (noise already on the diagonal).
        context: What the matrix is, for the warning text.
        scale: Magnitude the pivot floor and the jitter are relative to; defaults to the largest
            diagonal entry of ``a``. For a Schur complement pass the prior variance, since its
            rounding error is relative to that, not to the (possibly tiny) complement itself.

    Returns:
        ``(L, jitter)``: the factor of ``a + jitter * I`` and the jitter added (0.0 if none).

    Raises:
        NumericalError: If the matrix is not positive definite even with the largest jitter.
    """
    if a.shape[0] == 0:
        return np.zeros((0, 0)), 0.0
    if scale is None:
        scale = float(np.max(np.diagonal(a)))
    lower = _try_cholesky(a, scale)
    if lower is not None:
        return lower, 0.0
    for level in JITTER_LEVELS:
        jitter = level * scale
        lower = _try_cholesky(a + jitter * np.eye(a.shape[0]), scale)
        if lower is not None:
            warnings.warn(
                f"{context} is numerically singular (duplicate or nearly coincident inputs with a "
                f"tiny noise variance); added jitter {jitter:.3g} to its diagonal. Fix: increase "
                "noise_variance or merge duplicate observations.",
                RuntimeWarning,
                stacklevel=3,
            )
            return lower, jitter
    raise NumericalError(
        f"{context}: expected a positive definite matrix, received one that stays singular even "
        f"with jitter {JITTER_LEVELS[-1] * scale:.3g} (scale {scale:.3g}); "
        "check the inputs for NaN-free duplicates and use a larger noise_variance"
    )


class IncrementalCholesky:
    """Lower Cholesky factor of ``K + diag(noise)`` that grows by block rows.

    Args:
        capacity: Initial number of rows reserved (grows by doubling).
    """

    def __init__(self, capacity: int = 64) -> None:
        self._buf = np.zeros((max(int(capacity), 1),) * 2)
        self._n = 0
        self.total_jitter = 0.0

    @property
    def n(self) -> int:
        """Current size."""
        return self._n

    @property
    def capacity(self) -> int:
        """Rows the buffer holds before it grows (it doubles)."""
        return int(self._buf.shape[0])

    @property
    def lower(self) -> np.ndarray:
        """The factor ``L``, shape ``(n, n)`` (a read-only view)."""
        view = self._buf[: self._n, : self._n]
        view = view.view()
        view.setflags(write=False)
        return view

    def append(self, cross: np.ndarray, block: np.ndarray) -> None:
        """Extend the factor by ``k`` new rows in ``O(n^2 k)``.

        Args:
            cross: Covariances between the existing and the new inputs, shape ``(n, k)``.
            block: Covariance of the new inputs with noise on the diagonal, shape ``(k, k)``.

        Raises:
            NumericalError: If the Schur complement is singular even with jitter.
        """
        n, k = self._n, block.shape[0]
        if n + k > self._buf.shape[0]:
            cap = max(2 * self._buf.shape[0], n + k)
            buf = np.zeros((cap, cap))
            buf[:n, :n] = self._buf[:n, :n]
            self._buf = buf
        if n:
            b = scipy.linalg.solve_triangular(self._buf[:n, :n], cross, lower=True)
            schur = block - b.T @ b
        else:
            b = np.zeros((0, k))
            schur = np.array(block, dtype=np.float64, copy=True)
        schur = 0.5 * (schur + schur.T)
        scale = float(np.max(np.diagonal(block)))
        lower_s, jitter = cholesky_with_jitter(
            schur, context="Gram matrix of new observations", scale=scale
        )
        self.total_jitter += jitter * k
        self._buf[n : n + k, :n] = b.T
        self._buf[n : n + k, n : n + k] = lower_s
        self._n = n + k

    def truncate(self, n: int) -> None:
        """Drop the rows after the first ``n`` (undo an :meth:`append`)."""
        self._n = min(max(int(n), 0), self._n)

    def solve_lower(self, rhs: np.ndarray) -> np.ndarray:
        """``L^{-1} rhs``.

        Args:
            rhs: Shape ``(n,)`` or ``(n, p)``.

        Returns:
            Same shape as ``rhs``.
        """
        if self._n == 0:
            return np.zeros_like(rhs, dtype=np.float64)
        return scipy.linalg.solve_triangular(self._buf[: self._n, : self._n], rhs, lower=True)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``(L L^T)^{-1} rhs``.

        Args:
            rhs: Shape ``(n,)`` or ``(n, p)``.

        Returns:
            Same shape as ``rhs``.
        """
        if self._n == 0:
            return np.zeros_like(rhs, dtype=np.float64)
        low = self._buf[: self._n, : self._n]
        return scipy.linalg.solve_triangular(
            low, scipy.linalg.solve_triangular(low, rhs, lower=True), lower=True, trans="T"
        )

    def logdet(self) -> float:
        """``log det(L L^T)``."""
        return 2.0 * float(np.sum(np.log(np.diagonal(self._buf[: self._n, : self._n]))))

    def inverse(self) -> np.ndarray:
        """``L^{-1}``, shape ``(n, n)`` (explicit; used by the batched information gain)."""
        return self.solve_lower(np.eye(self._n))
