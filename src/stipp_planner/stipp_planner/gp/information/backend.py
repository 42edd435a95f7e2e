"""The one interface behind which the information model's variance backends sit.

Booth & Carpin, Algorithm 1 (``Information``): for a batch of (parent node, candidate
observation) pairs, the cumulative information and the predicted mean variance of each child,
and optionally the child's state for further extension. :class:`~.exact.ExactBackend`
(Kronecker rank-one updates, float64; compiled or torch kernel) and
:class:`~.love.LoveBackend` (GPyTorch LOVE, as the paper did) implement it; the model chooses
one at construction and never branches on which.
"""

from __future__ import annotations

import itertools
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.information.cache import Entry, LRUCache, VariancePool
from stipp_planner.gp.information.state import BranchState

__all__ = ["Evaluation", "VarianceBackend"]


@dataclass
class Evaluation:
    """What one batched evaluation returns.

    Attributes:
        gains: Information each candidate adds to its parent, shape ``(k,)`` [nats], ``>= 0``.
        mean_variance: Mean grid variance of each child, shape ``(k,)`` (``None`` when not
            asked for) [field units^2].
        entries: Each child's cached variance or ``None`` (not kept), when states are made.
        slots: Each child's node-store slot (``-1``: none), when states are made.
    """

    gains: np.ndarray
    mean_variance: np.ndarray | None = None
    entries: list[Entry | None] | None = None
    slots: np.ndarray | None = None


class VarianceBackend(ABC):
    """Node variances and batched gains over a query grid (one implementation per method).

    Args:
        grid: The query grid.
        s2: Outputscale (prior variance) [field units^2].
        noise: Noise variance of past and planned observations [field units^2].
        cache_bytes: Budget of the node-variance cache [bytes].
        pool: Grid buffers shared with other models of the same grid, or ``None`` for a pool
            of its own.
    """

    #: What evaluates candidates (``InformationModel.kernel``).
    name: str = ""

    def __init__(self, grid: QueryGrid, s2: float, noise: float, cache_bytes: int,
                 pool: VariancePool | None = None) -> None:
        self.grid = grid
        self.s2, self.noise = s2, noise
        self.nt, self.ns = grid.nt, grid.n_spatial
        self.pool = VariancePool(self.nt, self.ns) if pool is None else pool
        self.cache = LRUCache(cache_bytes, self._evicted)
        self._keys = itertools.count(1)
        self.root_entry: Entry | None = None
        #: Whether node variances are kept tiled (the compiled kernel's layout, see Entry).
        self.tiled = False

    # -------------------------------------------------------------- per implementation

    @abstractmethod
    def root_u(self) -> torch.Tensor:
        """Normalised grid variance given the past observations, ``(nt, ns)``, tiled if tiled."""

    @abstractmethod
    def evaluate(
        self, parents: Sequence[BranchState], cand: np.ndarray, keep: np.ndarray | None,
        make: bool,
    ) -> Evaluation:
        """Gains of ``cand[i]`` added to ``parents[i]`` (all parents created by this backend).

        Args:
            parents: Parent per candidate, length ``k``.
            cand: Candidate observations ``(k, 3)``.
            keep: Whether each child's grid variance is cached (``None``: all), when ``make``.
            make: Whether child states will be made (mean variances, entries and slots).
        """

    @abstractmethod
    def recompute(self, state: BranchState) -> torch.Tensor:
        """Grid variance of a non-root node whose cache entry is gone (exactly)."""

    @property
    @abstractmethod
    def time_rank(self) -> int:
        """Columns of the temporal basis (``nt`` for the full-rank form)."""

    # -------------------------------------------------------------- shared machinery

    def next_key(self) -> int:
        """A fresh cache key."""
        return next(self._keys)

    def node_entry(self, state: BranchState) -> Entry:
        """The cached variance of a node (recomputed if it was evicted or released)."""
        if state.parent is None:
            assert self.root_entry is not None  # noqa: S101 - set at construction
            return self.root_entry
        entry = self.cache.get(state._key)
        if entry is None:
            u = self.recompute(state)
            # The exact backend's recompute caches the entry itself (a pooled buffer): wrapping
            # its u again would hand the buffer back to the pool while it is in use.
            entry = self.cache.get(state._key)
            if entry is None or entry.u is not u:
                entry = Entry(u, tiled=self.tiled)
                self.cache.put(state._key, entry)
        return entry

    def forget(self, key: int, slot: int) -> None:
        """Free what a garbage-collected state held (its cache entry, its store slot)."""
        self.cache.pop(key)
        self.free_slot(slot)

    def free_slot(self, slot: int) -> None:  # noqa: B027 - a no-op unless there is a store
        """Give back a node-store slot (backends without a store keep none)."""

    def settle(self) -> None:
        """End of a public call: buffers evicted during it become reusable."""
        self.pool.settle()

    def _evicted(self, entry: Entry) -> None:
        if entry.pooled:
            self.pool.give(entry.u)
