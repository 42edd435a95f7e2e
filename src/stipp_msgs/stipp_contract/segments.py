"""Whether a straight leg stays in free space: the one check planner, simulator and runner share.

The vehicle drives straight between waypoints (Booth & Carpin, Sec. "Informative Planning": tree
edges are straight steps of the vehicle). A leg is valid when every point of it, and every point
within ``clearance`` of it, is free (inside the domain, off land and obstacles). The planner's
tree, ``field_sim`` (which follows the plan) and the headless runner all call
:func:`segment_is_valid` with the same spacing, so the graph never rejects a plan the planner
believed valid.

A :class:`Region` bundles a free-space predicate with the spacing its resolution calls for; the
planner's tree asks a ``Region`` for whole edges (:meth:`Region.segment`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Region", "segment_is_valid"]

#: Directions around each checked point used when a clearance is asked for.
_RING = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0.0, 2 * np.pi, 8,
                                                              endpoint=False)])


def segment_is_valid(free: Callable[[np.ndarray, np.ndarray], np.ndarray], p0: np.ndarray,
                     p1: np.ndarray, spacing: float, clearance: float = 0.0) -> bool:
    """Whether the straight segment ``p0 -> p1`` stays free, with ``clearance`` around it.

    Points are checked every ``spacing`` (both ends included), so a segment can only clip a
    blocked cell by less than that. With ``clearance > 0`` every checked point's ring of 8
    points at that distance (and at half of it) must be free too.

    Args:
        free: Vectorised ``(x, y) -> bool array``, True in free space.
        p0: Start ``(x, y)`` [map units].
        p1: End ``(x, y)`` [map units].
        spacing: Distance between checked points [map units], > 0.
        clearance: Distance the leg must keep from blocked space [map units], >= 0.

    Returns:
        True if every checked point is free.
    """
    a = np.asarray(p0, dtype=float)[:2]
    b = np.asarray(p1, dtype=float)[:2]
    n = max(2, int(np.ceil(np.hypot(*(b - a)) / float(spacing))) + 1)
    s = np.linspace(0.0, 1.0, n)
    pts = a[None, :] + s[:, None] * (b - a)[None, :]
    if clearance > 0.0:
        rings = [pts] + [pts[:, None, :] + r * _RING[None, :, :]
                         for r in (0.5 * clearance, clearance)]
        pts = np.concatenate([p.reshape(-1, 2) for p in rings])
    return bool(np.all(free(pts[:, 0], pts[:, 1])))


@dataclass(frozen=True)
class Region:
    """Free space with the resolution it is known at.

    Attributes:
        free: Vectorised ``(x, y) -> bool array``, True in free space.
        spacing: Distance between the points a leg is checked at [map units] (a quarter of
            the cell size of the data the mask comes from).
        clearance: Distance legs keep from blocked space [map units].
    """

    free: Callable[[np.ndarray, np.ndarray], np.ndarray]
    spacing: float
    clearance: float = 0.0

    def __call__(self, x: float, y: float) -> bool:
        """Whether the point is free (the ``is_valid(x, y)`` predicate of the planner)."""
        return bool(np.asarray(self.free(np.asarray([x], float), np.asarray([y], float)))[0])

    def segment(self, p0: np.ndarray, p1: np.ndarray) -> bool:
        """Whether the leg ``p0 -> p1`` is valid (:func:`segment_is_valid`)."""
        return segment_is_valid(self.free, p0, p1, self.spacing, self.clearance)

    def intersect(self, other: Region | Callable[[float, float], bool] | None) -> Region:
        """Free in both (the finer spacing, the larger clearance).

        ``other`` may be a bare ``(x, y) -> bool`` point predicate (asked point by point).
        """
        if other is None:
            return self
        if not isinstance(other, Region):
            point = other
            other = Region(np.vectorize(lambda x, y: bool(point(x, y)), otypes=[bool]),
                           self.spacing)
        a, b = self.free, other.free
        return Region(lambda x, y: np.asarray(a(x, y), bool) & np.asarray(b(x, y), bool),
                      min(self.spacing, other.spacing), max(self.clearance, other.clearance))


def grid_region(data: np.ndarray, origin: tuple[float, float], resolution: float,
                occupied_threshold: int = 65, unknown_is_free: bool = False,
                clearance: float = 0.0) -> Region:
    """Free space of an occupancy grid (the nav2 ``map`` convention).

    Args:
        data: ``(height, width)`` cell values: -1 unknown, 0 (free) ... 100 (occupied);
            row = y.
        origin: ``(x, y)`` of the grid's lower-left corner [map units].
        resolution: Cell side [map units], > 0.
        occupied_threshold: A cell with a value above it is blocked.
        unknown_is_free: Whether unknown cells (-1), and points off the grid, are free.
        clearance: Distance legs keep from blocked cells [map units].

    Returns:
        The region; legs are checked every quarter cell.
    """
    cells = np.asarray(data, dtype=np.int16)
    h, w = cells.shape
    unknown = cells < 0
    free_cells = np.where(unknown, bool(unknown_is_free), cells <= occupied_threshold)
    ox, oy, res = float(origin[0]), float(origin[1]), float(resolution)

    def free(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        with np.errstate(invalid="ignore"):
            fx, fy = (xa - ox) / res, (ya - oy) / res
            # The far edges belong to the last cells (a closed domain).
            on = (fx >= 0) & (fy >= 0) & (fx <= w + 1e-9) & (fy <= h + 1e-9)
        out = np.full(xa.shape, bool(unknown_is_free))
        if np.any(on):
            ix = np.minimum(fx[on].astype(int), w - 1)
            iy = np.minimum(fy[on].astype(int), h - 1)
            out[on] = free_cells[iy, ix]
        return out

    return Region(free, 0.25 * res, clearance)
