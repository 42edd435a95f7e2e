"""The planner's land clearance: positions a buffer away from land, as a point predicate.

Booth & Carpin, Sec. IV-C ("Ocean particulate mapping scenario"): the Wave Glider surveys
water only. The tree planner (:mod:`~stipp_planner.planning.iig_tree`) checks each new edge at
points 1/16 of a full step apart, while a vehicle rejects any leg that crosses a land cell;
:class:`SafeWater` keeps the checked points ``buffer`` clear of land so the whole leg stays on
water. It needs only a field's ``bounds`` and ``is_valid`` (a simulated world, a user's raster
or any land mask with that interface), so it runs on the robot side.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["SafeWater", "has_land", "water_predicate"]


class SafeWater:
    """Positions at least ``buffer`` away from land: a point predicate that keeps legs dry.

    The tree planner checks a new edge at points 1/16 of a full step apart (``iig_tree``),
    while the vehicle rejects any leg that crosses a masked cell. With ``buffer = step / 4``
    (as the suites use) every point of an edge is within ``step / 32`` of a checked point, so
    if those are farther than ``buffer`` from land the whole leg is on water whatever the
    raster's resolution (the buffer is larger than that needs; the suites' results were
    measured with it). Distances come from a Euclidean distance transform of the land mask
    sampled on a raster of ``resolution`` [map units].

    Args:
        field_: The field (its ``is_valid`` gives the mask).
        buffer: Clearance from land [map units].
        resolution: Raster spacing [map units]; its half-diagonal is added to the buffer.
    """

    def __init__(self, field_: Any, buffer: float, resolution: float) -> None:
        from scipy.ndimage import distance_transform_edt

        xmin, xmax, ymin, ymax = (float(b) for b in field_.bounds)
        nx = max(2, int(math.ceil((xmax - xmin) / resolution)) + 1)
        ny = max(2, int(math.ceil((ymax - ymin) / resolution)) + 1)
        self.xs = np.linspace(xmin, xmax, nx)
        self.ys = np.linspace(ymin, ymax, ny)
        gx, gy = np.meshgrid(self.xs, self.ys)
        water = np.asarray(field_.is_valid(gx, gy), dtype=bool)
        dx, dy = self.xs[1] - self.xs[0], self.ys[1] - self.ys[0]
        dist = distance_transform_edt(water, sampling=(dy, dx))
        self.safe = water & (dist > buffer + 0.5 * math.hypot(dx, dy))
        self.buffer = float(buffer)

    def __call__(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` is inside the domain and clear of land."""
        if not (self.xs[0] <= x <= self.xs[-1] and self.ys[0] <= y <= self.ys[-1]):
            return False
        i = int(round((y - self.ys[0]) / (self.ys[1] - self.ys[0])))
        j = int(round((x - self.xs[0]) / (self.xs[1] - self.xs[0])))
        return bool(self.safe[i, j])


def has_land(field_: Any) -> bool:
    """Whether ``field_`` has land (an invalid point on a 64 x 64 lattice of its domain)."""
    gx, gy = np.meshgrid(np.linspace(*field_.bounds[:2], 64), np.linspace(*field_.bounds[2:], 64))
    return not bool(np.all(field_.is_valid(gx, gy)))


def water_predicate(field_: Any, step_length: float) -> SafeWater | None:
    """The planners' water predicate: a quarter step clear of land; None without land.

    Args:
        field_: The field (``bounds``, ``is_valid`` and, for rasters, ``cell_size``).
        step_length: The vehicle's step, one sampling interval at full speed [map units].

    Returns:
        :class:`SafeWater` with ``buffer = step_length / 4`` on a raster of 1/20 of a cell,
        or ``None`` if the field has no land.
    """
    if not has_land(field_):
        return None
    return SafeWater(field_, buffer=0.25 * step_length,
                     resolution=0.05 * float(getattr(field_, "cell_size", step_length)))
