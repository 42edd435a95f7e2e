"""Start positions of a fleet: distinct starts spread on a circle around the domain centre.

Used by ``field_sim`` (parameter ``robots``) and by the headless fleet survey
(:mod:`stipp_planner.simulation.fleet`), so a graph survey of N vehicles starts them where the
headless one does. Multi-robot extension of Booth & Carpin (Sec. "Conclusions").
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from stipp_contract.errors import InvalidInputError

__all__ = ["circle_starts"]


def circle_starts(
    bounds: ArrayLike, n: int, *, radius_fraction: float = 0.25, angle0: float = 0.0
) -> np.ndarray:
    """Distinct start positions spread evenly on a circle around the domain centre.

    Vehicle ``i`` starts at angle ``angle0 + 2 pi i / n`` (counter-clockwise from east) on the
    circle of radius ``radius_fraction`` times the shorter domain side.

    Args:
        bounds: Domain ``(xmin, xmax, ymin, ymax)`` [map units].
        n: Number of vehicles (``>= 1``).
        radius_fraction: Circle radius over the shorter side, in ``(0, 0.5)``.
        angle0: Angle of vehicle 0 [rad].

    Returns:
        Starts ``(x, y)``, shape ``(n, 2)``.

    Raises:
        InvalidInputError: If ``n < 1`` or the fraction is outside ``(0, 0.5)``.
    """
    b = np.asarray(bounds, dtype=float)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidInputError(f"circle_starts: expected n >= 1 vehicles, received {n!r}")
    if not 0.0 < radius_fraction < 0.5:
        raise InvalidInputError(
            f"circle_starts: expected radius_fraction in (0, 0.5), received {radius_fraction}")
    r = radius_fraction * min(b[1] - b[0], b[3] - b[2])
    a = angle0 + 2.0 * math.pi * np.arange(n) / n
    cx, cy = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
