r"""The exact information gain as torch operations (the fallback of the compiled kernel).

Booth & Carpin, Methods E (eq. 10). For the candidates of one parent (set :math:`A`), with
coefficients :math:`\lambda` over :math:`A \cup \{z\}` (the new row of :math:`L^{-1}`), the grid
rows of the rank-one update are
:math:`c(g_{ij}, z) = \sigma^2 \sum_a \lambda_a K_s[a, i] K_t[a, j]`: a
:math:`(n_t \times n)(n \times n_s)` product, never an :math:`m \times m` or
:math:`m \times n` matrix. Candidates are processed in batches of ``B``; all matrix products and
the final reduction run in torch float64 into preallocated buffers. Per batch, one
``(r B x K)(K x w)`` product (left factor built once per call for all batches, the candidates'
own terms as a block-diagonal part of it) and one ``(nt x r)(r x B w)`` product give the grid
rows. The spatial columns are cut into slices of at most 320 cells (narrow products run
faster), shared among worker threads when ``workers`` is set (:mod:`.threads`). The reduction
takes one log per spatial cell of the product over time of the variance ratios, with the time
axis split into groups when the product could underflow. Same arithmetic as the compiled
kernel (:mod:`.native_adapter`).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from stipp_planner.gp.information.batch import ExactContext, TreeBatch
from stipp_planner.gp.information.cache import Entry, group_products
from stipp_planner.gp.information.threads import ThreadPolicy, run_slices

__all__ = ["TorchFallback", "TorchKernel"]

#: Most worker threads (spatial slices) of the torch path.
_MAX_WORKERS = 8
#: Widest spatial slice of one matrix product [grid cells] (25 x 25 grids: two slices).
_SLICE_COLUMNS = 320
_DTYPE = torch.float64


class _Workspace:
    """Buffers of one spatial slice ``[i0, i1)`` (one worker at a time).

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
        if ks_b is not None and ks_b.shape[0]:
            self.right[n : n + ks_b.shape[0]].copy_(ks_b[:, self.i0 : self.i1])


