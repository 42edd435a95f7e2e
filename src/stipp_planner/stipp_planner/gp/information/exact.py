r"""The exact variance backend: Kronecker rank-one updates in float64 over a node store.

Booth & Carpin, Methods E (eq. 9-10) and Algorithm 1. For a node whose branch holds the past
observations plus the planned ones on the way to it (set :math:`A`), a further observation
:math:`z` changes the grid variance by a rank-one update whose coefficients are the new row of
:math:`L^{-1}` (:math:`L L^T = K_A + \sigma_n^2 I`). With the past block :math:`L_0^{-1}` shared
by every node, the branch part of :math:`L_A^{-1} = [[L_0^{-1}, 0], [P, Q]]` is the stored rows of
the branch's nodes, so for a batch of candidates with different parents

.. math::

    q = L_A^{-1} k(A, z) = [L_0^{-1} k_p;\ P k_p + Q k_b], \quad
    w = L_A^{-T} q, \quad s = \sigma^2 + \sigma_n^2 - |q|^2,

is one shared matrix product for the past part and small per-candidate products (branch depth
``d``) for the rest, and the new row is :math:`[-w / \sqrt s,\ 1 / \sqrt s]`. Every node's row,
grid-factor rows and ancestors live in a preallocated :class:`NodeStore` (arrays that grow by
doubling, slots reused when states are collected); its grid variance in the node cache
(:mod:`.cache`), tiled for the compiled kernel (:func:`~stipp_planner.gp.native.tile_variance`).
An evaluator chosen once (:mod:`.native_adapter` or :mod:`.torch_kernel`) turns a batch into
gains. An evicted node's variance is recomputed exactly from its parent's,
shallowest missing ancestor first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg
import torch

from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information.backend import Evaluation, VarianceBackend
from stipp_planner.gp.information.batch import BatchEvaluator, TreeBatch
from stipp_planner.gp.information.cache import Entry, VariancePool
from stipp_planner.gp.information.native_adapter import NativeKernel
from stipp_planner.gp.information.state import BranchState
from stipp_planner.gp.information.threads import ThreadPolicy
from stipp_planner.gp.information.time_basis import build_time_basis
from stipp_planner.gp.information.torch_kernel import TorchFallback, TorchKernel
from stipp_planner.gp.kernels import SeparableKernel, matern_correlation, rbf_correlation
from stipp_planner.gp.linalg import cholesky_with_jitter

__all__ = ["LOG_UNDERFLOW", "ExactBackend", "NodeStore"]

#: Log of the smallest product of variance ratios allowed before splitting the time axis.
LOG_UNDERFLOW = -700.0
_DTYPE = torch.float64


class NodeStore:
    """Per-node rows of the exact backend, in arrays indexed by slot (slot 0: zeros, padding).

    A node at depth ``d`` (its planned observation is the ``d``-th of its branch) keeps its row
    of :math:`L^{-1}` over :math:`A` (``row_past`` over the past observations, ``row_br[:d]``
    over its branch with its own diagonal entry last), its ancestors' slots ``anc[:d]`` (itself
    last), its point, and its grid-factor rows ``ks`` (spatial), ``kt`` (temporal) and ``f``
    (``kt`` projected on the time basis).

    Args:
        n: Past observations.
        ns: Grid spatial cells.
        nt: Grid times.
        r: Time-basis rank.
    """

    def __init__(self, n: int, ns: int, nt: int, r: int) -> None:
        cap, depth = 64, 8
        self.row_past = np.zeros((cap, n))
        self.row_br = np.zeros((cap, depth))
        self.anc = np.zeros((cap, depth), dtype=np.int64)
        self.pts = np.zeros((cap, 3))
        self.ks = torch.zeros((cap, ns), dtype=_DTYPE)
        self.kt = torch.zeros((cap, nt), dtype=_DTYPE)
        self.f = torch.zeros((cap, r), dtype=_DTYPE)
        self._free: list[int] = []
        self._top = 1

    @property
    def capacity(self) -> int:
        """Slots allocated."""
        return int(self.pts.shape[0])

    def alloc(self, k: int, depth: int) -> np.ndarray:
        """``k`` free slots for nodes up to ``depth`` deep, ``(k,)`` int64."""
        take = min(k, len(self._free))
        slots = [self._free.pop() for _ in range(take)]
        fresh = k - take
        if fresh:
            slots.extend(range(self._top, self._top + fresh))
            self._top += fresh
        self._reserve(self._top, depth)
        return np.asarray(slots, dtype=np.int64)

    def free(self, slot: int) -> None:
        """Give a slot back (its rows are overwritten by the next user)."""
        if slot > 0:
            self._free.append(slot)

    def _reserve(self, cap: int, depth: int) -> None:
        old_cap, old_depth = self.capacity, self.row_br.shape[1]
        if cap <= old_cap and depth <= old_depth:
            return
        new_cap = max(old_cap, 1 << max(cap - 1, 1).bit_length())
        new_depth = max(old_depth, depth + 4)

        def grow(a: np.ndarray, width: int | None = None) -> np.ndarray:
            shape = (new_cap, a.shape[1] if width is None else width)
            out = np.zeros(shape, dtype=a.dtype)
            out[:old_cap, : a.shape[1]] = a
            return out

        def grow_t(a: torch.Tensor) -> torch.Tensor:
            # No zero fill: a slot's rows are written when it is allocated, before any read
            # (slot 0, the padding, comes over with the old rows).
            out = torch.empty((new_cap, a.shape[1]), dtype=_DTYPE)
            out[:old_cap] = a
            return out

        self.row_past, self.pts = grow(self.row_past), grow(self.pts)
        self.row_br, self.anc = grow(self.row_br, new_depth), grow(self.anc, new_depth)
        self.ks, self.kt, self.f = grow_t(self.ks), grow_t(self.kt), grow_t(self.f)

    def reproject(self, basis: torch.Tensor | None) -> None:
        """Recompute ``f`` for a new time basis."""
        self.f = self.kt.clone() if basis is None else (self.kt @ basis).contiguous()


class ExactBackend(VarianceBackend):
    """Exact grid variances and gains (float64) through the compiled kernel or torch.

    Args:
        hyper: GP hyperparameters.
        x_past: Past (and pending) observation inputs ``(n, 3)``.
        grid: Query grid.
        noise: Noise variance [field units^2].
        cache_bytes: Node-variance cache budget [bytes].
        batch: Candidates per batched torch product.
        policy: Thread policy.
        compiled: Evaluate with the compiled kernel (else torch operations).
        pool: Grid buffers shared across models (``None``: its own).
    """

    def __init__(
        self, hyper: GPHyperparameters, x_past: np.ndarray, grid: QueryGrid, noise: float,
        cache_bytes: int, batch: int, policy: ThreadPolicy, compiled: bool,
        pool: VariancePool | None = None,
    ) -> None:
        super().__init__(grid, hyper.outputscale, noise, cache_bytes, pool)
        self._kernel = SeparableKernel(hyper)
        self._hyper = hyper
        self.policy = policy
        self.x_past = x_past
        self.n = n = x_past.shape[0]
        gram = self._kernel(x_past, x_past)
        gram[np.diag_indices(n)] += noise
        lower, _ = cholesky_with_jitter(gram, context="Gram matrix of the past observations")
        linv = (scipy.linalg.solve_triangular(lower, np.eye(n), lower=True)
                if n else np.zeros((0, 0)))
        self._linv0 = np.ascontiguousarray(linv)
        ks, kt = self._kernel.grid_factors(x_past, grid)
        self.ks_past = torch.from_numpy(np.ascontiguousarray(ks))
        self._kt_past = torch.from_numpy(np.ascontiguousarray(kt))
        # The compiled kernel reads the past rows per vector of columns: packed once, they are
        # contiguous (a single candidate at n = 1000 ran at 40 GF/s on the strided rows).
        self.ks_past_tiles = native.pack_columns(self.ks_past) if compiled else None
        self._torch = TorchKernel(self.ks_past, self.nt, batch, policy, self.s2)
        self._evaluator: BatchEvaluator = NativeKernel() if compiled else TorchFallback(
            self._torch)
        self.tiled = compiled  # the compiled tree form streams tiled variances
        self.name = self._evaluator.name
        self._time_range = np.concatenate([grid.ts, x_past[:, 2]])
        # The compiled kernel prefers any rank it holds in registers (time_basis).
        self._register_rank = native.max_rank() if compiled else 0
        basis = build_time_basis(self._kernel, grid.ts, x_past[:, 2], max(n, 1) + 10,
                                 register_rank=self._register_rank)
        self.store = NodeStore(n, self.ns, self.nt, self.nt if basis is None else basis.shape[1])
        self._set_basis(basis)

    # ------------------------------------------------------------------ time basis

    @property
    def time_rank(self) -> int:
        """Columns of the temporal basis (``nt`` when the full-rank form is used)."""
        return self.r

    def _set_basis(self, basis: np.ndarray | None) -> None:
        # The basis was verified on rows sampled densely over this range (build_time_basis).
        self._t_lo, self._t_hi = float(self._time_range.min()), float(self._time_range.max())
        self.basis = None if basis is None else torch.from_numpy(basis)
        self.r = self.nt if basis is None else basis.shape[1]
        self.f_past = self._project(self._kt_past).contiguous()
        self._torch.reset(self.basis)
        self.store.reproject(self.basis)

    def _project(self, kt_rows: torch.Tensor) -> torch.Tensor:
        return kt_rows if self.basis is None else kt_rows @ self.basis

    def _ensure_basis(self, times: np.ndarray) -> None:
        """Rebuild the time basis if some times fall outside the range it was verified on."""
        if self.basis is None or times.size == 0:
            return
        if times.min() >= self._t_lo and times.max() <= self._t_hi:
            return
        self._time_range = np.concatenate([self._time_range, times])
        self._set_basis(
            build_time_basis(self._kernel, self.grid.ts, self._time_range, self.n + 10,
                             register_rank=self._register_rank))

    # ------------------------------------------------------------------ rows

    def root_u(self) -> torch.Tensor:
        """Root variance ``u = 1 - sum_k row_k^2``, the rows of ``L^{-1} k(X, grid) / sigma``.

        Tiled when the compiled kernel evaluates (:attr:`tiled`).
        """
        u = torch.ones((self.nt, self.ns), dtype=_DTYPE)
        if self.n:
            linv = torch.from_numpy(self._linv0)
            with self.policy.active():
                self._torch.subtract_rows(u, [linv[k, : k + 1] for k in range(self.n)], None,
                                          self.f_past)
        return native.tile_variance(u) if self.tiled else u

    def branch_rows(self, anc: np.ndarray) -> tuple[torch.Tensor | None, torch.Tensor]:
        """Spatial rows ``(d, ns)`` of a branch (slots ``anc``) and projected rows of its A."""
        if anc.size == 0:
            return None, self.f_past
        sel = torch.from_numpy(np.ascontiguousarray(anc))
        return self.store.ks[sel], torch.cat([self.f_past, self.store.f[sel]])

    def _pair_covariance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``k(a[..., j, :], b[..., :])`` elementwise, ``a (k, D, 3)``, ``b (k, 3)`` -> ``(k, D)``.

        The same operations as :class:`~stipp_planner.gp.kernels.SeparableKernel` on pairs.
        """
        h = self._hyper
        dx = a[..., 0] - b[:, None, 0]
        dy = a[..., 1] - b[:, None, 1]
        ks = self._kernel._spatial_from_distance(np.sqrt(dx * dx + dy * dy))
        if h.temporal_kernel != "none":
            r = np.abs(a[..., 2] - b[:, None, 2]) / h.temporal_lengthscale
            ks *= rbf_correlation(r) if h.temporal_kernel == "rbf" else matern_correlation(
                r, h.temporal_nu)
        ks *= h.outputscale
        return ks

    def _new_rows(
        self, slots: np.ndarray, depth: np.ndarray, cand: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """New ``L^{-1}`` rows of candidates over their parents' sets A (block form above).

        Args:
            slots: Parent store slot per candidate (0 for the root), ``(k,)``.
            depth: Parent depth per candidate, ``(k,)``.
            cand: Candidates ``(k, 3)``.

        Returns:
            ``(row_past (k, n), row_br (k, D + 1), inv_sqrt_s (k,), anc (k, D))``; ``row_br``
            has the branch part and the candidate's own entry at column ``depth``.
        """
        k = cand.shape[0]
        d_max = int(depth.max()) if k else 0
        kp = self._kernel(self.x_past, cand)  # (n, k)
        q0 = self._linv0 @ kp
        s = (self.s2 + self.noise) - np.einsum("nk,nk->k", q0, q0)
        w_past = self._linv0.T @ q0
        anc = self.store.anc[slots, :d_max]
        row_br = np.zeros((k, d_max + 1))
        if d_max:
            p_rows = self.store.row_past[anc]  # (k, D, n)
            q_rows = self.store.row_br[anc][:, :, :d_max]  # (k, D, D)
            kb = self._pair_covariance(self.store.pts[anc], cand)
            kb *= np.arange(d_max)[None, :] < depth[:, None]
            q1 = np.einsum("kdn,nk->kd", p_rows, kp) + np.einsum("kde,ke->kd", q_rows, kb)
            s -= np.einsum("kd,kd->k", q1, q1)
            w_past += np.einsum("kdn,kd->nk", p_rows, q1)
            row_br[:, :d_max] = np.einsum("kde,kd->ke", q_rows, q1)
        s = np.maximum(s, self.noise)  # s >= sigma_n^2 in exact arithmetic
        inv = 1.0 / np.sqrt(s)
        row_past = w_past.T * -inv[:, None]
        row_br *= -inv[:, None]
        row_br[np.arange(k), depth] = inv
        return row_past, row_br, inv, anc

    # ------------------------------------------------------------------ evaluation

    def _entries(
        self, parents: Sequence[BranchState]
    ) -> tuple[np.ndarray, list[Entry], list[BranchState]]:
        """Distinct parents, their cached variances (recomputing missing ones) and indices."""
        index: dict[int, int] = {}
        uniq: list[BranchState] = []
        pidx = np.empty(len(parents), dtype=np.int64)
        for i, p in enumerate(parents):
            j = index.get(id(p))
            if j is None:
                j = index[id(p)] = len(uniq)
                uniq.append(p)
            pidx[i] = j
        self._materialise(uniq)
        return pidx, [self.node_entry(p) for p in uniq], uniq

    def _materialise(self, states: Sequence[BranchState]) -> None:
        """Recompute the missing variances of states and their ancestors, level by level."""
        missing: dict[int, BranchState] = {}
        for s in states:
            node: BranchState | None = s
            while (node is not None and node.parent is not None and id(node) not in missing
                   and self.cache.get(node._key, touch=False) is None):
                missing[id(node)] = node
                node = node.parent
        if not missing:
            return
        by_depth: dict[int, list[BranchState]] = {}
        for node in missing.values():
            by_depth.setdefault(node.depth, []).append(node)
        for depth in sorted(by_depth):
            nodes = by_depth[depth]
            slots = np.array([nd._slot for nd in nodes], dtype=np.int64)
            parents = [nd.parent for nd in nodes if nd.parent is not None]
            d = depth - 1
            lam = np.concatenate([self.store.row_past[slots], self.store.row_br[slots, :d]], 1)
            coef = self.store.row_br[slots, d]
            batch = self._batch(parents, np.full(len(nodes), d, dtype=np.int64),
                                self.store.anc[slots, :d], lam, coef,
                                self.store.ks[torch.from_numpy(slots)],
                                self.store.f[torch.from_numpy(slots)], make=True, keep=None)
            _, kids, _ = self._evaluator.run(batch, self)
            for nd, entry in zip(nodes, kids, strict=True):
                assert entry is not None  # noqa: S101 - keep=None keeps every variance
                self.cache.put(nd._key, entry)

    def _batch(
        self, parents: Sequence[BranchState], depth: np.ndarray, anc: np.ndarray,
        lam: np.ndarray, coef: np.ndarray, ks_c: torch.Tensor, f_c: torch.Tensor, *,
        make: bool, keep: np.ndarray | None,
    ) -> TreeBatch:
        pidx, entries, _ = self._entries(parents)
        sigma = math.sqrt(self.s2)
        u_min = min(e.u_min for e in entries)
        # Lower bound of every new variance ratio (Cauchy-Schwarz): sigma_n^2 / s.
        rho_min = float(np.min(coef)) ** 2 * self.noise if coef.size else 1.0
        log_low = math.log(max(u_min * rho_min, 1e-300))
        group = self.nt if log_low * self.nt > LOG_UNDERFLOW else max(
            1, int(LOG_UNDERFLOW / log_low))
        floor = 0.5 * u_min * rho_min if rho_min < 1e-6 else None
        return TreeBatch(
            pidx=pidx, parent_entries=entries, depth=np.ascontiguousarray(depth),
            anc=np.ascontiguousarray(anc, dtype=np.int64),
            lam=torch.from_numpy(np.ascontiguousarray(lam * sigma)),
            coef=torch.from_numpy(np.ascontiguousarray(coef * sigma)),
            ks_c=ks_c, f_c=f_c.contiguous(), group=group, floor=floor, make=make, keep=keep,
        )

    def evaluate(
        self, parents: Sequence[BranchState], cand: np.ndarray, keep: np.ndarray | None,
        make: bool,
    ) -> Evaluation:
        """Gains (and child rows, stored, when ``make``) of ``cand[i]`` added to ``parents[i]``."""
        k = cand.shape[0]
        if k == 0:
            return Evaluation(np.zeros(0), np.zeros(0), [], np.zeros(0, dtype=np.int64))
        with self.policy.active():
            self._ensure_basis(cand[:, 2])
            slots = np.fromiter((max(p._slot, 0) for p in parents), np.int64, k)
            depth = np.fromiter((p.depth for p in parents), np.int64, k)
            row_past, row_br, inv, anc = self._new_rows(slots, depth, cand)
            d_max = anc.shape[1]
            ks_c = torch.from_numpy(
                self._kernel.spatial_to_grid(cand[:, :2], self.grid.xs, self.grid.ys))
            kt_c = torch.from_numpy(self._kernel.temporal(cand[:, 2], self.grid.ts))
            f_c = self._project(kt_c)
            lam = np.concatenate([row_past, row_br[:, :d_max]], axis=1)
            batch = self._batch(parents, depth, anc, lam, inv, ks_c, f_c, make=make, keep=keep)
            gains, kids, means = self._evaluator.run(batch, self)
            if not make:
                return Evaluation(gains)
            # The children's rows go into the store (one slot each, every child: a child
            # without a kept variance may still be extended, its variance then recomputed).
            new = self.store.alloc(k, d_max + 1)
            st = self.store
            st.row_br[new] = 0.0  # reused slots: the padding must read as zeros
            st.anc[new] = 0
            st.row_past[new] = row_past
            st.row_br[new, : d_max + 1] = row_br
            st.anc[new, :d_max] = anc
            st.anc[new, depth] = new
            st.pts[new] = cand
            sel = torch.from_numpy(new)
            st.ks[sel] = ks_c
            st.kt[sel] = kt_c
            st.f[sel] = f_c
        return Evaluation(gains, means, kids, new)

    def recompute(self, state: BranchState) -> torch.Tensor:
        """A node's variance from its nearest cached ancestor (exactly)."""
        with self.policy.active():
            self._materialise([state])
        entry = self.cache.get(state._key)
        if entry is None:  # the cache holds less than one node: compute it outside
            parent = self.node_entry(state.parent) if state.parent is not None else None
            assert parent is not None  # noqa: S101 - only non-root states are recomputed
            u = parent.row_major().clone()
            slot, d = state._slot, state.depth
            row = torch.from_numpy(np.concatenate(
                [self.store.row_past[slot], self.store.row_br[slot, :d]]))
            ks_b, f_a = self.branch_rows(self.store.anc[slot, : d - 1])
            ks_all = (self.store.ks[slot : slot + 1] if ks_b is None
                      else torch.cat([ks_b, self.store.ks[slot : slot + 1]]))
            f_all = torch.cat([f_a, self.store.f[slot : slot + 1]])
            with self.policy.active():
                self._torch.subtract_rows(u, [row], ks_all, f_all)
            return native.tile_variance(u) if self.tiled else u
        return entry.u

    def free_slot(self, slot: int) -> None:
        """Give back a node-store slot."""
        self.store.free(slot)
