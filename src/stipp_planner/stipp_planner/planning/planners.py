"""The planners behind one interface: IIG-ST, IIG, their adaptive variants and coverage baselines.

Booth & Carpin, Sec. "Informative Planning", "Experimental setting" and "Consequences of the
temporal prior":

* ``"IIG-ST"`` plans with the spatiotemporal kernel (eq. 4: Matérn-3/2 in space x RBF in time).
* ``"IIG"`` is the same planner blind to time: it plans with the purely spatial kernel
  (:meth:`GPHyperparameters.spatial_only`); everything else is identical.
* ``"IIG-ST-adaptive"`` refits the hyperparameters to the samples so far at each replanning,
  warm-started from the previous fit with a bounded number of optimiser iterations (the
  adaptive planning the paper names as the remedy for unrepresentative priors).
* ``"IIG-adaptive"`` is IIG with the same online refit, of its own time-blind model: the
  samples' times are dropped before the fit, so the refit spatial kernel is the one a
  time-blind GP finds (not part of the paper; issue 30's fitted-prior comparison).
* ``"circle"``, ``"lemniscate"`` and ``"lawnmower"`` follow a fixed coverage pattern with a
  path-length and observation budget (paper: 21 observations, 1,610 map units).

Each is a :class:`~stipp_planner.planning.receding_horizon.WaypointSource`;
:func:`make_planner` builds one by name.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from stipp_planner.errors import InvalidInputError, StippError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import COVERAGE_PATTERNS, coverage_waypoints
from stipp_planner.planning.iig_tree import PlanningTree, TreeSettings, grow_tree
from stipp_planner.planning.path_selection import select_path
from stipp_planner.planning.receding_horizon import PlanReport, SurveyState
from stipp_planner.planning.replan_scheduler import nearest_index

if TYPE_CHECKING:
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.gp.hyperparameters import GPHyperparameters
    from stipp_planner.gp.information import VariancePool

__all__ = [
    "INFORMED_PLANNERS",
    "PLANNER_NAMES",
    "CoveragePlanner",
    "TreePlanner",
    "make_planner",
]

#: Informed (tree) planners.
INFORMED_PLANNERS: tuple[str, ...] = ("IIG-ST", "IIG", "IIG-ST-adaptive", "IIG-adaptive")
#: Every planner name :func:`make_planner` accepts.
PLANNER_NAMES: tuple[str, ...] = INFORMED_PLANNERS + COVERAGE_PATTERNS


class TreePlanner:
    """IIG-ST-family planner: grow a tree on the current map, select a path by vote.

    Args:
        name: Name reported in results.
        hyperparameters: Kernel used for planning (IIG passes the spatial-only copy).
        config: Planner configuration.
        rng: Randomness of the tree sampling.
        adaptive: Refit the hyperparameters to the samples at each replanning.
        spatial_only: Plan with the time-blind kernel (IIG).
        grid: Query grid of the information model; by default the config's
            ``grid_nx x grid_ny x grid_nt`` over the domain and ``[0, t_max]``.
        is_valid: Optional ``(x, y) -> bool`` predicate for admissible positions (water).
        fit: Hyperparameter fitting function for the adaptive variant; defaults to
            :func:`stipp_planner.gp.gpytorch_model.fit_hyperparameters`.
        seed: If given, replanning ``k`` (at survey time ``k * replanning_interval``) draws
            from ``np.random.default_rng([seed, k])`` instead of ``rng``: the plan depends
            only on the state and ``k``, so a restarted planner node, the lockstep node graph
            and the headless runner make the same plans.

    Attributes:
        last_report: :class:`PlanReport` of the latest call.
        last_tree: The latest tree (states released), for inspection and plotting.
    """

    def __init__(
        self,
        name: str,
        hyperparameters: GPHyperparameters,
        config: PlannerConfig,
        rng: np.random.Generator,
        *,
        adaptive: bool = False,
        spatial_only: bool = False,
        grid: QueryGrid | None = None,
        is_valid: Callable[[float, float], bool] | None = None,
        fit: Callable[..., GPHyperparameters] | None = None,
        seed: int | None = None,
    ) -> None:
        self.name = name
        self.seed = seed
        self.hyperparameters = hyperparameters
        self.refit_failures = 0  # IIG-ST-adaptive refits that failed (last good kept)
        self.config = config
        self.rng = rng
        self.adaptive = adaptive
        self.grid = grid
        self.is_valid = is_valid
        self._fit = fit
        self.spatial_only = spatial_only
        self.last_report: PlanReport | None = None
        self.last_tree: PlanningTree | None = None
        #: Open-ended missions: the query grid spans [t - query_window, t + planning_horizon]
        #: around each replanning instant instead of [0, t_max] (None: the fixed grid).
        self.query_window: float | None = None
        #: Re-plans of one instant after a rejected plan (0: the first plan).
        self.attempt = 0
        #: Wall clock of the max_wall_time cap [s]; a node may substitute one that jumps ahead
        #: to end a plan early (shutdown).
        self.clock: Callable[[], float] = time.perf_counter
        self._variance_pool: VariancePool | None = None

    def planning_hyperparameters(self) -> GPHyperparameters:
        """Hyperparameters the information model uses (time-blind for IIG)."""
        hyper = self.hyperparameters
        return hyper.spatial_only() if self.spatial_only else hyper

    def _grid_for(self, state: SurveyState) -> QueryGrid:
        from stipp_planner.gp.grid import QueryGrid

        cfg = self.config
        if self.query_window is not None or not math.isfinite(state.t_max):
            # Sliding with the current time, so an open-ended mission keeps today's grid size.
            window = cfg.planning_horizon if self.query_window is None else self.query_window
            return QueryGrid.regular(
                bounds=state.bounds,
                t_range=(max(state.t - window, 0.0), state.t + cfg.planning_horizon),
                nx=cfg.grid_nx, ny=cfg.grid_ny, nt=cfg.grid_nt,
            )
        if self.grid is None:
            self.grid = QueryGrid.regular(
                bounds=state.bounds, t_range=(0.0, state.t_max),
                nx=cfg.grid_nx, ny=cfg.grid_ny, nt=cfg.grid_nt,
            )
        return self.grid

    def _bounded(self, state: SurveyState) -> SurveyState:
        """The state with the past observations this plan uses (long-mission bound)."""
        from stipp_planner.gp.bounded import temporal_window
        from stipp_planner.planning.sample_window import planning_samples

        cfg = self.config
        eps = cfg.planning_window_epsilon
        window = (temporal_window(self.planning_hyperparameters(), eps) if eps > 0
                  else math.inf)
        X, y = planning_samples(state.samples_X, state.samples_y,  # noqa: N806
                                cfg.max_planning_samples, window)
        if X is state.samples_X:
            return state
        return dataclasses.replace(state, samples_X=X, samples_y=y)

    def _refit(self, state: SurveyState) -> None:
        if state.samples_y.shape[0] < max(self.config.adaptive_min_samples, 2):
            return
        fit = self._fit
        if fit is None:
            from stipp_planner.gp.gpytorch_model import fit_hyperparameters as fit
        X = state.samples_X  # noqa: N806
        if self.spatial_only:
            # The time-blind model's own fit: every sample at one time (the temporal kernel
            # is then 1 between all of them and the fit moves only the spatial part).
            X = np.column_stack([X[:, :2], np.zeros(X.shape[0])])  # noqa: N806
        try:
            self.hyperparameters = fit(
                X, state.samples_y, init=self.hyperparameters,
                iterations=self.config.adaptive_iterations,
            )
        except (StippError, ArithmeticError, ValueError, RuntimeError) as exc:
            # GPyTorch's NotPSDError is a RuntimeError: plan with the last good kernel.
            self.refit_failures += 1
            warnings.warn(f"{self.name} refit failed ({type(exc).__name__}: {exc}); "
                          "planning with the previous hyperparameters", RuntimeWarning,
                          stacklevel=2)

    def tree_settings(self, hyper: GPHyperparameters) -> TreeSettings:
        """Growth settings for a plan under ``hyper``.

        The variance threshold is a fraction of the prior variance (paper: 0.15 with
        outputscale 1), so a refit that shrinks the outputscale cannot meet it with an
        uninformed map.
        """
        settings = TreeSettings.from_config(self.config)
        if settings.variance_threshold is None:
            return settings
        return dataclasses.replace(
            settings, variance_threshold=settings.variance_threshold * hyper.outputscale)

    def _select(self, tree: PlanningTree) -> list[int]:
        return select_path(tree.parents, tree.information,
                           length_fraction=self.config.path_length_fraction,
                           similarity=self.config.path_similarity)

    def plan(
        self,
        state: SurveyState,
        *,
        pending_X: np.ndarray | None = None,  # noqa: N803
        node_filter: Callable[[float, float, float], bool] | None = None,
    ) -> np.ndarray:
        """Plan waypoints from ``state`` (see :class:`~.receding_horizon.WaypointSource`).

        Args:
            state: What the planner sees.
            pending_X: Pending observations ``(p, 3)`` without values (other vehicles'
                planned samples, :mod:`~stipp_planner.simulation.fleet`): the information
                model is conditioned on them as on past samples.
            node_filter: Predicate ``(x, y, t) -> bool`` on tree nodes (see
                :func:`~stipp_planner.planning.iig_tree.grow_tree`).

        Returns:
            Waypoints ``(x, y, t)`` of the selected path without its root, shape ``(k, 3)``.
        """
        from stipp_planner.gp.information import InformationModel, VariancePool

        cfg = self.config
        if self.seed is not None:
            k = nearest_index(state.t, cfg.replanning_interval)
            key = [self.seed, k] + ([self.attempt] if self.attempt else [])
            self.rng = np.random.default_rng(key)
        state = self._bounded(state)
        if self.adaptive:
            self._refit(state)
        hyper = self.planning_hyperparameters()
        grid = self._grid_for(state)
        # One pool of grid buffers for every call on this grid shape: a replanning call
        # reuses the pages of the last tree instead of faulting in fresh memory per node.
        shape = (grid.nt, grid.n_spatial)
        if self._variance_pool is None or (self._variance_pool.nt,
                                           self._variance_pool.ns) != shape:
            self._variance_pool = VariancePool(*shape)
        model = InformationModel(
            hyper, state.samples_X, grid, backend=cfg.backend,
            noise_variance=hyper.noise_variance, pending_X=pending_X,
            variance_pool=self._variance_pool,
        )
        t_end = min(state.t + cfg.planning_horizon, state.t_max)
        # A map that already meets the variance or RIC rule ends the need for information,
        # not the plan: the rules may stop the tree only once a branch covers the
        # replanning interval.
        wanted = min(cfg.steps_per_replan,
                     int(np.floor((t_end - state.t) / cfg.sampling_interval + 1e-9)))
        settings = dataclasses.replace(self.tree_settings(hyper), min_plan_depth=wanted)
        tree = grow_tree(
            model, (state.x, state.y, state.t), bounds=state.bounds, t_end=t_end, rng=self.rng,
            settings=settings, max_distance=state.remaining_distance,
            is_valid=self.is_valid, clock=self.clock, node_filter=node_filter,
        )
        path = self._select(tree)
        leaf = path[-1]
        self.last_report = PlanReport(
            tree_size=tree.size, iterations=tree.iterations, stop_reason=tree.stop_reason,
            gain=float(tree.information[leaf]),
            predicted_variance=float(tree.mean_variance[leaf]), pruned=tree.pruned,
            tree_wall_time=tree.wall_time,
            hyperparameters=_hyper_dict(self.hyperparameters) if self.adaptive else None,
        )
        waypoints = tree.waypoints(path)
        tree.release(model)
        self.last_tree = tree
        return waypoints


def _hyper_dict(hyper: Any) -> dict[str, float | str]:
    if dataclasses.is_dataclass(hyper):
        return {k: v for k, v in dataclasses.asdict(hyper).items()
                if isinstance(v, (int, float, str))}
    return {}


class CoveragePlanner:
    """Fixed coverage pattern: hands out the pre-computed waypoints still ahead in time.

    Args:
        name: Pattern name.
        waypoints: The whole survey ``(x, y, t)``, shape ``(n, 3)``, the first being the start.

    Raises:
        InvalidInputError: If the waypoints are not a non-empty ``(n, 3)`` array in time order.
    """

    def __init__(self, name: str, waypoints: np.ndarray) -> None:
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] == 0:
            raise InvalidInputError(f"waypoints must have shape (n >= 1, 3), got {wp.shape}")
        if np.any(np.diff(wp[:, 2]) <= 0):
            raise InvalidInputError("coverage waypoints must be in increasing time order")
        self.name = name
        self.waypoints = wp
        self.last_report: PlanReport | None = None
        #: Whether the pattern was routed around land (pass-through waypoints between samples).
        self.routed = False

    @property
    def start(self) -> tuple[float, float]:
        """Start position of the pattern ``(x, y)`` [map units]."""
        return float(self.waypoints[0, 0]), float(self.waypoints[0, 1])

    @property
    def start_time(self) -> float:
        """Time of the first waypoint [time units]."""
        return float(self.waypoints[0, 2])

    def plan(self, state: SurveyState) -> np.ndarray:
        """The pattern's waypoints after ``state.t`` and up to ``state.t_max``."""
        eps = 1e-9 * max(1.0, abs(state.t))
        wp = self.waypoints
        keep = (wp[:, 2] > state.t + eps) & (wp[:, 2] <= state.t_max + eps)
        self.last_report = PlanReport()
        return wp[keep].copy()

    @classmethod
    def from_budget(
        cls,
        pattern: str,
        bounds: tuple[float, float, float, float],
        config: PlannerConfig,
        *,
        n_observations: int | None = None,
        path_length: float | None = None,
        t0: float = 0.0,
        is_valid: Callable[[float, float], bool] | None = None,
    ) -> CoveragePlanner:
        """A coverage planner with the config's (or the given) observation and length budget.

        With ``is_valid`` (a water predicate), a pattern whose legs would cross land is routed
        around it (:func:`~stipp_planner.planning.coverage.route_around_land`); then
        :attr:`routed` is True.

        Raises:
            InvalidInputError: If the pattern is unknown or the budget infeasible at the
                vehicle's speed.
        """
        wp = coverage_waypoints(
            pattern, bounds,
            config.coverage_observations if n_observations is None else n_observations,
            config.coverage_path_length if path_length is None else path_length,
            t0=t0, sampling_interval=config.sampling_interval, max_step=config.step_length,
            is_safe=is_valid,
        )
        planner = cls(pattern, wp)
        n_obs = config.coverage_observations if n_observations is None else n_observations
        planner.routed = wp.shape[0] != n_obs
        return planner


