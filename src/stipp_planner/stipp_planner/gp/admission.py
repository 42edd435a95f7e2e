"""Per-sample admission of a block of observations into a GP: one bad sample spoils no batch.

The mapper appends queued samples in one block per update (one Cholesky extension instead of
thousands, Booth & Carpin, Methods B). If the GP refuses the block (a Gram matrix that stays
singular, a kernel that overflows), :func:`add_each` splits it in halves until every good
sample is in and each refused one is isolated, so a batch of 3 good samples and 1 poison sample
puts 3 into the map and reports 1. Bisection keeps the cost of one bad sample in a block of
``k`` at ``O(log k)`` extra block updates; the order of the accepted samples is kept.

Works with any model that offers ``add_observations(X, y, noise)`` and changes nothing when it
raises (:class:`~stipp_planner.gp.posterior.SpatioTemporalGP` and the bounded GP both do).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stipp_planner.errors import StippError

__all__ = ["GP_REFUSALS", "add_each"]

#: What a GP raises when it refuses observations: our own errors, and what numpy / scipy /
#: torch raise on numbers they cannot factor (LinAlgError is a ValueError).
GP_REFUSALS: tuple[type[BaseException], ...] = (StippError, ArithmeticError, ValueError,
                                                RuntimeError)


def add_each(gp: Any, X: np.ndarray, y: np.ndarray,  # noqa: N803
             noise: np.ndarray | None = None) -> list[tuple[int, str]]:
    """Add a block of observations; isolate and skip the ones the GP refuses.

    Args:
        gp: The model (``add_observations(X, y, noise)``, atomic on failure).
        X: Inputs, shape ``(k, 3)``, columns ``x, y, t`` [map units, s].
        y: Values, shape ``(k,)`` [field units].
        noise: Noise variances, shape ``(k,)``, or ``None`` for the model's own.

    Returns:
        ``(index, reason)`` of every refused observation, in index order (empty if the whole
        block went in). ``reason`` is ``"<ExceptionType>: <message>"``.
    """
    X = np.asarray(X, dtype=float).reshape(-1, 3)  # noqa: N806
    y = np.asarray(y, dtype=float).reshape(-1)
    nv = None if noise is None else np.asarray(noise, dtype=float).reshape(-1)
    refused: list[tuple[int, str]] = []

    def add(lo: int, hi: int) -> None:
        try:
            gp.add_observations(X[lo:hi], y[lo:hi], None if nv is None else nv[lo:hi])
        except GP_REFUSALS as exc:
            if hi - lo == 1:
                refused.append((lo, f"{type(exc).__name__}: {exc}"))
                return
            mid = (lo + hi) // 2
            add(lo, mid)
            add(mid, hi)

    if X.shape[0]:
        add(0, X.shape[0])
    return refused
