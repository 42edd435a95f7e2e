"""Coverage survey patterns with a path-length and observation budget.

Booth & Carpin, Sec. "Experimental setting" and Fig. 2: the coverage baselines get a path
budget and an observation budget equal to the median of the informed planners' (paper: 21
observations over 1,610 map units), collected along a circle in the synthetic environment and
a lemniscate in the ocean experiment; a lawnmower (boustrophedon) is added as the textbook
survey. A pattern is a closed polyline traversed periodically, so a budget longer than one tour
revisits it ("a full tour of the environment with revisitation").

The vehicle drives straight between consecutive waypoints, so :func:`budgeted_waypoints` places
the observations at equal arc-length spacing along the pattern and solves for the spacing at
which the *driven* polyline through them has exactly the budgeted length.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from stipp_planner.errors import InvalidInputError

__all__ = [
    "COVERAGE_PATTERNS",
    "budgeted_waypoints",
    "circle_pattern",
    "coverage_waypoints",
    "lawnmower_pattern",
    "lemniscate_pattern",
    "polyline_length",
]

#: Names of the coverage patterns :func:`coverage_waypoints` knows.
COVERAGE_PATTERNS: tuple[str, ...] = ("circle", "lemniscate", "lawnmower")


def _check_bounds(bounds: ArrayLike) -> tuple[float, float, float, float]:
    b = np.asarray(bounds, dtype=float)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or b[1] <= b[0] or b[3] <= b[2]:
        raise InvalidInputError(
            f"bounds must be finite (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, "
            f"got {np.asarray(bounds).tolist()}"
        )
    return float(b[0]), float(b[1]), float(b[2]), float(b[3])


def polyline_length(points: ArrayLike) -> float:
    """Length of the polyline through ``points`` (shape ``(k, >=2)``; x, y used) [map units]."""
    p = np.asarray(points, dtype=float)[:, :2]
    if p.shape[0] < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def circle_pattern(
    bounds: ArrayLike, radius_fraction: float = 0.35, resolution: int = 720
) -> np.ndarray:
    """Closed circle centred in the domain, counter-clockwise from its east point.

    Args:
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        radius_fraction: Radius as a fraction of the shorter domain side, in ``(0, 0.5]``.
        resolution: Polyline vertices per tour.

    Returns:
        Closed polyline, shape ``(resolution + 1, 2)`` (last vertex equals the first).

    Raises:
        InvalidInputError: If the bounds or the fraction are invalid.
    """
    xmin, xmax, ymin, ymax = _check_bounds(bounds)
    if not 0.0 < radius_fraction <= 0.5:
        raise InvalidInputError(f"radius_fraction must be in (0, 0.5], got {radius_fraction}")
    r = radius_fraction * min(xmax - xmin, ymax - ymin)
    s = np.linspace(0.0, 2.0 * math.pi, resolution + 1)
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    pts = np.column_stack([cx + r * np.cos(s), cy + r * np.sin(s)])
    pts[-1] = pts[0]
    return pts


def lemniscate_pattern(
    bounds: ArrayLike, extent_fraction: float = 0.4, resolution: int = 720
) -> np.ndarray:
    r"""Closed lemniscate of Bernoulli centred in the domain, stretched to fill it.

    :math:`x = c_x + h_x \cos s / (1 + \sin^2 s)`,
    :math:`y = c_y + 2\sqrt{2}\, h_y \sin s \cos s / (1 + \sin^2 s)`, so the figure-eight
    spans :math:`\pm h_x, \pm h_y` with :math:`h = ` ``extent_fraction`` times the side.

    Args:
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        extent_fraction: Half-extent as a fraction of each side, in ``(0, 0.5]``.
        resolution: Polyline vertices per tour.

    Returns:
        Closed polyline, shape ``(resolution + 1, 2)``.

    Raises:
        InvalidInputError: If the bounds or the fraction are invalid.
    """
    xmin, xmax, ymin, ymax = _check_bounds(bounds)
    if not 0.0 < extent_fraction <= 0.5:
        raise InvalidInputError(f"extent_fraction must be in (0, 0.5], got {extent_fraction}")
    hx, hy = extent_fraction * (xmax - xmin), extent_fraction * (ymax - ymin)
    s = np.linspace(0.0, 2.0 * math.pi, resolution + 1)
    den = 1.0 + np.sin(s) ** 2
    pts = np.column_stack([
        0.5 * (xmin + xmax) + hx * np.cos(s) / den,
        0.5 * (ymin + ymax) + 2.0 * math.sqrt(2.0) * hy * np.sin(s) * np.cos(s) / den,
    ])
    pts[-1] = pts[0]
    return pts


def lawnmower_pattern(
    bounds: ArrayLike, lanes: int = 4, margin_fraction: float = 0.1
) -> np.ndarray:
    """Boustrophedon along x with ``lanes`` lanes, closed by driving it back in reverse.

    Args:
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        lanes: Number of parallel lanes (``>= 2``).
        margin_fraction: Distance kept from the domain edge, as a fraction of each side, in
            ``[0, 0.5)``.

    Returns:
        Closed polyline, shape ``(4 * lanes - 1, 2)``.

    Raises:
        InvalidInputError: If the bounds, ``lanes`` or the margin are invalid.
    """
    xmin, xmax, ymin, ymax = _check_bounds(bounds)
    if lanes < 2:
        raise InvalidInputError(f"lanes must be >= 2, got {lanes}")
    if not 0.0 <= margin_fraction < 0.5:
        raise InvalidInputError(f"margin_fraction must be in [0, 0.5), got {margin_fraction}")
    mx, my = margin_fraction * (xmax - xmin), margin_fraction * (ymax - ymin)
    ys = np.linspace(ymin + my, ymax - my, lanes)
    forward = []
    for k, y in enumerate(ys):
        xs = (xmin + mx, xmax - mx) if k % 2 == 0 else (xmax - mx, xmin + mx)
        forward += [(xs[0], y), (xs[1], y)]
    pts = np.asarray(forward + forward[-2::-1], dtype=float)
    return pts


def _point_at(pattern: np.ndarray, cumulative: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``arc`` along the periodic closed polyline."""
    total = cumulative[-1]
    a = np.mod(arc, total)
    x = np.interp(a, cumulative, pattern[:, 0])
    y = np.interp(a, cumulative, pattern[:, 1])
    return np.column_stack([x, y])


