r"""Information gain of candidate observations over a space-time query grid (IIG-ST's utility).

Booth & Carpin, Methods E (eq. 9-10) and Algorithm 1. For a tree node whose branch holds the past
observations plus the planned ones on the way to it (set :math:`A`), the gain of a further
observation :math:`z` is the sum over the query grid of marginal entropy reductions,

.. math::

    I(z \mid A) = \sum_i \tfrac12 \left[\log \sigma_{i \mid A} - \log \sigma_{i \mid A, z}\right],
    \qquad
    \sigma_{i \mid A, z} = \sigma_{i \mid A} - \frac{c_A(g_i, z)^2}{\sigma_A^2(z) + \sigma_n^2},

with :math:`c_A(g, z) = k(g, z) - k(g, A) w` and :math:`w = K_A^{-1} k(A, z)` (a rank-one update of
the grid variance). A node's gain is cumulative along its branch (Algorithm 1 starts from
:math:`I_{near}`), so ``child.gain = parent.gain + I(z | A)``.

How it is computed exactly and fast (backend ``"exact"``):

- The separable kernel makes :math:`k(g_{ij}, a) = \sigma^2 K_s[a, i] K_t[a, j]`, so
  :math:`c_A(g_{ij}, z) = \sigma^2 \sum_a \lambda_a K_s[a, i] K_t[a, j]` for coefficients
  :math:`\lambda` over :math:`A \cup \{z\}`: a :math:`(n_t \times n)(n \times n_s)` product,
  never an :math:`m \times m` or :math:`m \times n` matrix. Those coefficients are the new row of
  :math:`L^{-1}` (:math:`L L^T = K_A + \sigma_n^2 I`), which is also what a child node stores.
- The temporal factor is compressed once per model to its numerical rank,
  :math:`K_t \approx (K_t V) V^T` with :math:`V` orthonormal (``nt x r``), choosing the smallest
  :math:`r` whose projection residual is at most ``1e-13`` for every time row used (checked again
  for each batch of candidates; the basis is rebuilt if a time falls outside its range). This is a
  rank-revealing factorisation, not an approximation at the accuracy that matters: RBF time
  kernels need r = 21 (l_t = 20) or 9 (l_t = 100) of 50 steps; Matern ones stay full rank.
- By default (``kernel="auto"``) the candidates go through a compiled kernel
  (:mod:`~stipp_planner.gp.native`, ``csrc/exact_gain.cpp``) when it is built for AVX2 + FMA or
  AVX-512: for one vector of grid cells (8 with AVX-512) and one candidate at a time it forms
  the ``r`` projected factors in registers (up to ``native.max_rank()``, 24 with AVX-512, 10
  with AVX2; larger ranks and the full-rank factor in chunks), expands them over time, updates
  the variances and multiplies them over time, all in one pass; each vector's factor rows are
  read packed contiguously (the past observations' packed once per model), and the vectors are
  shared dynamically by torch's own OpenMP team (``torch.set_num_threads``, or ``workers``). Per
  candidate at n = 100, m = 31,250 it is 1.75-2.3x faster than the torch operations below
  (``benchmarks/bench_information_gain.py``, which measures both side by side), which
  remain the fallback (``kernel="torch"``, or ``STIPP_GP_KERNEL=torch``) and do the same
  arithmetic. The rest of this list describes that fallback.
- Candidates are processed in batches of ``B``; all matrix products and the final reduction run
  in torch float64 into preallocated buffers. Per batch, one ``(r B x K)(K x w)`` product (left
  factor built once per call for all batches, the candidates' own terms as a block-diagonal
  part of it) and one ``(nt x r)(r x B w)`` product give the grid rows. The spatial columns are
  cut into slices of at most 320 cells (narrow products run faster). By default every
  operation runs on the caller's intra-op threads (``torch.set_num_threads``); with
  ``workers=k`` the slices are shared among ``k`` single-threaded worker threads instead (one
  synchronisation per call instead of one per operation, nothing spinning on a busy core: far
  better when other processes load the cores, 20-30% slower on an idle machine). The
  reduction takes one log per spatial cell of the product over time of the variance ratios,
  with the time axis split into groups when the product could underflow.

Memory: a node keeps only its point, its new row of :math:`L^{-1}` and its grid factor rows
(about 6 kB at n = 100); the grid variances (float64, ``m`` values = 250 kB at m = 31,250) live in
an LRU cache of ``cache_bytes`` (default 256 MiB). An evicted node's variance is recomputed
exactly from its nearest cached ancestor in one batched pass over the branch rows. The
branch data a node's children need (:math:`L^{-1}` of its set A and the factor rows) are kept
for the 64 most recently used nodes; a child's are its parent's plus one row. A 2,000-node
tree at m = 31,250 thus fits in 512 MB while every number stays float64-exact.

Backend ``"love"`` evaluates the same quantities with GPyTorch's LOVE (``fast_pred_var``), as the
paper did; see :mod:`~stipp_planner.gp.gpytorch_model`.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np
import scipy.linalg
import torch

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel
from stipp_planner.gp.linalg import cholesky_with_jitter
from stipp_planner.gp.validation import as_points

__all__ = ["BACKENDS", "KERNELS", "BranchState", "InformationModel", "build_time_basis"]

#: Variance backends of :class:`InformationModel`.
BACKENDS: tuple[str, ...] = ("exact", "love")
#: Evaluation kernels of the exact backend (see :mod:`~stipp_planner.gp.native`).
KERNELS: tuple[str, ...] = ("auto", "compiled", "torch")
#: Work of one call [flop] below which the compiled kernel runs on one thread. Measured for one
#: candidate on this 2-core VM: two threads took 58 instead of 66 us at 1.7 Mflop, 88 instead of
#: 125 us at 3.6 Mflop.
_NATIVE_THREAD_FLOPS = 1e6
#: Largest projection residual of a temporal-factor row accepted by the time basis.
TIME_BASIS_TOLERANCE = 1e-13
#: Target size of one batch's grid buffer [bytes] (8 candidates at m = 31,250).
_BATCH_BYTES = 2 * 2**20
#: Most worker threads (spatial slices) of the exact path; the caller's torch thread count
#: (``torch.set_num_threads``) chooses how many are used.
_MAX_WORKERS = 8
#: Widest spatial slice of one matrix product [grid cells] (25 x 25 grids: two slices).
_SLICE_COLUMNS = 320
#: Nodes whose branch data (L^{-1} of A, factor rows) are kept for reuse.
_BRANCH_CACHE = 64
#: Log of the smallest product of variance ratios allowed before splitting the time axis.
_LOG_UNDERFLOW = -700.0
_DTYPE = torch.float64


def build_time_basis(
    kernel: SeparableKernel,
    ts: np.ndarray,
    times: np.ndarray,
    n_rows: int,
    tolerance: float = TIME_BASIS_TOLERANCE,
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

    Returns:
        ``V`` of shape ``(nt, r)`` with orthonormal columns, or ``None`` when the full-rank form
        is cheaper (``r (n + nt) >= n nt``; the same for the compiled kernel, whose full-rank
        form skips the expansion over time).
    """
    nt = ts.size
    all_t = np.concatenate([ts, np.asarray(times, dtype=np.float64).reshape(-1)])
    lo, hi = float(all_t.min()), float(all_t.max())
    dense = np.concatenate([np.linspace(lo, hi, 40 * nt + 1), all_t])
    if kernel.hyper.temporal_kernel == "none":  # k_t = 1: rows are constant, rank one
        worth = n_rows * nt > n_rows + nt
        return np.full((nt, 1), 1.0 / math.sqrt(nt)) if worth else None
    rows = kernel.temporal(dense, ts)
    # Ranks worth using: r (n + nt) < n nt.
    r_max = min(nt - 1, (n_rows * nt - 1) // (n_rows + nt))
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


class BranchState:
    """One tree node's GP state: past observations plus the planned ones on its branch.

    Created by :class:`InformationModel` (``root()``, ``extend()``); treat as read-only.

    Attributes:
        depth: Number of planned observations on the branch (0 at the root).
        point: The planned observation ``(x, y, t)`` this node adds, shape ``(3,)``; ``None`` at
            the root.
        gain: Cumulative information gain of the branch relative to the root [nats] (eq. 10).
        mean_variance: Mean posterior variance over the query grid at this node
            [field units^2].
        parent: The parent state (``None`` at the root).
    """

    __slots__ = (
        "__weakref__",
        "_key",
        "_ks_row",
        "_kt_row",
        "_linv_row",
        "_owner",
        "depth",
        "gain",
        "mean_variance",
        "parent",
        "point",
    )

    def __init__(
        self,
        depth: int,
        point: np.ndarray | None,
        gain: float,
        mean_variance: float,
        parent: BranchState | None,
        *,
        key: int,
        owner: object,
        linv_row: torch.Tensor | None = None,
        ks_row: torch.Tensor | None = None,
        kt_row: torch.Tensor | None = None,
    ) -> None:
        self.depth = depth
        self.point = point
        self.gain = gain
        self.mean_variance = mean_variance
        self.parent = parent
        self._key = key
        self._owner = owner
        self._linv_row = linv_row
        self._ks_row = ks_row
        self._kt_row = kt_row

    def branch(self) -> list[BranchState]:
        """The non-root states from the root's child down to this one (depth order)."""
        out: list[BranchState] = []
        node: BranchState | None = self
        while node is not None and node.parent is not None:
            out.append(node)
            node = node.parent
        return out[::-1]

    def planned_points(self) -> np.ndarray:
        """Planned observations on the branch, shape ``(depth, 3)``, root side first."""
        pts = [s.point for s in self.branch()]
        return np.array(pts, dtype=np.float64).reshape(-1, 3)

    def __repr__(self) -> str:
        pt = None if self.point is None else tuple(round(float(v), 3) for v in self.point)
        return (
            f"BranchState(depth={self.depth}, point={pt}, gain={self.gain:.6g}, "
            f"mean_variance={self.mean_variance:.6g})"
        )


class InformationModel:
    """Posterior grid variance and information gain for the nodes of a planning tree.

    Args:
        hyper: GP hyperparameters; ``hyper.spatial_only()`` gives the time-blind IIG baseline.
        observed_X: Past observation inputs, shape ``(n, 3)``, columns ``x, y, t`` (values are
            not needed: the variance does not depend on them). ``n = 0`` is allowed.
        grid: Query grid the variance and the gain are evaluated on.
        backend: ``"exact"`` (Kronecker rank-one updates, float64) or ``"love"`` (GPyTorch LOVE).
        noise_variance: Noise variance of past and planned observations; ``None`` uses
            ``hyper.noise_variance`` [field units^2].
        cache_bytes: Budget of the LRU cache of node grid variances [bytes]; evicted nodes are
            recomputed exactly when needed.
        batch_size: Candidates per batched product (``None``: about 2 MB of grid buffer).
        love_dtype: ``"float32"`` (GPyTorch's default, as in the paper) or ``"float64"``; only
            for ``backend="love"``.
        workers: ``None`` (default): the exact path uses the caller's torch intra-op threads;
            an int ``>= 2``: that many single-threaded worker threads instead (more robust
            when other processes load the cores; see the module docstring).
        kernel: How the exact path evaluates candidates: ``"auto"`` (default) the compiled
            kernel (:mod:`~stipp_planner.gp.native`) when it is usable (built for AVX2 + FMA
            or AVX-512; any time rank), else torch operations; ``"torch"`` always torch;
            ``"compiled"`` like ``"auto"``, but an error when the library is not built or not
            loadable. :attr:`kernel` says which one runs.
        pending_X: Pending observations without values, shape ``(p, 3)`` (e.g. other
            vehicles' planned samples): the root map is conditioned on them as on the past
            ones (a GP's variance does not depend on observed values), so gains count only
            what they leave to learn. ``None``: none.

    Raises:
        InvalidInputError: On a wrong argument type, shape or value, or an unknown backend.
        NumericalError: If the Gram matrix of the past observations is singular even with jitter.
    """

    def __init__(
        self,
        hyper: GPHyperparameters,
        observed_X: np.ndarray,  # noqa: N803
        grid: QueryGrid,
        backend: str = "exact",
        noise_variance: float | None = None,
        *,
        cache_bytes: int = 256 * 2**20,
        batch_size: int | None = None,
        love_dtype: str = "float32",
        workers: int | None = None,
        kernel: str = "auto",
        pending_X: np.ndarray | None = None,  # noqa: N803
    ) -> None:
        if not isinstance(hyper, GPHyperparameters):
            raise InvalidInputError(
                f"InformationModel: expected GPHyperparameters, received {type(hyper).__name__}"
            )
        if not isinstance(grid, QueryGrid):
            raise InvalidInputError(
                f"InformationModel: expected a QueryGrid, received {type(grid).__name__}"
            )
        if backend not in BACKENDS:
            raise InvalidInputError(
                f"InformationModel: expected backend in {list(BACKENDS)}, received {backend!r}"
            )
        if noise_variance is None:
            noise_variance = hyper.noise_variance
        if (
            isinstance(noise_variance, bool)
            or not np.isscalar(noise_variance)
            or not math.isfinite(float(noise_variance))
            or float(noise_variance) <= 0.0
        ):
            raise InvalidInputError(
                "InformationModel: expected a positive finite noise_variance [field units^2], "
                f"received {noise_variance!r}"
            )
        if isinstance(cache_bytes, bool) or not isinstance(cache_bytes, int) or cache_bytes < 0:
            raise InvalidInputError(
                f"InformationModel: expected cache_bytes a non-negative int, received "
                f"{cache_bytes!r}"
            )
        if batch_size is not None and (
            isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1
        ):
            raise InvalidInputError(
                f"InformationModel: expected batch_size a positive int or None, received "
                f"{batch_size!r}"
            )
        self._hyper = hyper
        self._grid = grid
        self._backend = backend
        self._kernel = SeparableKernel(hyper)
        self._s2 = hyper.outputscale
        self._noise = float(noise_variance)
        self._x_past = as_points(observed_X, "observed_X")
        self._pending = (np.zeros((0, 3)) if pending_X is None
                         else as_points(pending_X, "pending_X"))
        if self._pending.shape[0]:
            self._x_past = np.vstack([self._x_past, self._pending])
        self._n = self._x_past.shape[0]
        self._nt, self._ns = grid.nt, grid.n_spatial
        self._cache = _LRUCache(cache_bytes)
        self._keys = itertools.count(1)
        # Identity of this model in its states. Not id(self): a freed model's address is
        # reused, while a state keeps this token alive, so no other model can hold it.
        self._token = object()
        self._batch = batch_size or max(1, _BATCH_BYTES // (8 * grid.size))
        if workers is not None and (
            isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
        ):
            raise InvalidInputError(
                f"InformationModel: expected workers a positive int or None, received "
                f"{workers!r}"
            )
        self._workers = workers
        self._n_workers = 1
        self._thread_depth = 0
        if kernel not in KERNELS:
            raise InvalidInputError(
                f"InformationModel: expected kernel in {list(KERNELS)}, received {kernel!r}"
            )
        if kernel == "compiled" and not native.available():
            raise InvalidInputError(
                f"InformationModel: kernel='compiled' but the compiled kernel is "
                f"{native.load_error()}"
            )
        self._kernel_choice = kernel

        if backend == "love":
            from stipp_planner.gp.gpytorch_model import LoveVarianceBackend

            self._love = LoveVarianceBackend(hyper, grid, self._noise, dtype=love_dtype)
            u_root = self._love_u(self._x_past)
        else:
            self._love = None
            with self._threads():
                u_root = self._setup_exact()
        self._root_entry = _Entry(u_root, float(u_root.min()))
        self._root = BranchState(
            0, None, 0.0, self._s2 * float(u_root.mean()), None, key=0, owner=self._token
        )

    # ------------------------------------------------------------------ public API

    @property
    def hyper(self) -> GPHyperparameters:
        """Hyperparameters of the model."""
        return self._hyper

    @property
    def grid(self) -> QueryGrid:
        """The query grid."""
        return self._grid

    @property
    def backend(self) -> str:
        """``"exact"`` or ``"love"``."""
        return self._backend

    @property
    def noise_variance(self) -> float:
        """Noise variance of past and planned observations [field units^2]."""
        return self._noise

    @property
    def kernel(self) -> str:
        """What evaluates candidates now: ``"compiled"``, ``"torch"`` or ``"love"``."""
        if self._love is not None:
            return "love"
        return "compiled" if self._use_native() else "torch"

    @property
    def time_rank(self) -> int:
        """Columns of the temporal basis (``nt`` when the full-rank form is used)."""
        return self._nt if self._love is not None or self._basis is None else self._r

    @property
    def pending_X(self) -> np.ndarray:  # noqa: N802
        """Pending observations the root is conditioned on, shape ``(p, 3)`` (a copy)."""
        return self._pending.copy()

    @property
    def prior_mean_variance(self) -> float:
        """Mean grid variance with no observations at all (= outputscale) [field units^2]."""
        return self._s2

    @property
    def root_mean_variance(self) -> float:
        """Mean grid variance given the past (and pending) observations [field units^2]."""
        return self._root.mean_variance

    @property
    def cache_nbytes(self) -> int:
        """Bytes held by cached node variances (the root's excluded)."""
        return self._cache.nbytes

    @property
    def n_cached(self) -> int:
        """Number of non-root nodes whose grid variance is cached."""
        return len(self._cache)

    def root(self) -> BranchState:
        """State of the current map: past observations only, gain 0."""
        return self._root

    def gains(
        self, parent: BranchState, candidates: np.ndarray, cumulative: bool = False
    ) -> np.ndarray:
        """Information gain of each candidate observation given a node (no state is kept).

        Args:
            parent: The node; its branch's planned observations count as observed.
            candidates: Candidate observations, shape ``(k, 3)``, columns ``x, y, t``.
            cumulative: Add ``parent.gain`` (the gain the child would have) if ``True``.

        Returns:
            Gains, shape ``(k,)`` [nats], each ``>= 0``.

        Raises:
            InvalidInputError: On a foreign state, a wrong shape or NaN/inf.
        """
        self._check_state(parent)
        cand = as_points(candidates, "candidates")
        gains, _ = self._evaluate(parent, cand, keep=False)
        return gains + parent.gain if cumulative else gains

    def extend(self, parent: BranchState, candidates: np.ndarray) -> list[BranchState]:
        """Child states of a node, one per candidate observation (batched).

        Args:
            parent: The node to extend.
            candidates: Planned observations, shape ``(k, 3)``, columns ``x, y, t``.

        Returns:
            ``k`` child states; child ``i`` = parent + planned observation ``candidates[i]``.

        Raises:
            InvalidInputError: On a foreign state, a wrong shape or NaN/inf.
        """
        self._check_state(parent)
        cand = as_points(candidates, "candidates")
        gains, payload = self._evaluate(parent, cand, keep=True)
        children = []
        for i in range(cand.shape[0]):
            entry, extra = payload[i]
            u = entry.u
            key = next(self._keys)
            child = BranchState(
                parent.depth + 1,
                cand[i].copy(),
                parent.gain + float(gains[i]),
                self._s2 * float(u.mean()),
                parent,
                key=key,
                owner=self._token,
                **extra,
            )
            self._cache.put(key, entry)
            weakref.finalize(child, self._cache.pop, key)
            children.append(child)
        return children

    def variance(self, state: BranchState) -> np.ndarray:
        """Posterior grid variance at a node.

        Args:
            state: The node.

        Returns:
            Variances of the latent field, shape ``(nt, ny, nx)`` [field units^2].

        Raises:
            InvalidInputError: On a foreign state.
        """
        self._check_state(state)
        u = self._node_u(state).u
        return (self._s2 * u).numpy().reshape(self._grid.shape).copy()

    def release(self, state: BranchState) -> None:
        """Free the cached grid variance of a node (it is recomputed if needed again).

        Args:
            state: The node (the root is kept).
        """
        self._check_state(state)
        self._cache.pop(state._key)

    def predicted_mean_variance(self, planned_X: np.ndarray) -> float:  # noqa: N803
        """Mean grid variance after the past plus the given planned observations.

        Used by the stopping rule (paper eq. 11: stop when it falls below a threshold).

        Args:
            planned_X: Planned observations, shape ``(p, 3)``, columns ``x, y, t``.

        Returns:
            Mean posterior variance over the grid [field units^2].

        Raises:
            InvalidInputError: On a wrong shape or NaN/inf.
        """
        planned = as_points(planned_X, "planned_X")
        if planned.shape[0] == 0:
            return self.root_mean_variance
        if self._love is not None:
            return self._s2 * float(self._love_u(np.vstack([self._x_past, planned])).mean())
        with self._threads():
            rows: list[torch.Tensor] = []
            ks_rows: list[torch.Tensor] = []
            kt_rows: list[torch.Tensor] = []
            x_a = self._x_past
            linv = self._linv_root
            self._ensure_basis(planned[:, 2])
            for p in planned:
                row, ks_row, kt_row = self._new_rows(linv, x_a, p[None, :])
                rows.append(row[:, 0])
                ks_rows.append(ks_row[0])
                kt_rows.append(kt_row[0])
                linv = _append_row(linv, row[:, 0])
                x_a = np.vstack([x_a, p[None, :]])
            u = self._root_entry.u.clone()
            f_a = torch.cat([self._f_past, self._project_t(torch.stack(kt_rows))])
            self._subtract_rows(u, rows, torch.stack(ks_rows), f_a)
        return self._s2 * float(u.mean())

    # ------------------------------------------------------------------ exact backend

    def _setup_exact(self) -> torch.Tensor:
        n, x = self._n, self._x_past
        gram = self._kernel(x, x)
        gram[np.diag_indices(n)] += self._noise
        lower, _ = cholesky_with_jitter(gram, context="Gram matrix of the past observations")
        linv = (
            scipy.linalg.solve_triangular(lower, np.eye(n), lower=True) if n else np.zeros((0, 0))
        )
        self._linv_root = torch.from_numpy(np.ascontiguousarray(linv))
        ks, kt = self._kernel.grid_factors(x, self._grid)
        self._ks_past = torch.from_numpy(np.ascontiguousarray(ks))
        self._kt_past = torch.from_numpy(np.ascontiguousarray(kt))
        # The compiled kernel reads the past rows per vector of columns: packed once, they are
        # contiguous (a single candidate at n = 1000 ran at 40 GF/s on the strided rows).
        self._ks_past_tiles = native.pack_columns(self._ks_past) if self._use_native() else None
        self._time_range = np.concatenate([self._grid.ts, x[:, 2]])
        self._set_basis(build_time_basis(self._kernel, self._grid.ts, x[:, 2], max(n, 1) + 10))
        # Root variance u = 1 - sum_k row_k^2, the rows of L^{-1} k(X, grid) / sigma.
        u = torch.ones((self._nt, self._ns), dtype=_DTYPE)
        if n:
            rows = [self._linv_root[k, : k + 1] for k in range(n)]
            self._subtract_rows(u, rows, None, self._f_past)
        return u

    def _set_basis(self, basis: np.ndarray | None) -> None:
        # The basis was verified on rows sampled densely over this range (build_time_basis).
        self._t_lo, self._t_hi = float(self._time_range.min()), float(self._time_range.max())
        self._basis = None if basis is None else torch.from_numpy(basis)
        self._r = self._nt if basis is None else basis.shape[1]
        self._f_past = self._project_t(self._kt_past)
        self._workspaces: dict[int, list[_Workspace]] = {}
        # Branch data depends on the basis (projected rows): start afresh.
        self._branch_cache: OrderedDict[int, tuple[Any, ...]] = OrderedDict()

    def _project_t(self, kt_rows: torch.Tensor) -> torch.Tensor:
        return kt_rows if self._basis is None else kt_rows @ self._basis

    def _ensure_basis(self, times: np.ndarray) -> None:
        """Rebuild the time basis if some times fall outside the range it was verified on."""
        if self._basis is None or times.size == 0:
            return
        if times.min() >= self._t_lo and times.max() <= self._t_hi:
            return
        self._time_range = np.concatenate([self._time_range, times])
        self._set_basis(
            build_time_basis(self._kernel, self._grid.ts, self._time_range, self._n + 10)
        )

    def _spaces(self, n_rows: int, k: int) -> tuple[list[_Workspace], int]:
        """Workspaces of the spatial slices fit for ``n_rows`` factor rows, and the workers.

        The grid's spatial columns are cut into slices of at most ``_SLICE_COLUMNS`` (narrow
        matrix products run faster) and at least one per worker thread; the caller's torch
        thread count chooses the number of workers. A few candidates (``k``) on one thread
        use one slice: their products are small and each slice costs fixed overhead.
        """
        workers = max(1, min(self._n_workers, _MAX_WORKERS, self._ns // 64))
        n_slices = max(workers, -(-self._ns // _SLICE_COLUMNS))
        if workers == 1 and k <= 2:
            n_slices = 1
        spaces = self._workspaces.get(n_slices)
        if spaces is None:
            edges = np.linspace(0, self._ns, n_slices + 1).round().astype(int)
            spaces = [
                _Workspace(self._ks_past, self._r, int(edges[i]), int(edges[i + 1]),
                           self._nt, self._batch)
                for i in range(n_slices)
            ]
            self._workspaces[n_slices] = spaces
        for ws in spaces:
            ws.reserve(n_rows + self._batch)
        return spaces, workers

    def _branch_data(
        self, state: BranchState
    ) -> tuple[torch.Tensor, np.ndarray, torch.Tensor | None, torch.Tensor | None, torch.Tensor]:
        """``L^{-1}``, inputs, grid factor rows and projected temporal rows of a node's set A.

        Returns:
            ``(L^{-1} (n_A, n_A), X_A (n_A, 3), Ks_branch (d, n_s) | None,
            Kt_branch (d, nt) | None, F_A (n_A, r))``. Kept for the most recently used nodes
            (a child's is its parent's plus one row).
        """
        if state.parent is None:
            return self._linv_root, self._x_past, None, None, self._f_past
        # Walk up to the nearest node with cached data (or the root), then build down.
        todo: list[BranchState] = []
        node: BranchState = state
        while node.parent is not None and node._key not in self._branch_cache:
            todo.append(node)
            node = node.parent
        if node.parent is None:
            data = (self._linv_root, self._x_past, None, None, self._f_past)
        else:
            self._branch_cache.move_to_end(node._key)
            data = self._branch_cache[node._key]
        for node in reversed(todo):
            linv_p, x_p, ks_p, kt_p, f_p = data
            linv = _append_row(linv_p, node._linv_row)
            ks_row, kt_row = node._ks_row[None, :], node._kt_row[None, :]
            data = (
                linv,
                np.vstack([x_p, node.point[None, :]]),
                ks_row if ks_p is None else torch.cat([ks_p, ks_row]),
                kt_row if kt_p is None else torch.cat([kt_p, kt_row]),
                torch.cat([f_p, self._project_t(kt_row)]),
            )
            self._branch_cache[node._key] = data
            if len(self._branch_cache) > _BRANCH_CACHE:
                self._branch_cache.popitem(last=False)
        return data

    def _new_rows(
        self, linv: torch.Tensor, x_a: np.ndarray, cand: np.ndarray
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """New ``L^{-1}`` rows over ``A + z`` for each candidate, and its grid factor rows.

        Returns:
            ``(rows (n_A + 1, k), ks (k, n_s), kt (k, nt))``; ``rows[:, i]`` is
            ``[-w_i / sqrt(s_i), 1 / sqrt(s_i)]`` with ``w = K_A^{-1} k(A, z)``,
            ``s = sigma^2 + sigma_n^2 - k(z, A) w``.
        """
        k_az = self._kernel(x_a, cand)
        k_az_t = torch.from_numpy(k_az)
        q = linv @ k_az_t
        w = linv.T @ q
        s = (self._s2 + self._noise) - (q * q).sum(0)
        s = torch.clamp_min(s, self._noise)  # s >= sigma_n^2 in exact arithmetic
        inv_sqrt = s.rsqrt()
        rows = torch.cat([-w * inv_sqrt, inv_sqrt[None, :]], dim=0)
        ks = torch.from_numpy(self._kernel.spatial_to_grid(cand[:, :2], self._grid.xs,
                                                           self._grid.ys))
        kt = torch.from_numpy(self._kernel.temporal(cand[:, 2], self._grid.ts))
        return rows, ks, kt

    def _lefts(
        self,
        lam_t: torch.Tensor,
        f_a: torch.Tensor,
        own: torch.Tensor | None,
        be: int,
    ) -> torch.Tensor:
        r"""Left factors of every batch: ``L[c, k, b, a] = F[a, k] lam_t[c B + b, a]``.

        Built once per call for all batches and shared by the spatial slices.

        Args:
            lam_t: Coefficients over A of each (padded) candidate, shape ``(C B, n_A)``
                (already multiplied by sigma).
            f_a: Projected temporal factor rows of A, shape ``(n_A, r)``.
            own: Own term of each candidate, ``coef * f_c`` of shape ``(C B, r)``, placed in
                column ``n_A + b`` (block-diagonal over a batch); ``None`` for no own term.
            be: Candidates per batch ``B``.

        Returns:
            Shape ``(C, r, B, n_A + B)`` (or ``n_A`` columns without own term), contiguous.
        """
        n_a, r = f_a.shape
        chunks = lam_t.shape[0] // be
        kk = n_a + (be if own is not None else 0)
        left = torch.empty((chunks, r, be, kk), dtype=_DTYPE)
        # Both factors contiguous along a: a strided broadcast runs several times slower.
        torch.mul(f_a.T.contiguous()[None, :, None, :], lam_t.view(chunks, 1, be, n_a),
                  out=left[..., :n_a])
        if own is not None and be == 1:
            left[..., n_a].copy_(own.view(chunks, r, 1))
        elif own is not None:
            left[..., n_a:].zero_()
            torch.diagonal(left[..., n_a:], dim1=2, dim2=3).copy_(
                own.view(chunks, be, r).transpose(1, 2)
            )
        return left

    def _chunk_grid_rows(self, ws: _Workspace, left: torch.Tensor) -> torch.Tensor:
        r"""``C[:, b] = sum_a L[k, b, a] V[:, k] (x) Ks[a]`` on one slice, shape ``(nt, B, w)``.

        One matrix product ``(r B x K)(K x w)`` gives the projected factor ``M`` (rows ordered
        time-basis index first, so ``M`` is also ``(r, B w)``), and one ``(nt x r)(r x B w)``
        product expands it to the grid.

        Args:
            ws: The slice's workspace; its first ``K`` spatial factor rows must be loaded
                (past rows, branch rows, then the batch's own rows, if any).
            left: The batch's left factor (see :meth:`_lefts`), shape ``(r, B, K)``.
        """
        r, b, kk = left.shape
        nt, w = self._nt, ws.width
        if self._basis is None:  # r == nt: the product is the grid rows already
            c = ws.cbuf[: nt * b * w].view(r * b, w)
            torch.mm(left.view(r * b, kk), ws.right[:kk], out=c)
            return c.view(nt, b, w)
        m = ws.mbuf[: r * b * w].view(r * b, w)
        torch.mm(left.view(r * b, kk), ws.right[:kk], out=m)
        c = ws.cbuf[: nt * b * w].view(nt, b * w)
        torch.mm(self._basis, m.view(r, b * w), out=c)
        return c.view(nt, b, w)

    def _subtract_rows(
        self,
        u: torch.Tensor,
        rows: list[torch.Tensor],
        ks_b: torch.Tensor | None,
        f_a: torch.Tensor,
    ) -> None:
        """``u -= sum_k C_k^2`` for the given ``L^{-1}`` rows (each over a prefix of A).

        ``ks_b`` are the branch's spatial rows, ``f_a`` the projected temporal rows of all A.
        """
        n_rows = f_a.shape[0]
        k = len(rows)
        chunks = -(-k // self._batch)
        be = -(-k // chunks)
        lam_t = torch.zeros((chunks * be, n_rows), dtype=_DTYPE)
        for j, row in enumerate(rows):
            lam_t[j, : row.numel()] = row
        lam_t.mul_(math.sqrt(self._s2))
        left = self._lefts(lam_t, f_a, None, be)
        spaces, workers = self._spaces(n_rows, len(rows))

        def job(ws: _Workspace) -> None:
            ws.load_branch(self._n, ks_b)
            u_w = u[:, ws.i0 : ws.i1]
            for ci in range(chunks):
                c = self._chunk_grid_rows(ws, left[ci])
                u_w.sub_(c.square_().sum(dim=1))

        _run(job, spaces, workers)

    def _evaluate_exact(
        self, parent: BranchState, cand: np.ndarray, keep: bool
    ) -> tuple[np.ndarray, list[Any]]:
        k = cand.shape[0]
        gains = np.zeros(k)
        payload: list[Any] = []
        if k == 0:
            return gains, payload
        self._ensure_basis(cand[:, 2])
        entry = self._node_u(parent)
        u_par, u_min = entry.u, entry.u_min
        linv, x_a, ks_b, _, f_a = self._branch_data(parent)
        nd = x_a.shape[0]
        rows, ks_c, kt_c = self._new_rows(linv, x_a, cand)
        f_c = self._project_t(kt_c)
        # Lower bound of every new variance ratio (Cauchy-Schwarz): sigma_n^2 / s.
        rho_min = float(rows[-1].min()) ** 2 * self._noise
        log_low = math.log(max(u_min * rho_min, 1e-300))
        group = self._nt if log_low * self._nt > _LOG_UNDERFLOW else max(
            1, int(_LOG_UNDERFLOW / log_low)
        )
        floor = 0.5 * u_min * rho_min if rho_min < 1e-6 else None
        p_old = entry.products(group)  # (G, n_s)
        if self._use_native():
            return self._evaluate_native(
                u_par, p_old, rows, ks_b, f_a, ks_c, kt_c, f_c, group, floor, keep
            )
        # Balanced batches of be candidates (the last padded with zero coefficients).
        chunks = -(-k // self._batch)
        be = -(-k // chunks)
        kp = chunks * be
        sigma = math.sqrt(self._s2)
        if kp == k:
            lam_t = rows[:-1].T * sigma
            own = f_c * (rows[-1] * sigma)[:, None]
        else:
            lam_t = torch.zeros((kp, nd), dtype=_DTYPE)
            torch.mul(rows[:-1].T, sigma, out=lam_t[:k])
            own = torch.zeros((kp, self._r), dtype=_DTYPE)
            torch.mul(f_c, (rows[-1] * sigma)[:, None], out=own[:k])
        left = self._lefts(lam_t, f_a, own, be)
        if kp > k:
            ks_c = torch.cat([ks_c, torch.zeros((kp - k, self._ns), dtype=_DTYPE)])
        n_groups = p_old.shape[0]
        u_kids = [torch.empty_like(u_par) for _ in range(k)] if keep else []
        p_kids = [torch.empty_like(p_old) for _ in range(k)] if keep else []
        spaces, workers = self._spaces(nd, k)
        parts = torch.empty((len(spaces), k), dtype=_DTYPE)
        kk = nd + be

        def job(ws: _Workspace) -> None:
            ws.load_branch(self._n, ks_b)
            i0, i1 = ws.i0, ws.i1
            u_w = u_par[:, None, i0:i1]
            prods = torch.empty((n_groups, kp, ws.width), dtype=_DTYPE)
            for ci in range(chunks):
                b0, b1 = ci * be, (ci + 1) * be
                ws.right[nd:kk].copy_(ks_c[b0:b1, i0:i1])
                c = self._chunk_grid_rows(ws, left[ci])
                # u - c^2 in place (or straight into the child's variance, one per batch).
                direct = keep and be == 1
                target = u_kids[b0][:, None, i0:i1] if direct else c
                out = torch.addcmul(u_w, c, c, value=-1.0, out=target)
                if floor is not None:
                    out.clamp_min_(floor)
                _group_products(out, group, prods[:, b0:b1])
                if keep and not direct:
                    for j in range(b0, min(b1, k)):
                        u_kids[j][:, i0:i1].copy_(out[:, j - b0])
            if keep:
                for j in range(k):
                    p_kids[j][:, i0:i1].copy_(prods[:, j])
            prods.div_(p_old[:, None, i0:i1])
            torch.sum(prods[:, :k].log_(), dim=(0, 2), out=parts[spaces.index(ws)])

        _run(job, spaces, workers)
        gains[:] = (parts[0] if len(spaces) == 1 else parts.sum(dim=0)).numpy()
        gains *= -0.5
        if keep:
            payload = [_child(u_kids[i], group, p_kids[i], rows, ks_c, kt_c, i) for i in range(k)]
        np.maximum(gains, 0.0, out=gains)
        return gains, payload

    def _use_native(self) -> bool:
        # Any rank: above native.max_rank(), and at full rank (no basis), it works in chunks.
        return self._kernel_choice != "torch" and native.usable()

    def _evaluate_native(
        self,
        u_par: torch.Tensor,
        p_old: torch.Tensor,
        rows: torch.Tensor,
        ks_b: torch.Tensor | None,
        f_a: torch.Tensor,
        ks_c: torch.Tensor,
        kt_c: torch.Tensor,
        f_c: torch.Tensor,
        group: int,
        floor: float | None,
        keep: bool,
    ) -> tuple[np.ndarray, list[Any]]:
        """Gains through the compiled kernel (the torch path's arithmetic, fused)."""
        k, nd = rows.shape[1], rows.shape[0] - 1
        sigma = math.sqrt(self._s2)
        per_cell = nd * self._nt if self._basis is None else self._r * (nd + self._nt)
        flops = 2.0 * k * self._ns * per_cell
        threads = self._workers if self._workers is not None else torch.get_num_threads()
        if flops < _NATIVE_THREAD_FLOPS:
            threads = 1
        u_kids = [torch.empty_like(u_par) for _ in range(k)] if keep else None
        prods = native.exact_gain_products(
            ks_past=self._ks_past, ks_past_tiles=self._ks_past_tiles, ks_branch=ks_b, f_a=f_a,
            lam=(rows[:-1].T * sigma).contiguous(), ks_c=ks_c, f_c=f_c.contiguous(),
            coef=(rows[-1] * sigma).contiguous(), basis=self._basis, u=u_par, floor=floor,
            group=group, u_kids=u_kids, threads=threads,
        )
        payload: list[Any] = []
        if keep:
            assert u_kids is not None  # noqa: S101 - set above when keep
            payload = [
                _child(u_kids[i], group, prods[i] if k == 1 else prods[i].clone(), rows, ks_c,
                       kt_c, i)
                for i in range(k)
            ]
        ratio = torch.div(prods, p_old[None], out=None if keep else prods)
        gains = ratio.log_().sum(dim=(1, 2)).numpy() * -0.5
        np.maximum(gains, 0.0, out=gains)
        return gains, payload

    def _recompute_exact(self, state: BranchState) -> torch.Tensor:
        """Grid variance of a node from its nearest cached ancestor (batched branch rows)."""
        nodes = state.branch()
        start, u0 = 0, self._root_entry.u
        for idx in range(len(nodes) - 2, -1, -1):
            entry = self._cache.get(nodes[idx]._key, touch=False)
            if entry is not None:
                start, u0 = idx + 1, entry.u
                break
        u = u0.clone()
        _, _, ks_b, _, f_a = self._branch_data(state)
        self._subtract_rows(u, [s._linv_row for s in nodes[start:]], ks_b, f_a)
        return u

    # ------------------------------------------------------------------ LOVE backend

    def _love_u(self, x: np.ndarray) -> torch.Tensor:
        assert self._love is not None  # noqa: S101 - internal invariant
        var = self._love.variance(x)
        return torch.from_numpy(var.reshape(self._nt, self._ns) / self._s2)

    def _evaluate_love(
        self, parent: BranchState, cand: np.ndarray, keep: bool
    ) -> tuple[np.ndarray, list[Any]]:
        u_par = self._node_u(parent).u
        x_a = np.vstack([self._x_past, parent.planned_points()])
        log_par = torch.log(u_par).sum()
        gains = np.zeros(cand.shape[0])
        payload: list[Any] = []
        for i in range(cand.shape[0]):
            u = self._love_u(np.vstack([x_a, cand[i : i + 1]]))
            gains[i] = max(0.0, 0.5 * float(log_par - torch.log(u).sum()))
            if keep:
                payload.append((_Entry(u), {}))
        return gains, payload

    # ------------------------------------------------------------------ shared machinery

    def _evaluate(
        self, parent: BranchState, cand: np.ndarray, keep: bool
    ) -> tuple[np.ndarray, list[Any]]:
        if self._love is not None:
            return self._evaluate_love(parent, cand, keep)
        with self._threads():
            return self._evaluate_exact(parent, cand, keep)

    @contextmanager
    def _threads(self) -> Iterator[None]:
        """Choose how the exact path runs in parallel for the duration of one public call.

        ``workers=None`` (default): the slices run one after another in the caller's thread,
        each operation on the caller's intra-op threads (``torch.set_num_threads``); fastest on
        an idle machine. ``workers=k``: ``k`` single-threaded worker threads share the slices
        (one synchronisation per call instead of one per operation), and the caller's intra-op
        team is not used meanwhile (an idle OpenMP team spins and would compete with them);
        several times faster than intra-op threads when other processes keep the cores busy,
        about 20-30% slower on an idle machine (measured at m = 31,250, n = 100).
        """
        if self._thread_depth or self._workers is None or self._workers < 2:
            self._thread_depth += 1
            try:
                yield
            finally:
                self._thread_depth -= 1
            return
        caller = torch.get_num_threads()
        self._n_workers = self._workers
        self._thread_depth = 1
        if caller > 1:
            torch.set_num_threads(1)
        try:
            yield
        finally:
            self._thread_depth = 0
            self._n_workers = 1
            if caller > 1:
                torch.set_num_threads(caller)

    def _check_state(self, state: object) -> None:
        if not isinstance(state, BranchState) or state._owner is not self._token:
            raise InvalidInputError(
                "InformationModel: expected a BranchState created by this model (root() or "
                f"extend()), received {type(state).__name__}"
                + ("" if not isinstance(state, BranchState) else " from another model")
            )

    def _node_u(self, state: BranchState) -> _Entry:
        if state.parent is None:
            return self._root_entry
        entry = self._cache.get(state._key)
        if entry is not None:
            return entry
        if self._love is not None:
            u = self._love_u(np.vstack([self._x_past, state.planned_points()]))
        else:
            with self._threads():
                u = self._recompute_exact(state)
        entry = _Entry(u)
        self._cache.put(state._key, entry)
        return entry


class _Entry:
    """Cached grid variance of a node: normalised ``u = v / sigma^2`` and derived values."""

    __slots__ = ("_prods", "_u_min", "u")

    def __init__(
        self, u: torch.Tensor, u_min: float | None = None,
        prods: tuple[int, torch.Tensor] | None = None,
    ) -> None:
        self.u = u
        self._u_min = u_min
        self._prods = prods

    @property
    def u_min(self) -> float:
        """Smallest grid value of ``u`` (computed on first use)."""
        if self._u_min is None:
            self._u_min = float(self.u.min())
        return self._u_min

    def products(self, group: int) -> torch.Tensor:
        """Products of ``u`` over time in groups of ``group`` steps, shape ``(G, n_s)``."""
        if self._prods is None or self._prods[0] != group:
            self._prods = (group, _group_products(self.u[:, None, :], group)[:, 0, :])
        return self._prods[1]

    @property
    def nbytes(self) -> int:
        """Bytes of ``u`` plus one row of products (fixed, so the cache's total stays exact)."""
        return (self.u.numel() + self.u.shape[-1]) * self.u.element_size()


class _LRUCache:
    """Node variances by key, least recently used evicted beyond a byte budget."""

    def __init__(self, budget: int) -> None:
        self.budget = budget
        self.nbytes = 0
        self._data: OrderedDict[int, _Entry] = OrderedDict()

    def __len__(self) -> int:
        return len(self._data)

    def get(self, key: int, touch: bool = True) -> _Entry | None:
        entry = self._data.get(key)
        if entry is not None and touch:
            self._data.move_to_end(key)
        return entry

    def put(self, key: int, entry: _Entry) -> None:
        self.pop(key)
        if entry.nbytes > self.budget:
            return
        self._data[key] = entry
        self.nbytes += entry.nbytes
        while self.nbytes > self.budget:
            _, old = self._data.popitem(last=False)
            self.nbytes -= old.nbytes

    def pop(self, key: int) -> None:
        entry = self._data.pop(key, None)
        if entry is not None:
            self.nbytes -= entry.nbytes


def _child(
    u: torch.Tensor, group: int, prods: torch.Tensor, rows: torch.Tensor, ks_c: torch.Tensor,
    kt_c: torch.Tensor, i: int,
) -> tuple[_Entry, dict[str, torch.Tensor]]:
    """Candidate ``i``'s cache entry and the rows its node keeps (see :class:`BranchState`)."""
    extra = {"linv_row": rows[:, i].clone(), "ks_row": ks_c[i].clone(),
             "kt_row": kt_c[i].clone()}
    return _Entry(u, None, (group, prods)), extra


def _append_row(linv: torch.Tensor, row: torch.Tensor) -> torch.Tensor:
    n = linv.shape[0]
    out = torch.zeros((n + 1, n + 1), dtype=_DTYPE)
    out[:n, :n] = linv
    out[n, :] = row
    return out


def _group_products(
    u: torch.Tensor, group: int, out: torch.Tensor | None = None
) -> torch.Tensor:
    """Products over time in groups: ``u (nt, B, w) -> (G, B, w)`` (into ``out`` if given)."""
    nt = u.shape[0]
    if out is None:
        out = torch.empty((-(-nt // group), *u.shape[1:]), dtype=u.dtype)
    for g, j in enumerate(range(0, nt, group)):
        torch.prod(u[j : j + group], dim=0, out=out[g])
    return out


class _Workspace:
    """Buffers of one spatial slice ``[i0, i1)`` of the exact path (one worker at a time).

    ``right`` holds spatial factor rows (this slice's columns): the past observations' first,
    then the branch's, then a batch's candidates'.
    """

    __slots__ = ("_ks_past", "b", "cbuf", "i0", "i1", "mbuf", "right", "rows", "width")

    def __init__(self, ks_past: torch.Tensor, r: int, i0: int, i1: int, nt: int, b: int) -> None:
        self._ks_past = ks_past
        self.i0, self.i1, self.width, self.b = i0, i1, i1 - i0, b
        self.mbuf = torch.empty(r * b * self.width, dtype=_DTYPE)
        self.cbuf = torch.empty(nt * b * self.width, dtype=_DTYPE)
        self.rows = 0
        self.reserve(ks_past.shape[0] + b)

    def reserve(self, rows: int) -> None:
        """Make room for ``rows`` factor rows (the past rows are copied in once)."""
        if rows <= self.rows:
            return
        rows += 16  # a branch grows one row at a time
        n = self._ks_past.shape[0]
        self.right = torch.empty((rows, self.width), dtype=_DTYPE)
        self.right[:n].copy_(self._ks_past[:, self.i0 : self.i1])
        self.rows = rows

    def load_branch(self, n: int, ks_b: torch.Tensor | None) -> None:
        """Copy a branch's spatial rows after the ``n`` past rows."""
        if ks_b is not None:
            self.right[n : n + ks_b.shape[0]].copy_(ks_b[:, self.i0 : self.i1])


_POOL: tuple[int, int, ThreadPoolExecutor] | None = None
_POOL_LOCK = threading.Lock()


def _worker_init() -> None:
    # Each worker runs its torch ops (and MKL) on one thread: the slices are the parallelism.
    # torch initialises a thread's count lazily from a process-wide default (which the caller
    # restores afterwards): get_num_threads() does that initialisation now, with 1.
    torch.set_num_threads(1)
    torch.get_num_threads()


def _pool(workers: int) -> ThreadPoolExecutor:
    """A process-wide pool of single-threaded torch workers (rebuilt after a fork)."""
    global _POOL
    with _POOL_LOCK:
        pid = os.getpid()
        if _POOL is None or _POOL[0] != pid or _POOL[1] < workers:
            caller = torch.get_num_threads()
            pool = ThreadPoolExecutor(workers, "stipp-gp", initializer=_worker_init)
            barrier = threading.Barrier(workers)
            for f in [pool.submit(barrier.wait) for _ in range(workers)]:
                f.result()
            # torch.set_num_threads in a worker also sets the default of threads created later;
            # restore the caller's value (the workers keep theirs).
            torch.set_num_threads(caller)
            if _POOL is not None and _POOL[0] == pid:
                _POOL[2].shutdown(wait=False)
            _POOL = (pid, workers, pool)
        return _POOL[2]


def _run(job: Callable[[_Workspace], None], spaces: list[_Workspace], workers: int) -> None:
    """Run ``job`` on every slice: inline for one worker, else slices shared among workers."""
    if workers == 1:
        for ws in spaces:
            job(ws)
        return

    def many(group: list[_Workspace]) -> None:
        for ws in group:
            job(ws)

    for f in [_pool(workers).submit(many, spaces[w::workers]) for w in range(workers)]:
        f.result()
