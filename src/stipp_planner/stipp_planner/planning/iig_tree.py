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

Continuous sensing (``settings.sensing``, :mod:`~stipp_planner.planning.leg_sensing`): with
``"along_legs"`` an edge counts every reading the vehicle's sensor takes on the leg, each at its
own ``(x, y, t)``, as sequential exact updates of the branch state (the child's information is
the joint gain of the leg's readings given the branch's earlier ones), and the pruning bound
sums the root gains of every reading instant; ``"nodes"`` (the default) is the paper's tree.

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

``steer`` chooses how steps 1-2 steer (:data:`STEER_MODES`): ``"rig"`` cuts every move at the
step; ``"rrt"`` follows the PythonRobotics RRT code the paper cites for its sampling (Sec.
"Experimental setting"): ``x_feas`` lies at most ``expand_distance`` from the nearest node (the
sample itself when closer), and near nodes connect to ``x_feas`` exactly or not at all.

Growth stops by the rules of :mod:`~stipp_planner.planning.stopping`, checked after every
iteration: the variance threshold (eq. 11), RIC, no open node ("budget"), ``max_nodes`` (the tree
never holds more nodes, root included), ``max_iterations`` and ``max_wall_time``;
:attr:`PlanningTree.stop_reason` says which one stopped it.

Batched growth (``batch_size``). Evaluating one candidate per model call pays a fixed cost per
call that dwarfs the arithmetic, so iterations are taken ``batch_size`` at a time: steps 1-2 of
all of them are decided first, against the tree as it stood at the start of the batch, and all
their extensions (across different parents) are evaluated in one batched call of the model
(:meth:`~stipp_planner.gp.information.InformationModel.extend_batch`). Steps 3-4 then run
iteration by iteration, in order, exactly as without batching: each child is bounded against
the best node found so far (including those of earlier iterations of the batch), added or pruned,
and the stopping rules are checked after each iteration, so the budgets and rules stop the tree
at the same iteration and node count. What batching changes is the order of decisions within a
batch: an iteration's nearest and near nodes are chosen among the open nodes at the start of the
batch, so nodes added by earlier iterations of the same batch are not yet candidates for
nearest/near (and nodes they make hopeless are closed only at the next batch). The
children-separation rule does see earlier iterations of the batch. ``batch_size = 1`` is the
one-iteration-at-a-time tree, node for node (its ``<= max_near`` extensions are still one model
call: their gains do not depend on the order they are computed in). With iteration or node
budgets the same seed gives the same tree for a given ``batch_size``; a wall-time cap is checked
after every iteration, so it can be overshot by at most one batch's model call.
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
from stipp_planner.planning.leg_sensing import LegSensing, extend_along_legs, readings_per_interval
from stipp_planner.planning.stopping import RICRule, StoppingCriteria, TreeProgress