def make_planner(
    name: str,
    config: PlannerConfig,
    rng: np.random.Generator,
    *,
    bounds: tuple[float, float, float, float],
    hyperparameters: GPHyperparameters | None = None,
    grid: QueryGrid | None = None,
    is_valid: Callable[[float, float], bool] | None = None,
    t0: float = 0.0,
    seed: int | None = None,
) -> TreePlanner | CoveragePlanner:
    """Build a planner by name.

    Args:
        name: One of :data:`PLANNER_NAMES`.
        config: Planner configuration.
        rng: Randomness of the tree planners (unused by coverage).
        bounds: Survey domain ``(xmin, xmax, ymin, ymax)`` [map units].
        hyperparameters: Planning kernel; ``config.hyperparameters()`` if ``None``.
        grid: Query grid for the information model (tree planners).
        is_valid: Admissible-position predicate (tree planners; coverage patterns are
            routed around the positions it rejects).
        t0: Start time of the coverage pattern [time units].
        seed: Per-replanning seeding of the tree planners (see :class:`TreePlanner`).

    Returns:
        The planner.

    Raises:
        InvalidInputError: If the name is unknown.
    """
    if name in COVERAGE_PATTERNS:
        return CoveragePlanner.from_budget(name, bounds, config, t0=t0, is_valid=is_valid)
    if name not in INFORMED_PLANNERS:
        raise InvalidInputError(f"planner must be one of {list(PLANNER_NAMES)}, got {name!r}")
    hyper = config.hyperparameters() if hyperparameters is None else hyperparameters
    planner = TreePlanner(
        name, hyper, config, rng, adaptive=name.endswith("-adaptive"),
        spatial_only=name in ("IIG", "IIG-adaptive"), grid=grid, is_valid=is_valid, seed=seed,
    )
    return planner
