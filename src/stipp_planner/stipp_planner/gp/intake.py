r"""How many queued samples go into the GP next: batches of any size, in pieces that fit.

The mapper queues every admitted sample and appends them to the GP in blocks (Booth & Carpin,
Methods B: one Cholesky extension per block). A block of :math:`k` samples onto :math:`n` costs
about :math:`k (n^2 + n k + k^2/3)` multiply-adds and :math:`8 (n k + k^2)` bytes of
temporaries, and the exact GP's factor holds :math:`8\,\mathrm{cap}^2` bytes (``cap`` doubles as
it grows). One 100,000-sample ``SampleArray`` in one block asked for 74.5 GiB, failed with a
``MemoryError`` and was lost while counted as accepted; 20,000 into the bounded GP in one block
kept 16,367 observations against a cap of 1,500 and held the executor for 75 s (issue 25).

:class:`IntakeSizer` decides each piece: as many queued samples as fit the memory bound
(``max_memory_mb``: factor, temporaries and the posterior grid's ``24 n`` bytes per grid cell)
and a wall-time budget per callback (a cost model whose rate is learnt from the pieces done),
and for a bounded GP at most a quarter of its cap, so the cap holds after every piece. When the
exact GP is full, :meth:`IntakeSizer.room` is 0: the node refuses the rest, counted and logged,
rather than lose it.

Plain Python (no rclpy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["IntakeSizer", "exact_gp_bytes"]

_F64 = 8.0


def exact_gp_bytes(n: int, capacity: int, k: int, grid_cells: int) -> float:
    """Peak memory of appending ``k`` observations to an exact GP of ``n`` [bytes].

    Args:
        n: Observations in the GP.
        capacity: Rows its Cholesky buffer holds now (it doubles when ``n + k`` exceeds it).
        k: Observations appended in one block.
        grid_cells: Cells of the posterior grid predicted afterwards (``grid_nx * grid_ny``).

    Returns:
        Buffer (old and grown, during the copy), the block's temporaries and the grid
        prediction's ``3 (n + k)`` factors per cell.
    """
    total = n + k
    buffer = _F64 * capacity * capacity
    if total > capacity:
        buffer += _F64 * max(2 * capacity, total) ** 2
    temporaries = _F64 * (3.0 * n * k + 3.0 * k * k)
    grid = 3.0 * _F64 * total * grid_cells
    return buffer + temporaries + grid


@dataclass
class IntakeSizer:
    """Sizes the pieces of the GP intake (see the module docstring).

    Attributes:
        max_memory_mb: Memory bound of the model [MiB].
        grid_cells: Posterior grid cells (``grid_nx * grid_ny``).
        budget_s: Wall time one piece should take [s] (a callback's share; well under 1 s).
        rate: Learnt seconds per multiply-add of a block update [s].
        max_piece: Largest piece whatever the model says.
    """

    max_memory_mb: float
    grid_cells: int
    budget_s: float = 0.2
    rate: float = 2e-9
    max_piece: int = 50_000

    def room(self, n: int, capacity: int) -> int:
        """How many more observations an exact GP of ``n`` may ever take under the bound."""
        limit = self.max_memory_mb * 2**20
        if exact_gp_bytes(n, capacity, 0, self.grid_cells) > limit:
            return 0
        lo, hi = 0, 1
        while exact_gp_bytes(n + hi, max(capacity, 2 * (n + hi)), 0, self.grid_cells) <= limit:
            lo, hi = hi, 2 * hi
        while hi - lo > 1:  # the largest total whose doubled buffer still fits
            mid = (lo + hi) // 2
            fits = exact_gp_bytes(n + mid, max(capacity, 2 * (n + mid)), 0,
                                  self.grid_cells) <= limit
            lo, hi = (mid, hi) if fits else (lo, mid)
        return lo

    def piece(self, pending: int, n: int, capacity: int | None, cap: int | None = None) -> int:
        """How many of ``pending`` queued samples to append now.

        Args:
            pending: Samples queued.
            n: Observations in the GP.
            capacity: Its Cholesky buffer's rows (exact GP), or None (bounded GP: its own
                cap bounds memory).
            cap: The bounded GP's ``max_observations`` (pieces are at most a quarter of it).

        Returns:
            Between 1 and ``pending`` (0 if nothing is pending or the exact GP has no room).
        """
        if pending <= 0:
            return 0
        k = min(pending, self.max_piece)
        if cap is not None:
            k = min(k, max(1, cap // 4))
        if capacity is not None:
            k = min(k, self.room(n, capacity))
            limit = self.max_memory_mb * 2**20
            while k > 1 and exact_gp_bytes(n, capacity, k, self.grid_cells) > limit:
                k //= 2
        m = n if capacity is not None else min(n, cap or n)
        while k > 1 and self._cost(m, k) * self.rate > self.budget_s:
            k //= 2
        return max(k, 0)

    def took(self, n: int, k: int, seconds: float) -> None:
        """Learn the rate from a piece of ``k`` onto ``n`` that took ``seconds`` [s]."""
        cost = self._cost(n, k)
        if k <= 0 or cost <= 0 or not math.isfinite(seconds) or seconds <= 0:
            return
        observed = seconds / cost
        self.rate = max(0.5 * self.rate + 0.5 * observed, 1e-12)

    @staticmethod
    def _cost(n: int, k: int) -> float:
        return k * (float(n) * n + float(n) * k + k * k / 3.0) + 2000.0 * k
