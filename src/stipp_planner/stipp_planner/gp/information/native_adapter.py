"""The compiled kernel (:mod:`~stipp_planner.gp.native`) as an evaluator of tree batches.

Booth & Carpin, Algorithm 1, batched across parents: one call of the compiled kernel's tree
form evaluates every (parent, candidate) pair of a batch, each candidate reading its own
parent's branch rows (by index into the node store) and grid variance, so a planning tree's
near-node extensions of many iterations cost one call. The children's variances go straight
into pooled buffers, their sums and minima come out of the same pass (no per-node torch
reductions), the kernel divides each child's products by its parent's as it writes them, and the
gains are one log and sum over the batch.
"""

from __future__ import annotations

import numpy as np
import torch

from stipp_planner.gp import native
from stipp_planner.gp.information.batch import ExactContext, TreeBatch
from stipp_planner.gp.information.cache import Entry, entry_nbytes

__all__ = ["NATIVE_THREAD_FLOPS", "NativeKernel"]

#: Work of one call [flop] below which the compiled kernel runs on one thread. Measured for one
#: candidate on this 2-core VM: two threads took 58 instead of 66 us at 1.7 Mflop, 88 instead of
#: 125 us at 3.6 Mflop.
NATIVE_THREAD_FLOPS = 1e6


class NativeKernel:
    """Tree batches through the compiled kernel's tree form."""

    name = "compiled"

    def run(
        self, b: TreeBatch, ctx: ExactContext
    ) -> tuple[np.ndarray, list[Entry | None], np.ndarray]:
        """Gains, child entries and mean variances of a batch."""
        k, nt, ns = b.k, ctx.nt, ctx.ns
        n_rows = b.lam.shape[1]
        per_cell = n_rows * nt if ctx.basis is None else ctx.r * (n_rows + nt)
        threads = ctx.policy.threads()
        if 2.0 * k * ns * per_cell < NATIVE_THREAD_FLOPS:
            threads = 1
        take = ctx.pool.take
        u_kids = ([take() for _ in range(k)] if b.keep is None else
                  [take() if kept else None for kept in b.keep.tolist()]) if b.make else None
        vsum = torch.empty((k, ns), dtype=torch.float64) if b.make else None
        vmin = torch.empty((k, ns), dtype=torch.float64) if b.make else None
        entries = b.parent_entries
        # The kernel divides each child's products by its parent's as it writes them: the
        # ratio whose log is the gain (eq. 10), with no gathering of the parents' rows per call.
        ratio = torch.empty((k, -(-nt // b.group), ns), dtype=torch.float64)
        prods = native.exact_gain_products_tree(
            ks_past=ctx.ks_past, ks_past_tiles=ctx.ks_past_tiles, f_past=ctx.f_past,
            ks_store=ctx.store.ks, f_store=ctx.store.f, branch_idx=b.anc, depth=b.depth,
            lam=b.lam, ks_c=b.ks_c, f_c=b.f_c, coef=b.coef, basis=ctx.basis,
            u_c=[e.u for e in entries], parent_idx=b.pidx, floor=b.floor, group=b.group,
            u_kids=u_kids, vsum=vsum, vmin=vmin, threads=threads,
            parent_prods=[e.products(b.group) for e in entries], ratios=ratio,
        )
        # The log and the sums in numpy: torch's log took three times as long on these sizes.
        r = ratio.numpy()
        gains = np.log(r, out=r).sum(axis=(1, 2))
        gains *= -0.5
        np.maximum(gains, 0.0, out=gains)
        if vsum is None or vmin is None or u_kids is None:
            return gains, [], np.zeros(0)
        means = vsum.sum(dim=1).numpy() * (ctx.s2 / (nt * ns))
        mins = vmin.amin(dim=1).tolist()
        rows = prods.unbind(0)  # one call for all the children's views (indexing costs ~2 us)
        size = next((entry_nbytes(u) for u in u_kids if u is not None), 0)
        kids: list[Entry | None] = [
            None if u is None else Entry(u, mins[i], (b.group, rows[i]), pooled=True, tiled=True,
                                         nbytes=size)
            for i, u in enumerate(u_kids)
        ]
        return gains, kids, means
