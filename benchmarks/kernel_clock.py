"""Time spent inside the compiled kernel, measured around the product's own calls.

The information model evaluates every tree batch (and ``model.gains``) through one call of
:func:`stipp_planner.gp.native.exact_gain_products_tree`. :class:`KernelClock` wraps that
function for the duration of a ``with`` block, so a benchmark can split a tree's wall time into
the compiled kernel (arithmetic and memory traffic) and everything around it (Python, numpy and
torch), which is what says how far the in-tree cost can fall without changing the kernel. The
wrapper adds two clock reads per model call (tens per tree).
"""

from __future__ import annotations

import time
from types import TracebackType
from typing import Any


class KernelClock:
    """Seconds, calls and candidates of the compiled tree kernel inside a ``with`` block."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self.candidates = 0
        self._original: Any = None

    def reset(self) -> None:
        """Zero the totals."""
        self.seconds, self.calls, self.candidates = 0.0, 0, 0

    def __enter__(self) -> KernelClock:
        from stipp_planner.gp import native

        self._original = original = native.exact_gain_products_tree

        def timed(**kwargs: Any) -> Any:
            tic = time.perf_counter()
            try:
                return original(**kwargs)
            finally:
                self.seconds += time.perf_counter() - tic
                self.calls += 1
                self.candidates += int(kwargs["ks_c"].shape[0])

        native.exact_gain_products_tree = timed
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 trace: TracebackType | None) -> None:
        from stipp_planner.gp import native

        native.exact_gain_products_tree = self._original
