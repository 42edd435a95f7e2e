r"""IIG-ST: an incrementally grown information-gathering tree in space-time.

Booth & Carpin, Sec. "Informative Planning", "Information Functions" (Algorithm 1) and
"Convergence criterion"; built on RIG-tree (Hollinger & Sukhatme 2014) and IIG (Jadidi et
al. 2019). Each node is a planned observation ``(x, y, t)`` with the distance travelled from
the root, the information of its branch (cumulative information gain of the planned
observations along the branch with respect to the current map, Algorithm 1) and the
:class:`~stipp_planner.gp.information.BranchState` needed to extend it.

Time is anisotropic (Sec. "Problem Formulation", assumption 2): the vehicle samples once per
sampling interval, so every edge advances time by exactly one interval and time only moves
forward; ``Steer`` limits an edge to ``max_speed * sampling_interval`` in space (paper: 100 map
units per 5 time units) and to the distance budget left. Space is sampled uniformly (or from a
finite candidate set) and a node's time is its parent's plus one interval.

One iteration of the loop (RIG-tree):

1. sample ``x_samp``; find the nearest open node in space; ``x_feas = Steer(nearest, x_samp)``;
2. every open node within ``near_radius`` of ``x_feas`` (nearest first, at most ``max_near``)
   gets a child ``Steer(near, x_feas)`` one interval later, with information from the model
   (Algorithm 1, batched per parent);
3. branch and bound: a node whose information plus an upper bound on what the time left can
   still add cannot beat the best node is pruned. By submodularity a future observation gains
   at most what it gains with respect to the root map, so the bound adds, per remaining
   sampling instant, the largest single-observation gain at the root at that instant
   (evaluated on the candidate set, or on a lattice with a safety factor for continuous
   sampling);
4. nodes at the horizon or out of distance budget are closed (kept, never extended).

Growth stops by the rules of :mod:`~stipp_planner.planning.stopping`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.stopping import RICRule, StoppingCriteria, TreeProgress

__all__ = [
    "BranchStateLike",
    "InformationModelLike",
    "PlanningTree",
    "TreeSettings",
    "grow_tree",
    "steer",
]

#: Factor on the lattice-evaluated bound when space is sampled continuously: the lattice can
#: miss the true maximum between its points, so the bound is widened to stay conservative.
CONTINUOUS_BOUND_SLACK = 1.25
_TIME_EPS = 1e-9


class BranchStateLike(Protocol):
    """What the tree needs of a branch state (see ``stipp_planner.gp.information``)."""

    gain: float
    mean_variance: float


class InformationModelLike(Protocol):
    """What the tree needs of an information model (see ``stipp_planner.gp.information``)."""

    def root(self) -> Any:
        """State of the current map, no planned observations (gain 0)."""

    def extend(self, parent: Any, candidates: np.ndarray) -> list[Any]:
        """Child states: ``parent`` plus one planned observation each, ``candidates (k, 3)``."""

    def gains(self, parent: Any, candidates: np.ndarray) -> np.ndarray:
        """Cumulative gain of each child of ``parent`` at ``candidates (k, 3)``, shape (k,)."""

    def release(self, state: Any) -> None:
        """Free the memory held by ``state``."""


@dataclass(frozen=True)
class TreeSettings:
    """Parameters of one tree growth (derived from :class:`PlannerConfig`).

    Attributes:
        step_length: Longest edge in space [map units].
        sampling_interval: Time spanned by every edge [time units].
        near_radius: Near-neighbour radius in space [map units].
        max_near: Most near nodes extended per iteration.
        min_child_separation: Smallest distance between two children of a node [map units].
        pruning: Branch-and-bound pruning on or off.
        bound_lattice: Lattice points per axis for the pruning bound.
        max_iterations: Iteration cap.
        max_wall_time: Wall-time cap [s].
        variance_threshold: Mean-variance stopping threshold or ``None``.
        ric_threshold: RIC stopping threshold or ``None``.
        ric_window: RIC averaging window.
        min_plan_depth: Depth a branch must reach before the variance and RIC rules may stop
            the growth (the planner sets the replanning interval's number of samples).
    """

    step_length: float = 100.0
    sampling_interval: float = 5.0
    near_radius: float = 100.0
    max_near: int = 4
    min_child_separation: float = 5.0
    pruning: bool = True
    bound_lattice: int = 7
    max_iterations: int = 120
    max_wall_time: float = 2.0
    variance_threshold: float | None = 0.15
    ric_threshold: float | None = None
    ric_window: int = 30
    min_plan_depth: int = 0

    @classmethod
    def from_config(cls, config: PlannerConfig) -> TreeSettings:
        """Settings of the tree described by a planner configuration."""
        return cls(
            step_length=config.step_length,
            sampling_interval=config.sampling_interval,
            near_radius=config.near_radius,
            max_near=config.max_near,
            min_child_separation=config.min_child_separation,
            pruning=config.pruning,
            bound_lattice=config.bound_lattice,
            max_iterations=config.max_iterations,
            max_wall_time=config.max_wall_time,
            variance_threshold=(
                config.variance_threshold if "variance_threshold" in config.stop_rules else None
            ),
            ric_threshold=config.ric_threshold if "ric" in config.stop_rules else None,
            ric_window=config.ric_window,
        )


def steer(origin: ArrayLike, target: ArrayLike, max_step: float) -> np.ndarray:
    """Move from ``origin`` towards ``target`` by at most ``max_step`` (RIG's ``Steer``).

    Args:
        origin: Start ``(x, y)`` [map units].
        target: Goal ``(x, y)`` [map units].
        max_step: Longest allowed move [map units] (``>= 0``).

    Returns:
        The reached ``(x, y)``, shape ``(2,)``: ``target`` if within reach, else the point at
        distance ``max_step`` on the segment.
    """
    o = np.asarray(origin, dtype=float)[:2]
    g = np.asarray(target, dtype=float)[:2]
    d = g - o
    dist = float(np.hypot(d[0], d[1]))
    if dist <= max_step:
        return g.copy()
    return o + d * (max_step / dist)


@dataclass
class PlanningTree:
    """A grown tree (arrays indexed by node; node 0 is the root).

    Attributes:
        xyt: Node positions and times ``(x, y, t)``, shape ``(n, 3)``.
        parents: Parent index per node (``-1`` for the root), shape ``(n,)``.
        cost: Distance travelled from the root [map units], shape ``(n,)``.
        information: Branch information gain vs the root map [nats], shape ``(n,)``.
        mean_variance: Predicted mean posterior variance of each branch, shape ``(n,)``.
        states: Branch state per node (for further extension or release).
        closed: Whether each node is closed (horizon, budget or pruned), shape ``(n,)``.
        stop_reason: Which rule stopped the growth (one of ``STOP_REASONS``).
        iterations: Samples drawn.
        pruned: Nodes pruned by branch and bound (new and existing).
        wall_time: Wall time of the growth [s].
        t_end: Latest time a node may have [time units].
    """

    xyt: np.ndarray
    parents: np.ndarray
    cost: np.ndarray
    information: np.ndarray
    mean_variance: np.ndarray
    states: list[Any]
    closed: np.ndarray
    stop_reason: str
    iterations: int
    pruned: int
    wall_time: float
    t_end: float

    @property
    def size(self) -> int:
        """Number of nodes, root included."""
        return int(self.xyt.shape[0])

    def best_node(self) -> int:
        """Index of the node with the most information (first on ties)."""
        return int(np.argmax(self.information))

    def path_to(self, node: int) -> list[int]:
        """Node indices from the root to ``node``."""
        path = [int(node)]
        while self.parents[path[-1]] >= 0:
            path.append(int(self.parents[path[-1]]))
        return path[::-1]

    def waypoints(self, path: Sequence[int]) -> np.ndarray:
        """Waypoints ``(x, y, t)`` of a path without its root, shape ``(len(path) - 1, 3)``."""
        idx = [int(i) for i in path if int(i) != 0]
        return self.xyt[idx].copy()

    def release(self, model: InformationModelLike) -> None:
        """Release every branch state held by the tree."""
        for state in self.states:
            if state is not None:
                model.release(state)
        self.states = [None] * len(self.states)


class _Grower:
    """Mutable state of one tree growth; node arrays grow by doubling."""

    def __init__(
        self, model: InformationModelLike, root: np.ndarray, bounds: np.ndarray, t_end: float,
        rng: np.random.Generator, settings: TreeSettings, max_distance: float,
        cand: np.ndarray | None, is_valid: Callable[[float, float], bool] | None,
        ric: RICRule | None,
        node_filter: Callable[[float, float, float], bool] | None = None,
    ) -> None:
        self.model, self.rng, self.s = model, rng, settings
        self.node_filter = node_filter
        self.bounds, self.t_end, self.cand, self.is_valid = bounds, t_end, cand, is_valid
        self.max_distance, self.ric = max_distance, ric
        self.dt = settings.sampling_interval
        self.t0 = float(root[2])
        capacity = 64
        self.n = 0
        self.xyt = np.empty((capacity, 3))
        self.parents = np.empty(capacity, dtype=np.int64)
        self.cost = np.empty(capacity)
        self.info = np.empty(capacity)
        self.mvar = np.empty(capacity)
        self.depth = np.empty(capacity, dtype=np.int64)
        self.closed = np.zeros(capacity, dtype=bool)
        self.states: list[Any] = []
        self.children: list[list[int]] = []
        self.tried: list[list[np.ndarray]] = []
        self.pruned = 0
        self.since_added = 0

        n_steps = int(math.floor((t_end - self.t0) / self.dt + _TIME_EPS))
        root_state = model.root()
        self.best = float(root_state.gain)
        self.tol = 1e-12 * max(1.0, abs(self.best))
        self._add(root, -1, 0.0, root_state, closed=n_steps < 1 or max_distance <= 0)
        self.tail: np.ndarray | None = None
        if settings.pruning and n_steps >= 1:
            times = self.t0 + self.dt * np.arange(1, n_steps + 1)
            per_step = _step_bounds(model, root_state, times, bounds, settings.bound_lattice, cand)
            # tail[k]: bound on what the instants after instant k can add (k = 0: root time).
            self.tail = np.concatenate([np.cumsum(per_step[::-1])[::-1], [0.0]])

    def _add(self, xyt: np.ndarray, parent: int, cost: float, state: Any, closed: bool) -> int:
        if self.n == self.xyt.shape[0]:
            grow = self.xyt.shape[0]
            self.xyt = np.concatenate([self.xyt, np.empty((grow, 3))])
            for name in ("parents", "cost", "info", "mvar", "depth"):
                arr = getattr(self, name)
                setattr(self, name, np.concatenate([arr, np.empty(grow, dtype=arr.dtype)]))
            self.closed = np.concatenate([self.closed, np.zeros(grow, dtype=bool)])
        i = self.n
        self.xyt[i] = xyt
        self.parents[i] = parent
        self.cost[i] = cost
        self.info[i] = float(state.gain)
        self.mvar[i] = float(state.mean_variance)
        self.depth[i] = 0 if parent < 0 else self.depth[parent] + 1
        self.closed[i] = closed
        self.states.append(state)
        self.children.append([])
        self.tried.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self.n += 1
        return i

    def _hopeless(self, info: np.ndarray | float, t: np.ndarray | float) -> np.ndarray:
        """Whether branches with ``info`` at time ``t`` can no longer beat the best node."""
        if self.tail is None:
            return np.zeros(np.shape(info), dtype=bool)
        k = np.rint((np.asarray(t, dtype=float) - self.t0) / self.dt).astype(np.int64)
        bound = self.tail[np.clip(k, 0, self.tail.size - 1)]
        return np.asarray(info) + bound < self.best - self.tol

    def open_ids(self) -> np.ndarray:
        """Open nodes, after closing those that can no longer beat the best (lazy pruning)."""
        n = self.n
        open_mask = ~self.closed[:n]
        if self.tail is not None:
            hopeless = open_mask & self._hopeless(self.info[:n], self.xyt[:n, 2])
            if np.any(hopeless):
                self.pruned += int(np.count_nonzero(hopeless))
                self.closed[:n] |= hopeless
                open_mask &= ~hopeless
        return np.flatnonzero(open_mask)

    def _sample(self) -> np.ndarray:
        if self.cand is not None:
            return self.cand[self.rng.integers(self.cand.shape[0])]
        b = self.bounds
        return np.array([self.rng.uniform(b[0], b[1]), self.rng.uniform(b[2], b[3])])

    def _reach(self, node: int) -> float:
        return min(self.s.step_length, self.max_distance - float(self.cost[node]))

    def iterate(self) -> None:
        """One RIG-tree iteration: sample, steer, extend the near nodes, prune, close."""
        self.since_added += 1
        open_ids = self.open_ids()
        if open_ids.size == 0:
            return
        x_samp = self._sample()
        xy_open = self.xyt[open_ids, :2]
        dist = np.hypot(xy_open[:, 0] - x_samp[0], xy_open[:, 1] - x_samp[1])
        nearest = int(open_ids[int(np.argmin(dist))])
        # A finite candidate set is used as is: near nodes that cannot reach it skip it.
        x_feas = (x_samp if self.cand is not None
                  else steer(self.xyt[nearest, :2], x_samp, self._reach(nearest)))
        d_feas = np.hypot(xy_open[:, 0] - x_feas[0], xy_open[:, 1] - x_feas[1])
        order = np.argsort(d_feas, kind="stable")
        near = [int(open_ids[k]) for k in order if d_feas[k] <= self.s.near_radius]
        if nearest not in near:
            near.insert(0, nearest)
        near = near[: self.s.max_near]

        for parent in near:
            reach = self._reach(parent)
            x_new = steer(self.xyt[parent, :2], x_feas, reach)
            if self.cand is not None and np.hypot(*(x_new - x_feas)) > 1e-9:
                continue  # a finite candidate set admits no partial steps
            tried = self.tried[parent]
            if tried:
                gap = np.hypot(*(np.asarray(tried) - x_new).T)
                if np.min(gap) < max(self.s.min_child_separation, 1e-9):
                    continue
            tried.append(x_new)
            if self.is_valid is not None and not self._edge_is_valid(self.xyt[parent, :2], x_new):
                continue
            if self.node_filter is not None and not self.node_filter(
                    float(x_new[0]), float(x_new[1]), float(self.xyt[parent, 2]) + self.dt):
                continue
            self._extend(parent, x_new)
            if self.cand is not None and len(tried) >= self._n_reachable(self.cand, parent, reach):
                self.closed[parent] = True  # every candidate was tried from this node

    def _edge_is_valid(self, a: np.ndarray, b: np.ndarray) -> bool:
        # Points every 1/16 of a full step: a 330 km ocean edge is checked every ~21 km, finer
        # than the rasters' cells, so an edge cannot jump over an island.
        n = max(2, int(np.ceil(16.0 * np.hypot(*(b - a)) / self.s.step_length)))
        points = a[None, :] + np.linspace(1.0 / n, 1.0, n)[:, None] * (b - a)[None, :]
        return all(self.is_valid(float(x), float(y)) for x, y in points)  # type: ignore[misc]

    def _n_reachable(self, cand: np.ndarray, node: int, reach: float) -> int:
        d = np.hypot(*(cand - self.xyt[node, :2]).T)
        return int(np.count_nonzero(d <= reach + 1e-9))

    def _extend(self, parent: int, x_new: np.ndarray) -> None:
        t_new = float(self.xyt[parent, 2]) + self.dt
        xyt = np.array([x_new[0], x_new[1], t_new])
        (state,) = self.model.extend(self.states[parent], xyt[None, :])
        info = float(state.gain)
        if bool(self._hopeless(info, t_new)):
            self.model.release(state)
            self.pruned += 1
            return
        cost = float(self.cost[parent]) + float(np.hypot(*(x_new - self.xyt[parent, :2])))
        closed = (t_new + self.dt > self.t_end + _TIME_EPS * max(1.0, abs(self.t_end))
                  or cost >= self.max_distance - 1e-9)
        self._add(xyt, parent, cost, state, closed)
        if self.ric is not None:
            self.ric.record(float(self.info[parent]), info, self.since_added)
        self.since_added = 0
        self.best = max(self.best, info)

    def progress(self, iterations: int, wall_time: float) -> TreeProgress:
        n = self.n
        open_nodes = int(np.count_nonzero(~self.closed[:n]))
        return TreeProgress(
            iterations=iterations, n_nodes=n, open_nodes=open_nodes, wall_time=wall_time,
            best_mean_variance=float(np.min(self.mvar[:n])),
            max_depth=int(self.depth[:n].max()),
        )

    def result(self, stop_reason: str, iterations: int, wall_time: float) -> PlanningTree:
        n = self.n
        return PlanningTree(
            xyt=self.xyt[:n].copy(), parents=self.parents[:n].copy(), cost=self.cost[:n].copy(),
            information=self.info[:n].copy(), mean_variance=self.mvar[:n].copy(),
            states=self.states, closed=self.closed[:n].copy(), stop_reason=stop_reason,
            iterations=iterations, pruned=self.pruned, wall_time=wall_time,
            t_end=float(self.t_end),
        )


def _check_inputs(
    root_xyt: ArrayLike, bounds: ArrayLike, t_end: float, max_distance: float,
    settings: TreeSettings, candidate_xy: ArrayLike | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    r = np.asarray(root_xyt, dtype=float)
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise InvalidInputError(f"root must be a finite (x, y, t), got {np.asarray(root_xyt)!r}")
    b = np.asarray(bounds, dtype=float)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or b[1] <= b[0] or b[3] <= b[2]:
        raise InvalidInputError(
            f"bounds must be finite (xmin, xmax, ymin, ymax) with min < max, got {b.tolist()}"
        )
    if not math.isfinite(t_end):
        raise InvalidInputError(f"t_end must be finite, got {t_end}")
    if not max_distance >= 0:
        raise InvalidInputError(f"max_distance must be >= 0, got {max_distance}")
    if not settings.step_length > 0 or not settings.sampling_interval > 0:
        raise InvalidInputError(
            "step_length and sampling_interval must be > 0, got "
            f"{settings.step_length} and {settings.sampling_interval}"
        )
    cand = None
    if candidate_xy is not None:
        cand = np.asarray(candidate_xy, dtype=float)
        if cand.ndim != 2 or cand.shape[1] != 2 or cand.shape[0] == 0:
            raise InvalidInputError(f"candidate_xy must have shape (k >= 1, 2), got {cand.shape}")
    return r, b, cand


def _step_bounds(
    model: InformationModelLike, root_state: Any, times: np.ndarray, bounds: np.ndarray,
    lattice: int, candidate_xy: np.ndarray | None,
) -> np.ndarray:
    """Largest single-observation root gain at each future instant, shape ``(len(times),)``."""
    if candidate_xy is not None:
        xy, slack = candidate_xy, 1.0
    else:
        gx = np.linspace(bounds[0], bounds[1], lattice)
        gy = np.linspace(bounds[2], bounds[3], lattice)
        xy = np.stack(np.meshgrid(gx, gy, indexing="xy"), axis=-1).reshape(-1, 2)
        slack = CONTINUOUS_BOUND_SLACK
    pts = np.column_stack([np.tile(xy, (times.size, 1)), np.repeat(times, xy.shape[0])])
    gains = np.asarray(model.gains(root_state, pts), dtype=float).reshape(times.size, -1)
    return slack * np.maximum(gains.max(axis=1) - float(root_state.gain), 0.0)


def grow_tree(
    model: InformationModelLike,
    root_xyt: ArrayLike,
    *,
    bounds: ArrayLike,
    t_end: float,
    rng: np.random.Generator,
    settings: TreeSettings | None = None,
    max_distance: float = math.inf,
    candidate_xy: ArrayLike | None = None,
    is_valid: Callable[[float, float], bool] | None = None,
    clock: Callable[[], float] = time.perf_counter,
    node_filter: Callable[[float, float, float], bool] | None = None,
) -> PlanningTree:
    """Grow an IIG-ST tree from the vehicle's current sample.

    Args:
        model: Information model of the current map (Algorithm 1); the root state is
            ``model.root()``.
        root_xyt: Position and time of the root ``(x, y, t)`` [map units, time units], the
            last sample taken (its observation is already in the map).
        bounds: Domain ``(xmin, xmax, ymin, ymax)`` from which space is sampled [map units].
        t_end: Latest time a node may have [time units] (``min(t + horizon, t_max)``).
        rng: Source of all randomness.
        settings: Growth parameters; ``TreeSettings()`` (paper defaults) if ``None``.
        max_distance: Distance budget left for the plan [map units].
        candidate_xy: Optional finite set of sampling locations, shape ``(k, 2)``; space is
            then sampled from it instead of uniformly (the pruning bound is then exact).
        is_valid: Optional predicate ``(x, y) -> bool`` (e.g. water, not land); children whose
            edge has an invalid point (checked every 1/16 of a full step) are not added.
        clock: Wall clock [s] for the wall-time cap.
        node_filter: Optional predicate ``(x, y, t) -> bool`` of a new node's position and
            time; nodes it rejects are not added (e.g. the fleet's minimum separation,
            :mod:`~stipp_planner.planning.separation`).

    Returns:
        The grown tree with its stop reason. The caller owns the states (see
        :meth:`PlanningTree.release`).

    Raises:
        InvalidInputError: If the root, bounds, times or budgets are malformed.
    """
    settings = TreeSettings() if settings is None else settings
    root, b, cand = _check_inputs(root_xyt, bounds, t_end, max_distance, settings, candidate_xy)
    start = clock()
    ric = (RICRule(settings.ric_threshold, settings.ric_window)
           if settings.ric_threshold is not None else None)
    criteria = StoppingCriteria(
        settings.max_iterations, settings.max_wall_time, settings.variance_threshold, ric,
        min_depth=settings.min_plan_depth,
    )
    grower = _Grower(model, root, b, float(t_end), rng, settings, float(max_distance), cand,
                     is_valid, ric, node_filter)
    iterations = 0
    while True:
        iterations += 1
        grower.iterate()
        grower.open_ids()  # apply lazy pruning so "budget" sees the true open set
        reason = criteria.reason(grower.progress(iterations, clock() - start))
        if reason is not None:
            return grower.result(reason, iterations, clock() - start)
