r"""Compressed temporal factor of the exact information gain (a rank-revealing basis).

Booth & Carpin, Methods E (eq. 7, 10): the separable kernel's temporal factor rows
``k_t(t, ts)`` over the query grid's ``nt`` times are compressed once per model to their
numerical rank, :math:`K_t \approx (K_t V) V^T` with ``V`` orthonormal (``nt x r``), choosing the
smallest ``r`` whose projection residual is at most ``1e-13`` for every time row used. This is a
rank-revealing factorisation, not an approximation at the accuracy that matters: RBF time
kernels need r = 21 (l_t = 20) or 9 (l_t = 100) of 50 steps; Matern ones stay full rank.

Whether the basis pays is a cost question. Counted in multiply-adds per grid cell, the full
form (``n nt``) beats a basis (``r (n + nt)``) in small surveys. The compiled kernel keeps ranks
up to its register limit in registers, where (the likely reason) the time expansion overlaps
the stream of each tree node's parent variance, which its full form waits on; measured faster
there even where the count picks the full form (``docs/performance.md``, "Design
measurements"). Hence ``register_rank``.
"""

from __future__ import annotations

import math

import numpy as np

from stipp_planner.gp.kernels import SeparableKernel

__all__ = ["TIME_BASIS_TOLERANCE", "build_time_basis"]

#: Largest projection residual of a temporal-factor row accepted by the time basis.
TIME_BASIS_TOLERANCE = 1e-13


def build_time_basis(
    kernel: SeparableKernel,
    ts: np.ndarray,
    times: np.ndarray,
    n_rows: int,
    tolerance: float = TIME_BASIS_TOLERANCE,
    register_rank: int = 0,
) -> np.ndarray | None:
    """Orthonormal basis of the temporal factor rows ``k_t(t, ts)`` for t in a range.

    The rows are sampled densely over the range spanned by ``ts`` and ``times`` (plus the given
    times themselves); the rank is the smallest whose projection residual is at most
    ``tolerance`` for every sampled row.

    Args:
        kernel: The separable kernel (its temporal factor is used).
        ts: Grid times, shape ``(nt,)`` [time units].
        times: Further times that must be represented, shape ``(p,)`` [time units].
        n_rows: Typical number of rows multiplied per candidate (observations + branch), used to
            decide whether the compressed form is cheaper than the full one.
        tolerance: Largest accepted row residual (2-norm; rows have entries in [0, 1]).
        register_rank: Ranks up to which the evaluator prefers a basis whatever the
            multiply-add count (the compiled kernel's register limit; 0: count only).

    Returns:
        ``V`` of shape ``(nt, r)`` with orthonormal columns, or ``None`` when the full-rank form
        is cheaper: ``r (n + nt) >= n nt`` and ``r > register_rank``.
    """
    nt = ts.size
    all_t = np.concatenate([ts, np.asarray(times, dtype=np.float64).reshape(-1)])
    lo, hi = float(all_t.min()), float(all_t.max())
    dense = np.concatenate([np.linspace(lo, hi, 40 * nt + 1), all_t])
    if kernel.hyper.temporal_kernel == "none":  # k_t = 1: rows are constant, rank one
        worth = n_rows * nt > n_rows + nt
        return np.full((nt, 1), 1.0 / math.sqrt(nt)) if worth else None
    rows = kernel.temporal(dense, ts)
    # Ranks worth using: r (n + nt) < n nt, or r within the evaluator's registers.
    r_max = min(nt - 1, max((n_rows * nt - 1) // (n_rows + nt), register_rank))
    if r_max < 1:
        return None
    _, sv, vt = np.linalg.svd(rows, full_matrices=False)
    # The largest row residual at rank r is at least s_r / sqrt(N) (the residual's Frobenius
    # norm is sqrt(sum_{k >= r} s_k^2)), so smaller ranks cannot pass: start there.
    floor = tolerance * math.sqrt(rows.shape[0])
    r_lo = int(np.argmax(np.append(sv[1:], 0.0) <= floor)) + 1
    # Smallest rank whose explicitly computed projection residual meets the tolerance.
    for r in range(r_lo, r_max + 1):
        v = vt[:r].T
        resid = rows - (rows @ v) @ v.T
        if float(np.sqrt(np.einsum("ij,ij->i", resid, resid).max())) <= tolerance:
            return np.ascontiguousarray(vt[:r].T)
    return None
