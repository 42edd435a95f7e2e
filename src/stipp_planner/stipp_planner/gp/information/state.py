"""Tree-node GP states of the information model (what a planning-tree node carries).

Booth & Carpin, Algorithm 1: a node's information is cumulative along its branch, so a node
carries its branch (parent link and planned point), its gain and its predicted mean variance;
the backend keeps the rest (grid variance in a cache, the branch's ``L^{-1}`` rows in a node
store) under the state's key and store slot.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

__all__ = ["BranchState"]


class _Home(Protocol):
    def forget(self, key: int, slot: int) -> None: ...


class BranchState:
    """One tree node's GP state: past observations plus the planned ones on its branch.

    Created by :class:`~stipp_planner.gp.information.InformationModel` (``root()``,
    ``extend()``, ``extend_batch()``); treat as read-only.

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
        "__weakref__", "_home", "_key", "_owner", "_slot", "depth", "gain", "mean_variance",
        "parent", "point",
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
        slot: int = -1,
        home: Any = None,
    ) -> None:
        self.depth = depth
        self.point = point
        self.gain = gain
        self.mean_variance = mean_variance
        self.parent = parent
        self._key = key
        self._owner = owner
        self._slot = slot
        self._home: _Home | None = home

    def __del__(self) -> None:
        # The backend's cached variance and store rows of this node are freed with it (its
        # descendants hold it alive, so no living node loses its branch).
        home = self._home
        if home is not None:
            self._home = None
            try:
                home.forget(self._key, self._slot)
            except Exception:  # noqa: BLE001, S110 - interpreter shutdown: nothing to free into
                pass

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