class TorchKernel:
    """Grid rows, variance updates and gains of one parent's candidates in torch.

    Args:
        ks_past: Spatial grid-factor rows of the past observations, ``(n, ns)``.
        nt: Grid times.
        batch: Candidates per batched product.
        policy: Thread policy of the model.
        s2: Outputscale.
    """

    def __init__(
        self, ks_past: torch.Tensor, nt: int, batch: int, policy: ThreadPolicy, s2: float
    ) -> None:
        self._ks_past = ks_past
        self._n, self._ns = ks_past.shape
        self._nt, self._batch, self._policy, self._s2 = nt, batch, policy, s2
        self.reset(None)

    def reset(self, basis: torch.Tensor | None) -> None:
        """Use a new time basis (``None``: the identity, full rank)."""
        self._basis = basis
        self._r = self._nt if basis is None else basis.shape[1]
        self._workspaces: dict[int, list[_Workspace]] = {}

    def _spaces(self, n_rows: int, k: int) -> tuple[list[_Workspace], int]:
        """Workspaces of the spatial slices fit for ``n_rows`` factor rows, and the workers.

        Slices of at most ``_SLICE_COLUMNS`` cells and at least one per worker thread; a few
        candidates (``k``) on one thread use one slice (each slice costs fixed overhead).
        """
        workers = max(1, min(self._policy.n_workers, _MAX_WORKERS, self._ns // 64))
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

    def _lefts(
        self, lam_t: torch.Tensor, f_a: torch.Tensor, own: torch.Tensor | None, be: int
    ) -> torch.Tensor:
        r"""Left factors of every batch: ``L[c, k, b, a] = F[a, k] lam_t[c B + b, a]``.

        Args:
            lam_t: Coefficients over A of each (padded) candidate, ``(C B, n_A)`` (times sigma).
            f_a: Projected temporal factor rows of A, ``(n_A, r)``.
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
        r"""``C[:, b] = sum_a L[k, b, a] V[:, k] (x) Ks[a]`` on one slice, ``(nt, B, w)``."""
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

    def subtract_rows(
        self, u: torch.Tensor, rows: list[torch.Tensor], ks_b: torch.Tensor | None,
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

        run_slices(job, spaces, workers)

    def evaluate(
        self, u_par: torch.Tensor, p_old: torch.Tensor, lam: torch.Tensor, coef: torch.Tensor,
        ks_b: torch.Tensor | None, f_a: torch.Tensor, ks_c: torch.Tensor, f_c: torch.Tensor,
        group: int, floor: float | None, keep: bool,
    ) -> tuple[np.ndarray, list[torch.Tensor], list[torch.Tensor]]:
        """Gains of one parent's ``k`` candidates; their variances and products if ``keep``.

        Args:
            u_par: The parent's normalised grid variance ``(nt, ns)``.
            p_old: Its products over time groups ``(G, ns)``.
            lam: Coefficients over A of each candidate, ``(k, n_A)`` (times sigma).
            coef: Own coefficients ``(k,)`` (times sigma).
            ks_b: The branch's spatial rows ``(d, ns)`` or ``None``.
            f_a: Projected temporal rows of A, ``(n_A, r)``.
            ks_c: The candidates' spatial rows ``(k, ns)``.
            f_c: Their projected temporal rows ``(k, r)``.
            group: Time steps per product group.
            floor: Lower clamp of the new variances or ``None``.
            keep: Return each candidate's variance and products.

        Returns:
            ``(gains (k,), variances, products)`` (empty lists unless ``keep``).
        """
        k, nd = lam.shape
        chunks = -(-k // self._batch)
        be = -(-k // chunks)
        kp = chunks * be
        lam_t = torch.zeros((kp, nd), dtype=_DTYPE)
        lam_t[:k] = lam
        own = torch.zeros((kp, self._r), dtype=_DTYPE)
        torch.mul(f_c, coef[:, None], out=own[:k])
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
                group_products(out, group, prods[:, b0:b1])
                if keep and not direct:
                    for j in range(b0, min(b1, k)):
                        u_kids[j][:, i0:i1].copy_(out[:, j - b0])
            if keep:
                for j in range(k):
                    p_kids[j][:, i0:i1].copy_(prods[:, j])
            prods.div_(p_old[:, None, i0:i1])
            torch.sum(prods[:, :k].log_(), dim=(0, 2), out=parts[spaces.index(ws)])

        run_slices(job, spaces, workers)
        gains = (parts[0] if len(spaces) == 1 else parts.sum(dim=0)).numpy() * -0.5
        np.maximum(gains, 0.0, out=gains)
        return gains, u_kids, p_kids


class TorchFallback:
    """Tree batches as torch operations, one parent's candidates at a time."""

    name = "torch"

    def __init__(self, kernel: TorchKernel) -> None:
        self.kernel = kernel

    def run(
        self, b: TreeBatch, ctx: ExactContext
    ) -> tuple[np.ndarray, list[Entry | None], np.ndarray]:
        """Gains, child entries and mean variances of a batch."""
        gains, means = np.zeros(b.k), np.zeros(b.k)
        kids: list[Entry | None] = [None] * b.k
        for j, entry in enumerate(b.parent_entries):
            idx = np.flatnonzero(b.pidx == j)
            sel = torch.from_numpy(idx)
            d = int(b.depth[idx[0]])
            ks_b, f_a = ctx.branch_rows(b.anc[idx[0], :d])
            g, u_kids, p_kids = self.kernel.evaluate(
                entry.u, entry.products(b.group), b.lam[sel, : ctx.n + d].contiguous(),
                b.coef[sel], ks_b, f_a, b.ks_c[sel], b.f_c[sel], b.group, b.floor, b.make,
            )
            gains[idx] = g
            if not b.make:
                continue
            for pos, i in enumerate(idx):
                means[i] = ctx.s2 * float(u_kids[pos].mean())
                if b.keep is None or b.keep[i]:
                    kids[i] = Entry(u_kids[pos], None, (b.group, p_kids[pos]))
        return gains, kids, means