def budgeted_waypoints(
    pattern: ArrayLike,
    n_observations: int,
    path_length: float,
    *,
    t0: float = 0.0,
    sampling_interval: float = 5.0,
    max_step: float | None = None,
) -> np.ndarray:
    """Observation waypoints along a closed pattern with an exact driven length.

    The ``n_observations`` points sit at equal arc-length spacing ``d`` along the periodic
    pattern, starting at its first vertex; ``d`` is solved for so that the straight-line
    polyline through them is ``path_length`` long. Waypoint ``i`` is timed at
    ``t0 + i * sampling_interval``.

    Args:
        pattern: Closed polyline, shape ``(k, 2)``, first vertex equal to the last.
        n_observations: Observations including the start (``>= 2``).
        path_length: Driven length budget [map units] (``> 0``).
        t0: Time of the first observation [time units].
        sampling_interval: Time between observations [time units] (``> 0``).
        max_step: If given, the longest allowed distance between consecutive waypoints
            (vehicle speed times sampling interval) [map units].

    Returns:
        Waypoints ``(x, y, t)``, shape ``(n_observations, 3)``.

    Raises:
        InvalidInputError: If the pattern is not a closed polyline of positive length, a
            budget is not positive, the budget cannot be met, or a step exceeds ``max_step``.
    """
    p = np.asarray(pattern, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3 or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"pattern must be a finite (k >= 3, 2) polyline, got {p.shape}")
    if np.hypot(*(p[-1] - p[0])) > 1e-9 * max(1.0, float(np.abs(p).max())):
        raise InvalidInputError("pattern must be closed (last vertex equal to the first)")
    if n_observations < 2:
        raise InvalidInputError(f"n_observations must be >= 2, got {n_observations}")
    if not path_length > 0 or not math.isfinite(path_length):
        raise InvalidInputError(f"path_length must be finite and > 0, got {path_length}")
    if not sampling_interval > 0:
        raise InvalidInputError(f"sampling_interval must be > 0, got {sampling_interval}")
    seg = np.hypot(*np.diff(p, axis=0).T)
    cumulative = np.concatenate([[0.0], np.cumsum(seg)])
    if cumulative[-1] <= 0:
        raise InvalidInputError("pattern has zero length")
    steps = np.arange(n_observations, dtype=float)

    def excess(spacing: float) -> float:
        return polyline_length(_point_at(p, cumulative, spacing * steps)) - path_length

    # Chords never exceed arcs, so the spacing is at least the plain budget per step.
    lo = path_length / (n_observations - 1)
    hi = lo
    for _ in range(60):
        if excess(hi) >= 0.0:
            break
        hi *= 1.05
    else:
        raise InvalidInputError(
            f"a path of length {path_length} with {n_observations} observations cannot be laid "
            "along this pattern (its chords are too short); use a larger pattern"
        )
    spacing = lo if excess(lo) >= 0.0 else brentq(excess, lo, hi, xtol=1e-12, rtol=1e-14)
    xy = _point_at(p, cumulative, spacing * steps)
    if max_step is not None:
        longest = float(np.max(np.hypot(*np.diff(xy, axis=0).T)))
        if longest > max_step * (1.0 + 1e-9):
            raise InvalidInputError(
                f"coverage budget needs steps of {longest:.1f} map units but the vehicle covers "
                f"at most {max_step:.1f} per sampling interval; lower path_length or raise "
                "n_observations"
            )
    t = t0 + sampling_interval * steps
    return np.column_stack([xy, t])


def coverage_waypoints(
    pattern: str,
    bounds: ArrayLike,
    n_observations: int,
    path_length: float,
    *,
    t0: float = 0.0,
    sampling_interval: float = 5.0,
    max_step: float | None = None,
) -> np.ndarray:
    """Waypoints of a named coverage pattern scaled to the domain, within the budgets.

    Args:
        pattern: One of :data:`COVERAGE_PATTERNS`.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        n_observations: Observation budget (paper: 21).
        path_length: Path-length budget [map units] (paper: 1,610).
        t0: Start time [time units].
        sampling_interval: Time between observations [time units].
        max_step: Longest allowed step [map units], see :func:`budgeted_waypoints`.

    Returns:
        Waypoints ``(x, y, t)``, shape ``(n_observations, 3)``.

    Raises:
        InvalidInputError: If the pattern name is unknown or a budget invalid.
    """
    if pattern == "circle":
        poly = circle_pattern(bounds)
    elif pattern == "lemniscate":
        poly = lemniscate_pattern(bounds)
    elif pattern == "lawnmower":
        poly = lawnmower_pattern(bounds)
    else:
        raise InvalidInputError(
            f"coverage pattern must be one of {list(COVERAGE_PATTERNS)}, got {pattern!r}"
        )
    return budgeted_waypoints(
        poly, n_observations, path_length, t0=t0, sampling_interval=sampling_interval,
        max_step=max_step,
    )
