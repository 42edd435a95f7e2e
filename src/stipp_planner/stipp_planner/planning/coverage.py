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

Land (a user's raster with islands or a coast): a pattern whose driven legs would cross land is
*routed*, not clipped (:func:`route_around_land`): every stretch of the pattern over land (or
closer to it than the clearance) is replaced by the shortest detour through water on a raster,
shortened by line of sight, and the vehicle then follows the routed polyline itself
(:func:`polyline_waypoints`: the observations at equal arc length, the polyline's vertices in
between as timed pass-through waypoints), so the driven length is the budget exactly and no
leg leaves the water. Patterns that stay on water are unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
    "legs_are_safe",
    "lemniscate_pattern",
    "polyline_length",
    "polyline_waypoints",
    "route_around_land",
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
    is_safe: Callable[[float, float], bool] | None = None,
    resolution: float | None = None,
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
        is_safe: Optional ``(x, y) -> bool`` water predicate; if a leg of the plain pattern
            fails it, the pattern is routed around land (:func:`route_around_land`) and
            followed along its polyline (:func:`polyline_waypoints`).
        resolution: Routing raster spacing [map units] (default: 1/100 of the shorter side).

    Returns:
        Waypoints ``(x, y, t)``: shape ``(n_observations, 3)``, or, when routed, the
        observations with pass-through vertices between them.

    Raises:
        InvalidInputError: If the pattern name is unknown, a budget invalid or the pattern
            cannot be routed through water.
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
    wp = budgeted_waypoints(
        poly, n_observations, path_length, t0=t0, sampling_interval=sampling_interval,
        max_step=max_step,
    )
    if is_safe is None:
        return wp
    b = _check_bounds(bounds)
    res = resolution or 0.01 * min(b[1] - b[0], b[3] - b[2])
    if legs_are_safe(wp, is_safe, 0.25 * res):
        return wp
    routed = route_around_land(poly, is_safe, b, res)
    return polyline_waypoints(routed, n_observations, path_length, t0=t0,
                              sampling_interval=sampling_interval, max_step=max_step)


def _segment_ok(a: np.ndarray, b: np.ndarray, is_safe: Callable[[float, float], bool],
                step: float) -> bool:
    n = max(2, int(math.ceil(float(np.hypot(*(b - a))) / step)) + 1)
    return all(is_safe(float(p[0]), float(p[1]))
               for p in a[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None, :])


def legs_are_safe(waypoints: ArrayLike, is_safe: Callable[[float, float], bool],
                  step: float) -> bool:
    """Whether every straight leg between consecutive waypoints passes ``is_safe``.

    Points are checked every ``step`` [map units] along each leg.
    """
    wp = np.asarray(waypoints, dtype=float)[:, :2]
    return all(_segment_ok(wp[i], wp[i + 1], is_safe, step) for i in range(wp.shape[0] - 1))


def route_around_land(
    pattern: ArrayLike,
    is_safe: Callable[[float, float], bool],
    bounds: ArrayLike,
    resolution: float,
) -> np.ndarray:
    """A closed pattern with every stretch over unsafe points replaced by a water detour.

    The pattern is resampled every ``resolution``; each maximal run of unsafe points between
    two safe ones is replaced by the shortest 8-connected path between them through the safe
    nodes of a ``resolution`` raster over ``bounds`` (Dijkstra), then shortened by keeping only
    the vertices needed for line of sight (every segment checked every ``resolution / 4``).
    The routed polyline starts at the first safe point of the pattern.

    Args:
        pattern: Closed polyline ``(k, 2)`` (first vertex equal to the last).
        is_safe: ``(x, y) -> bool``, True on water clear of land.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        resolution: Raster and resampling spacing [map units], ``> 0``.

    Returns:
        Closed polyline ``(m, 2)`` whose every segment passes ``is_safe``.

    Raises:
        InvalidInputError: If no point of the pattern is safe, or a stretch cannot be routed
            (the safe water is split, e.g. the pattern circles an enclosed lagoon).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    xmin, xmax, ymin, ymax = _check_bounds(bounds)
    if not resolution > 0:
        raise InvalidInputError(f"resolution must be > 0, got {resolution}")
    p = np.asarray(pattern, dtype=float)
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(8, int(math.ceil(cum[-1] / resolution)))
    dense = _point_at(p, cum, np.linspace(0.0, cum[-1], n, endpoint=False))
    ok = np.array([is_safe(float(x), float(y)) for x, y in dense])
    if ok.all():
        return p.copy()
    if not ok.any():
        raise InvalidInputError("every point of the coverage pattern is on land or within the "
                                "clearance of it; use another pattern or a larger domain")
    first = int(np.argmax(ok))
    dense, ok = np.roll(dense, -first, axis=0), np.roll(ok, -first)
    dense, ok = np.vstack([dense, dense[:1]]), np.concatenate([ok, [True]])
    xs = np.linspace(xmin, xmax, max(2, int(math.ceil((xmax - xmin) / resolution)) + 1))
    ys = np.linspace(ymin, ymax, max(2, int(math.ceil((ymax - ymin) / resolution)) + 1))
    safe = np.array([[is_safe(float(x), float(y)) for x in xs] for y in ys])
    idx = -np.ones(safe.shape, dtype=int)
    idx[safe] = np.arange(int(safe.sum()))
    gx, gy = np.meshgrid(xs, ys)
    nodes = np.column_stack([gx[safe], gy[safe]])
    rows, cols, costs = [], [], []
    iy, ix = np.nonzero(safe)
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        jy, jx = iy + dy, ix + dx
        inside = (jy < safe.shape[0]) & (jx >= 0) & (jx < safe.shape[1])
        a, b = idx[iy[inside], ix[inside]], idx[jy[inside], jx[inside]]
        m = b >= 0
        rows.append(a[m])
        cols.append(b[m])
        costs.append(np.full(int(m.sum()), math.hypot(dx * (xs[1] - xs[0]),
                                                      dy * (ys[1] - ys[0]))))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(costs)
    graph = coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                       shape=(nodes.shape[0],) * 2).tocsr()

    def nearest_node(q: np.ndarray) -> int:
        return int(np.argmin(np.hypot(*(nodes - q).T)))

    out: list[np.ndarray] = [dense[0]]
    i = 1
    while i < dense.shape[0]:
        if ok[i]:
            out.append(dense[i])
            i += 1
            continue
        j = i
        while not ok[j]:
            j += 1
        a, b = dense[i - 1], dense[j]
        na, nb = nearest_node(a), nearest_node(b)
        dist, pred = dijkstra(graph, indices=na, return_predecessors=True)
        if not math.isfinite(dist[nb]):
            raise InvalidInputError(
                f"the coverage pattern crosses land between ({a[0]:.1f}, {a[1]:.1f}) and "
                f"({b[0]:.1f}, {b[1]:.1f}) and no water route joins them; use another pattern")
        chain = [nb]
        while chain[-1] != na:
            chain.append(int(pred[chain[-1]]))
        detour = [a, *nodes[chain[::-1]], b]
        out += _line_of_sight(detour, is_safe, 0.25 * resolution)[1:]
        i = j + 1
    route = np.asarray(out)
    route[-1] = route[0]
    return route


def _line_of_sight(points: list[np.ndarray], is_safe: Callable[[float, float], bool],
                   step: float) -> list[np.ndarray]:
    """Greedy shortcut: from each kept vertex jump to the farthest one in safe line of sight."""
    kept, k = [points[0]], 0
    while k < len(points) - 1:
        far = k + 1
        for m in range(len(points) - 1, k + 1, -1):
            if _segment_ok(points[k], points[m], is_safe, step):
                far = m
                break
        kept.append(points[far])
        k = far
    return kept


def polyline_waypoints(
    pattern: ArrayLike,
    n_observations: int,
    path_length: float,
    *,
    t0: float = 0.0,
    sampling_interval: float = 5.0,
    max_step: float | None = None,
) -> np.ndarray:
    """Timed waypoints that drive along a closed polyline itself, observing at equal arc length.

    Observation ``i`` is at arc length ``i * d`` with ``d = path_length / (n_observations - 1)``
    and time ``t0 + i * sampling_interval``; the polyline's vertices between two observations
    are pass-through waypoints timed by arc length at the constant speed
    ``d / sampling_interval``, so the driven path is the polyline and its length the budget.

    Args:
        pattern: Closed polyline ``(k, 2)``.
        n_observations: Observations including the start (``>= 2``).
        path_length: Driven length [map units] (``> 0``).
        t0: Time of the first observation [time units].
        sampling_interval: Time between observations [time units].
        max_step: Longest arc between observations allowed (speed x interval) [map units].

    Returns:
        Waypoints ``(x, y, t)``, shape ``(m, 3)``; the first is the start.

    Raises:
        InvalidInputError: If a budget is invalid or ``d`` exceeds ``max_step``.
    """
    p = np.asarray(pattern, dtype=float)
    if n_observations < 2:
        raise InvalidInputError(f"n_observations must be >= 2, got {n_observations}")
    if not (math.isfinite(path_length) and path_length > 0):
        raise InvalidInputError(f"path_length must be finite and > 0, got {path_length}")
    d = path_length / (n_observations - 1)
    if max_step is not None and d > max_step * (1.0 + 1e-9):
        raise InvalidInputError(
            f"coverage budget needs {d:.1f} map units per sampling interval but the vehicle "
            f"covers at most {max_step:.1f}; lower path_length or raise n_observations")
    seg = np.hypot(*np.diff(p, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    obs = d * np.arange(n_observations)
    tours = int(math.ceil(path_length / total)) + 1
    verts = (cum[None, 1:] + total * np.arange(tours)[:, None]).ravel()
    arcs = np.union1d(obs, verts[verts < path_length - 1e-9 * path_length])
    # Drop vertices that coincide with an observation (within floating-point noise).
    keep = np.ones(arcs.size, dtype=bool)
    for a in obs:
        near = np.abs(arcs - a) < 1e-9 * max(1.0, path_length)
        keep &= ~near
    arcs = np.sort(np.concatenate([obs, arcs[keep]]))
    xy = _point_at(p, cum, arcs)
    t = t0 + arcs / d * sampling_interval
    return np.column_stack([xy, t])
