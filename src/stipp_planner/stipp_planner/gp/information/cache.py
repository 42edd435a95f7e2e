"""Node-variance cache of the information model: LRU by bytes over a pool of grid buffers.

A node's normalised grid variance ``u = v / sigma^2`` (``nt x ns`` float64, 250 kB at the
paper's m = 31,250) is what its children's gains need (Algorithm 1, eq. 10). They live in an
LRU cache of ``cache_bytes``; an evicted node's variance is recomputed exactly when needed.
Buffers come from a pool of preallocated slabs and go back to it on eviction, so a growing tree
does not pay fresh pages (page faults) per node; a buffer evicted during a call is reused only
after the call (:meth:`VariancePool.settle`), never while the call may still read it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import torch

from stipp_planner.gp import native

__all__ = ["Entry", "LRUCache", "VariancePool", "entry_nbytes", "group_products"]

#: Grid buffers per slab of the pool.
_SLAB = 32


def group_products(
    u: torch.Tensor, group: int, out: torch.Tensor | None = None
) -> torch.Tensor:
    """Products over time in groups: ``u (nt, B, w) -> (G, B, w)`` (into ``out`` if given)."""
    nt = u.shape[0]
    if out is None:
        out = torch.empty((-(-nt // group), *u.shape[1:]), dtype=u.dtype)
    for g, j in enumerate(range(0, nt, group)):
        torch.prod(u[j : j + group], dim=0, out=out[g])
    return out


def entry_nbytes(u: torch.Tensor) -> int:
    """What an :class:`Entry` of variance ``u`` counts against the cache budget [bytes]."""
    return (u.numel() + u.shape[-1]) * u.element_size()


class Entry:
    """Cached grid variance of a node: normalised ``u = v / sigma^2`` and derived values.

    ``u`` is ``(nt, ns)`` row-major, or, when ``tiled``, holds its values in the tiled layout
    the compiled kernel's tree form streams (:func:`~stipp_planner.gp.native.tile_variance`).
    """

    __slots__ = ("_prods", "_u_min", "nbytes", "pooled", "tiled", "u")

    def __init__(
        self, u: torch.Tensor, u_min: float | None = None,
        prods: tuple[int, torch.Tensor] | None = None, pooled: bool = False,
        tiled: bool = False, nbytes: int | None = None,
    ) -> None:
        self.u = u
        self._u_min = u_min
        self._prods = prods
        self.pooled = pooled
        self.tiled = tiled
        #: Bytes of ``u`` plus one row of products (fixed, so the cache's total stays exact);
        #: a caller making many entries of one shape passes it (``entry_nbytes``).
        self.nbytes = entry_nbytes(u) if nbytes is None else nbytes

    @property
    def u_min(self) -> float:
        """Smallest grid value of ``u`` (computed on first use)."""
        if self._u_min is None:
            self._u_min = float(self.u.min())
        return self._u_min

    def products(self, group: int) -> torch.Tensor:
        """Products of ``u`` over time in groups of ``group`` steps, shape ``(G, n_s)``."""
        if self._prods is None or self._prods[0] != group:
            self._prods = (group, group_products(self.row_major()[:, None, :], group)[:, 0, :])
        return self._prods[1]

    def row_major(self) -> torch.Tensor:
        """``u`` as ``(nt, ns)`` row-major (``u`` itself, or an untiled copy when ``tiled``)."""
        return native.untile_variance(self.u) if self.tiled else self.u


class VariancePool:
    """Preallocated ``(nt, ns)`` float64 buffers, handed out and taken back.

    Args:
        nt: Grid times.
        ns: Grid spatial cells.
    """

    def __init__(self, nt: int, ns: int) -> None:
        self.nt, self.ns = nt, ns
        self._free: list[torch.Tensor] = []
        self._pending: list[torch.Tensor] = []
        self.allocated = 0

    def take(self) -> torch.Tensor:
        """A buffer (contents undefined)."""
        if not self._free:
            slab = torch.empty((_SLAB, self.nt, self.ns), dtype=torch.float64)
            self._free.extend(slab.unbind(0))
            self.allocated += _SLAB
        return self._free.pop()

    def give(self, u: torch.Tensor) -> None:
        """Return a buffer; it is reused after the next :meth:`settle`."""
        self._pending.append(u)

    def settle(self) -> None:
        """Make the buffers returned so far reusable (call between public calls)."""
        if self._pending:
            self._free.extend(self._pending)
            self._pending.clear()


class LRUCache:
    """Node variances by key, least recently used evicted beyond a byte budget.

    Args:
        budget: Byte budget.
        on_evict: Called with each entry that leaves the cache (evicted or popped).
    """

    def __init__(self, budget: int, on_evict: Callable[[Entry], None] | None = None) -> None:
        self.budget = budget
        self.nbytes = 0
        self._data: OrderedDict[int, Entry] = OrderedDict()
        self._on_evict = on_evict

    def __len__(self) -> int:
        return len(self._data)

    def get(self, key: int, touch: bool = True) -> Entry | None:
        """The entry of ``key`` (marked most recently used if ``touch``), or ``None``."""
        entry = self._data.get(key)
        if entry is not None and touch:
            self._data.move_to_end(key)
        return entry

    def put(self, key: int, entry: Entry) -> None:
        """Store an entry, evicting the least recently used beyond the budget."""
        self.pop(key)
        if entry.nbytes > self.budget:
            self._left(entry)
            return
        self._data[key] = entry
        self.nbytes += entry.nbytes
        while self.nbytes > self.budget:
            _, old = self._data.popitem(last=False)
            self.nbytes -= old.nbytes
            self._left(old)

    def pop(self, key: int) -> None:
        """Drop the entry of ``key`` if present."""
        entry = self._data.pop(key, None)
        if entry is not None:
            self.nbytes -= entry.nbytes
            self._left(entry)

    def _left(self, entry: Entry) -> None:
        if self._on_evict is not None:
            self._on_evict(entry)