__all__ = [
    "STEER_MODES",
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
#: ``Steer`` variants. ``"rig"`` (RIG-tree, Hollinger & Sukhatme 2014): ``x_feas`` is the sample,
#: or the point one step towards it from the nearest open node; each near node gets a child
#: ``Steer(near, x_feas)``, cut at the step when ``x_feas`` is farther. ``"rrt"`` (PythonRobotics
#: ``RRT.steer(nearest, rnd, expand_dis)`` and ``RRTStar.choose_parent``, the code the paper
#: cites for its RRT sampling): ``x_feas`` as in ``"rig"`` but with the expand distance; a near
#: node is connected to ``x_feas`` itself or not at all (the step and the distance budget
#: left decide), so no child is a partial step.
STEER_MODES: tuple[str, ...] = ("rig", "rrt")
#: Children tried from a node above which they are kept and checked as a numpy array.
_TRIED_ARRAY = 24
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

    def extend_batch(self, parents: Sequence[Any], candidates: np.ndarray,
                     keep_variance: np.ndarray | None = None) -> list[Any]:
        """Child ``i`` = ``parents[i]`` plus ``candidates[i]``, all in one call.

        Optional: a model without it is extended one candidate at a time.
        """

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
        max_nodes: Node cap, root included; the tree never holds more.
        batch_size: Iterations whose extensions are evaluated in one model call; 1 decides
            exactly as one iteration at a time (the tree of one candidate per call).
        steer: ``"rig"`` (RIG-tree: ``x_feas`` and every near node's child saturate at the
            step) or ``"rrt"`` (PythonRobotics RRT, see :data:`STEER_MODES`).
        expand_distance: Longest ``Steer(nearest, x_samp)`` move [map units]; the step caps it
            (``inf``: the step, the vehicle's move per sampling interval).
        sensing: Readings counted per edge (:mod:`~stipp_planner.planning.leg_sensing`): one
            at the node (``"nodes"``, the paper) or every reading along the leg.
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
    max_nodes: int = 100_000
    batch_size: int = 1
    steer: str = "rig"
    expand_distance: float = math.inf
    sensing: LegSensing = LegSensing()

    @property
    def expand_step(self) -> float:
        """``Steer(nearest, x_samp)``'s longest move: the expand distance, at most the step."""
        return min(self.expand_distance, self.step_length)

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
            max_nodes=config.max_nodes,
            batch_size=config.batch_size,
            steer=config.steer,
            expand_distance=config.expand_distance,
            sensing=LegSensing(config.sensing, config.sample_interval, config.sample_spacing),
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
        evaluated: Candidate extensions evaluated by the model (added, pruned or beyond the
            node cap).
        readings: Planned readings evaluated by the model (``evaluated`` with ``"nodes"``
            sensing; every reading of every evaluated leg with ``"along_legs"``).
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
    evaluated: int = 0
    readings: int = 0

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


class _TriedArray:
    """The children tried from a node with many, as a growing array."""

    __slots__ = ("k", "xy")

    def __init__(self, tried: list[tuple[float, float]]) -> None:
        self.k = len(tried)
        self.xy = np.empty((4 * self.k, 2))
        self.xy[: self.k] = tried


class _Grower:
    """Mutable state of one tree growth in preallocated node arrays (grown by doubling)."""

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
        capacity = 1 << max(6, min(settings.max_nodes, 1 << 16).bit_length())
        self.n = 0
        self.xyt = np.empty((capacity, 3))
        self.parents = np.empty(capacity, dtype=np.int64)
        self.cost = np.empty(capacity)
        self.info = np.empty(capacity)
        self.mvar = np.empty(capacity)
        self.depth = np.empty(capacity, dtype=np.int64)
        self.closed = np.zeros(capacity, dtype=bool)
        self.states: list[Any] = []
        self.mvar_min, self.depth_max = math.inf, 0
        # Children's positions tried from each node (plain floats: lists of a few entries are
        # faster in Python than in numpy).
        self.tried: list[Any] = []
        self.pruned = 0
        self.since_added = 0
        self.evaluated = 0
        self.readings = 0
        self.t_limit = self.t_end + _TIME_EPS * max(1.0, abs(self.t_end))

        n_steps = int(math.floor((t_end - self.t0) / self.dt + _TIME_EPS))
        root_state = model.root()
        self.best = float(root_state.gain)
        self._best_pruned = -math.inf  # the best at the last lazy-pruning pass
        self.tol = 1e-12 * max(1.0, abs(self.best))
        self._add(root, -1, 0.0, root_state, closed=n_steps < 1 or max_distance <= 0)
        self.tail: np.ndarray | None = None
        if settings.pruning and n_steps >= 1:
            per_step = _leg_bounds(model, root_state, self.t0, self.dt, n_steps, bounds,
                                   settings, cand)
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
        # Running minimum (NaN sticks, as in np.min) and maximum for progress().
        m = self.mvar[i]
        if m < self.mvar_min or m != m:
            self.mvar_min = float(m)
        self.depth_max = max(self.depth_max, int(self.depth[i]))
        self.states.append(state)
        self.tried.append([])
        self.n += 1
        return i

    def _hopeless(self, info: np.ndarray | float, t: np.ndarray | float) -> np.ndarray:
        """Whether branches with ``info`` at time ``t`` cannot beat the best (pruning on)."""
        k = np.rint((np.asarray(t, dtype=float) - self.t0) / self.dt).astype(np.int64)
        bound = self.tail[np.clip(k, 0, self.tail.size - 1)]
        return np.asarray(info) + bound < self.best - self.tol

    def prune_hopeless(self) -> None:
        """Close the open nodes that can no longer beat the best (lazy pruning).

        Only a better best makes a node hopeless: a node is added only if it can still beat
        the best of its time (:meth:`apply`), so with the best unchanged since the last pass
        there is nothing to close and the pass over every node is skipped. A closed node's
        cached variance is released (the model recomputes it exactly if it is ever asked for).
        """
        if self.tail is None or self.best <= self._best_pruned:
            return
        self._best_pruned = self.best
        n = self.n
        hopeless = ~self.closed[:n] & self._hopeless(self.info[:n], self.xyt[:n, 2])
        if np.any(hopeless):
            self.pruned += int(np.count_nonzero(hopeless))
            self.closed[:n] |= hopeless
            # A closed node is never extended: its cached grid variance (250 kB at the paper's
            # grid) makes room for open ones, which are then evicted and recomputed less.
            for i in np.flatnonzero(hopeless).tolist():
                self.model.release(self.states[i])

    def open_ids(self) -> np.ndarray:
        """Open nodes, after closing those that can no longer beat the best (lazy pruning)."""
        self.prune_hopeless()
        return np.flatnonzero(~self.closed[: self.n])

    def _sample(self) -> np.ndarray:
        if self.cand is not None:
            return self.cand[self.rng.integers(self.cand.shape[0])]
        b = self.bounds
        return np.array([self.rng.uniform(b[0], b[1]), self.rng.uniform(b[2], b[3])])

    def plan(self, samples: int) -> list[list[tuple[int, float, float]]]:
        """Sample, steer and choose the near parents of ``samples`` iterations (RIG lines 1-2).

        All iterations of a batch see the tree as it is now: nearest and near nodes come from
        the open nodes at the start of the batch (vectorised over the batch), while the
        children tried from each parent include those of earlier iterations of the batch.

        Returns:
            Per iteration, its extensions ``(parent, x, y)`` in the order they are decided.
        """
        open_ids = self.open_ids()
        if open_ids.size == 0:
            return []
        if self.cand is not None:
            pts = np.array([self._sample() for _ in range(samples)], dtype=float).reshape(-1, 2)
        else:
            # One draw of all samples: the same doubles, in the same order, as one
            # ``uniform`` call per coordinate (x then y, sample after sample).
            b = self.bounds
            pts = self.rng.uniform((b[0], b[2]), (b[1], b[3]), size=(samples, 2))
        x_open = np.ascontiguousarray(self.xyt[open_ids, 0])
        y_open = np.ascontiguousarray(self.xyt[open_ids, 1])
        near_col = _nearest_columns(x_open, y_open, pts)
        nearest = open_ids[near_col]
        if self.cand is not None:  # a finite candidate set is used as is
            feas = pts
        else:
            o = self.xyt[nearest, :2]
            d = pts - o
            dist = np.hypot(d[:, 0], d[:, 1])
            reach = np.minimum(self.s.expand_step, self.max_distance - self.cost[nearest])
            far = dist > reach
            feas = pts.copy()
            feas[far] = o[far] + d[far] * (reach[far] / dist[far])[:, None]
        rows, cols, dist_near = _within(x_open, y_open, feas, self.s.near_radius)
        # Near nodes of every iteration at once: by iteration, then distance (a stable sort,
        # so ties keep the open nodes' order, as a stable sort per iteration does).
        order = np.lexsort((dist_near, rows))
        by_dist = open_ids[cols[order]].tolist()
        ends = np.cumsum(np.bincount(rows, minlength=pts.shape[0])).tolist()
        # Whether each nearest node is itself near (the same hypot as in _within).
        has_nearest = (np.hypot(x_open[near_col] - feas[:, 0], y_open[near_col] - feas[:, 1])
                       <= self.s.near_radius).tolist()
        nearest_l = nearest.tolist()
        feas_l = feas.tolist()
        m = self.s.max_near
        plans = []
        start = 0
        for j, end in enumerate(ends):
            if has_nearest[j]:
                near = by_dist[start : min(end, start + m)]
            else:
                near = [nearest_l[j], *by_dist[start : min(end, start + m - 1)]]
            start = end
            plans.append(self._extensions(near[:m], feas_l[j]))
        return plans

    def _extensions(
        self, near: list[int], feas: Sequence[float]
    ) -> list[tuple[int, float, float]]:
        fx, fy = float(feas[0]), float(feas[1])
        s = self.s
        sep = max(s.min_child_separation, 1e-9)
        exact = self.cand is not None or s.steer == "rrt"
        step, budget = s.step_length, self.max_distance
        hypot = math.hypot
        out = []
        for parent, (px, py), cost in zip(near, self.xyt[near, :2].tolist(),
                                          self.cost[near].tolist(), strict=True):
            reach = min(step, budget - cost)
            ddx, ddy = fx - px, fy - py
            dist = hypot(ddx, ddy)
            if dist <= reach:
                x, y = fx, fy
            else:
                x, y = px + ddx * (reach / dist), py + ddy * (reach / dist)
            if exact and hypot(x - fx, y - fy) > 1e-9:
                # A finite candidate set, and RRT's near-node connection, admit no partial steps.
                continue
            if self._too_close(parent, x, y, sep):
                continue
            if self.is_valid is not None and not self._edge_is_valid(
                    self.xyt[parent, :2], np.array([x, y])):
                continue
            if self.node_filter is not None and not self.node_filter(
                    x, y, float(self.xyt[parent, 2]) + self.dt):
                continue
            out.append((parent, x, y))
            if self.cand is not None and self._n_tried(parent) >= self._n_reachable(
                    self.cand, parent, reach):
                self.closed[parent] = True  # every candidate was tried from this node
        return out

    def _too_close(self, node: int, x: float, y: float, sep: float) -> bool:
        """Whether ``(x, y)`` is within ``sep`` of a child tried from ``node``; else record it.

        A few tried children are checked in plain Python; a node with many (the root, nodes
        in the middle of the domain) keeps them in a numpy array checked at once.
        """
        tried = self.tried[node]
        if isinstance(tried, list):
            hypot = math.hypot
            for tx, ty in tried:
                if hypot(tx - x, ty - y) < sep:
                    return True
            tried.append((x, y))
            if len(tried) >= _TRIED_ARRAY:
                self.tried[node] = _TriedArray(tried)
            return False
        arr, k = tried.xy, tried.k
        if np.min(np.hypot(arr[:k, 0] - x, arr[:k, 1] - y)) < sep:
            return True
        if k == arr.shape[0]:
            tried.xy = arr = np.concatenate([arr, np.empty_like(arr)])
        arr[k] = (x, y)
        tried.k = k + 1
        return False

    def _n_tried(self, node: int) -> int:
        tried = self.tried[node]
        return len(tried) if isinstance(tried, list) else tried.k

    def _edge_is_valid(self, a: np.ndarray, b: np.ndarray) -> bool:
        segment = getattr(self.is_valid, "segment", None)
        if segment is not None:
            # A Region (stipp_contract.segments): the very check field_sim and the headless
            # runner apply to the legs of the plan, at the mask's own resolution.
            return bool(segment(a, b))
        # A bare predicate: points every 1/16 of a full step.
        n = max(2, int(np.ceil(16.0 * np.hypot(*(b - a)) / self.s.step_length)))
        points = a[None, :] + np.linspace(1.0 / n, 1.0, n)[:, None] * (b - a)[None, :]
        return all(self.is_valid(float(x), float(y)) for x, y in points)  # type: ignore[misc]

    def _n_reachable(self, cand: np.ndarray, node: int, reach: float) -> int:
        d = np.hypot(*(cand - self.xyt[node, :2]).T)
        return int(np.count_nonzero(d <= reach + 1e-9))

    def evaluate(self, plans: list[list[tuple[int, float, float]]]) -> list[list[Any]]:
        """Child states of every planned extension, in one model call (Algorithm 1)."""
        flat = [e for plan in plans for e in plan]
        if not flat:
            return [[] for _ in plans]
        par = np.fromiter((e[0] for e in flat), np.int64, len(flat))
        xyt = np.empty((len(flat), 3))
        xyt[:, 0] = [e[1] for e in flat]
        xyt[:, 1] = [e[2] for e in flat]
        xyt[:, 2] = self.xyt[par, 2] + self.dt
        legs = np.hypot(xyt[:, 0] - self.xyt[par, 0], xyt[:, 1] - self.xyt[par, 1])
        cost = self.cost[par] + legs
        # Children at the horizon or out of budget are never extended: no variance kept.
        keep = (xyt[:, 2] + self.dt <= self.t_limit) & (cost < self.max_distance - 1e-9)
        parents = [self.states[p] for p in par.tolist()]
        extend_batch = getattr(self.model, "extend_batch", None)
        if self.s.sensing.along_legs:
            states, readings = extend_along_legs(
                self.model, parents, self.xyt[par], xyt, self.s.sensing.counts(legs, self.dt),
                keep)
            self.readings += readings
        elif extend_batch is not None:
            states = extend_batch(parents, xyt, keep_variance=keep)
        else:  # a model without the batched form: one call per parent, same results
            states = [self.model.extend(p, x[None, :])[0] for p, x in zip(parents, xyt,
                                                                          strict=True)]
        self.evaluated += len(flat)
        if not self.s.sensing.along_legs:
            self.readings += len(flat)
        out, pos = [], 0
        for plan in plans:
            out.append([(int(par[pos + i]), xyt[pos + i], float(cost[pos + i]), states[pos + i])
                        for i in range(len(plan))])
            pos += len(plan)
        return out

    def apply(self, children: list[Any], max_nodes: int) -> None:
        """Add one iteration's evaluated children in order: bound, prune, add (RIG lines 3-4)."""
        for parent, xyt, cost, state in children:
            if self.n >= max_nodes:
                self.model.release(state)
                continue
            info = float(state.gain)
            t_new = float(xyt[2])
            if info + self._tail_at(t_new) < self.best - self.tol:
                self.model.release(state)
                self.pruned += 1
                continue
            closed = t_new + self.dt > self.t_limit or cost >= self.max_distance - 1e-9
            self._add(xyt, parent, cost, state, closed)
            if self.ric is not None:
                self.ric.record(float(self.info[parent]), info, self.since_added)
            self.since_added = 0
            if info > self.best:
                self.best = info

    def _tail_at(self, t: float) -> float:
        if self.tail is None:
            return math.inf
        k = int(round((t - self.t0) / self.dt))
        return float(self.tail[min(max(k, 0), self.tail.size - 1)])

    def progress(self, iterations: int, wall_time: float) -> TreeProgress:
        n = self.n
        open_nodes = n - int(np.count_nonzero(self.closed[:n]))
        return TreeProgress(
            iterations=iterations, n_nodes=n, open_nodes=open_nodes, wall_time=wall_time,
            best_mean_variance=self.mvar_min, max_depth=self.depth_max,
        )

    def result(self, stop_reason: str, iterations: int, wall_time: float) -> PlanningTree:
        n = self.n
        return PlanningTree(
            xyt=self.xyt[:n].copy(), parents=self.parents[:n].copy(), cost=self.cost[:n].copy(),
            information=self.info[:n].copy(), mean_variance=self.mvar[:n].copy(),
            states=self.states, closed=self.closed[:n].copy(), stop_reason=stop_reason,
            iterations=iterations, pruned=self.pruned, wall_time=wall_time,
            t_end=float(self.t_end), evaluated=self.evaluated, readings=self.readings,
        )


#: Relative margin on squared distances that covers the rounding of ``hypot`` and of the
#: squares (a few ulps), so pre-selecting by squares never drops a point ``hypot`` would keep.
_SQ_MARGIN = 1e-12


def _sq_dist(x: np.ndarray, y: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, ...]:
    """``dx, dy (k, n)`` from each of ``pts (k, 2)`` to the ``(x, y)``, and the squares' sum."""
    dx = x[None, :] - pts[:, 0, None]
    dy = y[None, :] - pts[:, 1, None]
    sq = dx * dx
    sq += dy * dy
    return dx, dy, sq


def _nearest_columns(x: np.ndarray, y: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``argmin_j hypot(x[j] - p_x, y[j] - p_y)`` per point of ``pts``, first on ties.

    ``np.hypot`` over the whole ``(k, n)`` matrix costs about 40 ns per element here; squared
    distances pick the few columns within a rounding margin of the smallest, and ``hypot`` on
    those alone decides, so the answer is the full ``hypot`` argmin exactly.
    """
    dx, dy, sq = _sq_dist(x, y, pts)
    lim = sq.min(axis=1) * (1.0 + _SQ_MARGIN) + 1e-300
    rows, cols = np.nonzero(sq <= lim[:, None])
    h = np.hypot(dx[rows, cols], dy[rows, cols])
    order = np.lexsort((h, rows))  # stable: equal distances keep the lower column first
    first = np.ones(order.size, dtype=bool)
    first[1:] = rows[order][1:] != rows[order][:-1]
    return cols[order][first]


def _within(
    x: np.ndarray, y: np.ndarray, pts: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(row, column, distance)`` of every ``hypot`` distance ``<= radius``, row-major order.

    As :func:`_nearest_columns`: squares pre-select within a rounding margin, ``hypot`` on
    the pre-selected entries decides.
    """
    dx, dy, sq = _sq_dist(x, y, pts)
    rows, cols = np.nonzero(sq <= radius * radius * (1.0 + _SQ_MARGIN) + 1e-300)
    h = np.hypot(dx[rows, cols], dy[rows, cols])
    keep = h <= radius
    return rows[keep], cols[keep], h[keep]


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
    for name in ("batch_size", "max_nodes"):
        value = getattr(settings, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidInputError(f"{name} must be an integer >= 1, got {value!r}")
    if settings.steer not in STEER_MODES:
        raise InvalidInputError(
            f"steer must be one of {list(STEER_MODES)}, got {settings.steer!r}")
    if not settings.expand_distance > 0:
        raise InvalidInputError(f"expand_distance must be > 0, got {settings.expand_distance}")
    if not settings.step_length > 0 or not settings.sampling_interval > 0:
        raise InvalidInputError(
            "step_length and sampling_interval must be > 0, got "
            f"{settings.step_length} and {settings.sampling_interval}"
        )
    if not isinstance(settings.sensing, LegSensing):
        raise InvalidInputError(
            f"sensing must be a LegSensing, got {type(settings.sensing).__name__}")
    if settings.sensing.along_legs and settings.sensing.sample_interval > 0:
        readings_per_interval(settings.sampling_interval, settings.sensing.sample_interval)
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


def _leg_bounds(
    model: InformationModelLike, root_state: Any, t0: float, dt: float, n_steps: int,
    bounds: np.ndarray, settings: TreeSettings, candidate_xy: np.ndarray | None,
) -> np.ndarray:
    """Bound on what each future step's readings can add, shape ``(n_steps,)``.

    One reading per leg: :func:`_step_bounds` at the node instants, as the paper's tree.
    ``r > 1`` readings per leg (``"along_legs"``, ``r`` that of a full step): by
    submodularity each reading gains at most its root gain, so a step's bound is the sum of
    the largest root gains at its ``r`` reading instants. The readings inside a leg lie between
    candidates, so they are bounded on the lattice with its slack even with a candidate set.
    """
    r = settings.sensing.max_count(settings.step_length, dt)
    if r == 1:
        times = t0 + dt * np.arange(1, n_steps + 1)
        return _step_bounds(model, root_state, times, bounds, settings.bound_lattice,
                            candidate_xy)
    frac = np.arange(1, r + 1, dtype=float) / r
    times = (t0 + dt * (np.arange(n_steps, dtype=float)[:, None] + frac[None, :])).reshape(-1)
    per_reading = _step_bounds(model, root_state, times, bounds, settings.bound_lattice, None)
    return per_reading.reshape(n_steps, r).sum(axis=1)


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

    Iterations run in batches of ``settings.batch_size`` (see the module docstring): each
    batch samples and steers its iterations against the tree as it stands, evaluates all
    their near-node extensions in one model call, then applies them iteration by iteration
    (pruning against the best node so far, adding, and checking the stopping rules after each
    iteration, so the rules and the iteration and node budgets act at the same iteration and
    node as without batching).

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
        InvalidInputError: If the root, bounds, times, budgets or batch size are malformed.
    """
    settings = TreeSettings() if settings is None else settings
    root, b, cand = _check_inputs(root_xyt, bounds, t_end, max_distance, settings, candidate_xy)
    start = clock()
    ric = (RICRule(settings.ric_threshold, settings.ric_window)
           if settings.ric_threshold is not None else None)
    criteria = StoppingCriteria(
        settings.max_iterations, settings.max_wall_time, settings.variance_threshold, ric,
        min_depth=settings.min_plan_depth, max_nodes=settings.max_nodes,
    )
    grower = _Grower(model, root, b, float(t_end), rng, settings, float(max_distance), cand,
                     is_valid, ric, node_filter)
    iterations = 0
    while True:
        todo = min(settings.batch_size, settings.max_iterations - iterations)
        plans = grower.plan(todo)
        batches = grower.evaluate(plans) if plans else [[]]
        for j, children in enumerate(batches):
            iterations += 1
            grower.since_added += 1
            grower.apply(children, settings.max_nodes)
            grower.prune_hopeless()  # so that "budget" sees the true open set
            reason = criteria.reason(grower.progress(iterations, clock() - start))
            if reason is not None:
                for later in batches[j + 1 :]:
                    for _, _, _, state in later:
                        model.release(state)
                return grower.result(reason, iterations, clock() - start)
