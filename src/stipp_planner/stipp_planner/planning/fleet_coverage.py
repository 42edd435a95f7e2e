"""Coverage baselines for a fleet: one closed pattern split among N vehicles by phase.

Booth & Carpin, Sec. "Experimental setting" (the coverage baselines with an observation and a
path-length budget), extended to N vehicles. The rule: every vehicle follows the *same* closed
pattern (circle, lemniscate or lawnmower tour scaled to the domain) with the single vehicle's
budgets (the same speed, sampling interval, observations and path length per vehicle), and
vehicle ``i`` starts ``i / N`` of one tour further along the pattern. The N vehicles thus sit
on N equally spaced points of the tour and sweep the N arcs between them at the same time.
On a circle the vehicles stay ``2 r sin(pi / N)`` apart; the lemniscate and the lawnmower tour
cross or retrace themselves, so two vehicles can meet there (e.g. with N = 4 on the lemniscate,
vehicles 1 and 3 start together at its crossing).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.coverage import (
    budgeted_waypoints,
    circle_pattern,
    lawnmower_pattern,
    lemniscate_pattern,
)
from stipp_planner.planning.planners import CoveragePlanner

if TYPE_CHECKING:
    from stipp_planner.planning.config import PlannerConfig

__all__ = ["fleet_coverage_planners", "rotate_pattern"]

_PATTERNS = {"circle": circle_pattern, "lemniscate": lemniscate_pattern,
             "lawnmower": lawnmower_pattern}


def rotate_pattern(pattern: np.ndarray, fraction: float) -> np.ndarray:
    """The closed polyline started ``fraction`` of its length further along.

    Args:
        pattern: Closed polyline, shape ``(k, 2)``, last vertex equal to the first.
        fraction: Part of the tour to skip, in ``[0, 1)``.

    Returns:
        The same closed tour from the new start, shape ``(k', 2)`` (closed).

    Raises:
        InvalidInputError: If ``fraction`` is outside ``[0, 1)``.
    """
    if not 0.0 <= fraction < 1.0:
        raise InvalidInputError(f"rotate_pattern: expected fraction in [0, 1), got {fraction}")
    p = np.asarray(pattern, dtype=float)
    if fraction == 0.0:
        return p.copy()
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    a = fraction * cum[-1]
    k = int(np.searchsorted(cum, a, side="right"))  # first vertex after the new start
    start = np.array([np.interp(a, cum, p[:, 0]), np.interp(a, cum, p[:, 1])])
    body = np.vstack([p[k:-1], p[:k]])
    return np.vstack([start, body, start])


def fleet_coverage_planners(
    pattern: str, bounds: tuple[float, float, float, float], config: PlannerConfig, n: int,
    *, t0: float = 0.0,
) -> list[CoveragePlanner]:
    """One coverage planner per vehicle, the pattern split by phase (module docstring).

    Args:
        pattern: ``"circle"``, ``"lemniscate"`` or ``"lawnmower"``.
        bounds: Domain ``(xmin, xmax, ymin, ymax)`` [map units].
        config: The single vehicle's budgets (``coverage_observations``,
            ``coverage_path_length``), speed and sampling interval.
        n: Number of vehicles (``>= 1``).
        t0: Start time [time units].

    Returns:
        ``n`` planners; planner ``i``'s first waypoint is vehicle ``i``'s start.

    Raises:
        InvalidInputError: On an unknown pattern, ``n < 1`` or an infeasible budget.
    """
    if pattern not in _PATTERNS:
        raise InvalidInputError(
            f"fleet coverage: expected pattern in {list(_PATTERNS)}, received {pattern!r}")
    if n < 1:
        raise InvalidInputError(f"fleet coverage: expected n >= 1 vehicles, received {n}")
    poly = _PATTERNS[pattern](bounds)
    out = []
    for i in range(n):
        wp = budgeted_waypoints(
            rotate_pattern(poly, i / n), config.coverage_observations,
            config.coverage_path_length, t0=t0, sampling_interval=config.sampling_interval,
            max_step=config.step_length)
        out.append(CoveragePlanner(pattern, wp))
    return out
