"""Receding-horizon survey executor that any waypoint source can drive.

Booth & Carpin, Sec. "Problem Formulation" and "Path selection and planning": the vehicle
alternates planning and execution, executing 2-3 waypoints per planning interval (paper:
replanning every 10 time units, one sample every 5), adding the samples taken to the map and
replanning, until the distance budget ``B`` or the mission time ``t_max`` runs out (paper:
100 time units). This module is what the planner node and the simulated executor share: the
state a :class:`WaypointSource` plans from, the checks of its waypoints ``(x, y, t)`` and the
records of a survey; the simulated loop itself is
:func:`stipp_planner.simulation.simulated_survey.run_survey`.
Sources may expose a ``last_report`` attribute (:class:`PlanReport`) with their planning
statistics (tree size, stop reason, gain, predicted variance), which the executor records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = [
    "PlanReport",
    "ReplanRecord",
    "SurveyResult",
    "SurveyState",
    "WaypointSource",
    "check_waypoints",
    "describe_stop",
]

_EPS = 1e-9


@dataclass(frozen=True)
class SurveyState:
    """What a planner sees at a replanning instant.

    Attributes:
        x: Vehicle position x [map units].
        y: Vehicle position y [map units].
        t: Current time [time units] (a sampling instant).
        samples_X: Sample locations and times ``(x, y, t)`` so far, shape ``(n, 3)``.
        samples_y: Measured values, shape ``(n,)``.
        path_length: Distance travelled so far [map units].
        remaining_distance: Distance budget left [map units] (``inf`` without a budget).
        t_max: Mission end time [time units].
        bounds: Domain ``(xmin, xmax, ymin, ymax)`` [map units].
    """

    x: float
    y: float
    t: float
    samples_X: np.ndarray
    samples_y: np.ndarray
    path_length: float
    remaining_distance: float
    t_max: float
    bounds: tuple[float, float, float, float]


@dataclass(frozen=True)
class PlanReport:
    """Statistics of one planning call, published by a source as ``last_report``.

    Attributes:
        tree_size: Nodes in the planning tree (``None`` for sources without a tree).
        iterations: Tree iterations.
        stop_reason: Which stopping rule ended the growth.
        gain: Information gain of the selected path vs the current map [nats].
        predicted_variance: Predicted mean posterior variance after the selected path.
        pruned: Nodes removed by branch and bound.
        tree_wall_time: Wall time of the tree growth alone [s].
        hyperparameters: Hyperparameters used for planning (adaptive planners), as a dict.
    """

    tree_size: int | None = None
    iterations: int | None = None
    stop_reason: str | None = None
    gain: float | None = None
    predicted_variance: float | None = None
    pruned: int | None = None
    tree_wall_time: float | None = None
    hyperparameters: dict[str, float | str] | None = None


@dataclass(frozen=True)
class ReplanRecord:
    """One replanning step of a survey.

    Attributes:
        t: Time of the planning call [time units].
        x: Vehicle x at the call [map units].
        y: Vehicle y at the call [map units].
        n_samples: Samples available to the planner.
        wall_time: Wall time of ``plan()`` [s].
        waypoints: The plan, shape ``(k, 3)``.
        report: The source's :class:`PlanReport`, if it publishes one.
    """

    t: float
    x: float
    y: float
    n_samples: int
    wall_time: float
    waypoints: np.ndarray
    report: PlanReport | None


@dataclass
class SurveyResult:
    """Outcome of a survey.

    Attributes:
        planner: Name of the waypoint source.
        samples_X: Sample locations and times ``(x, y, t)``, shape ``(n, 3)``.
        samples_y: Measured values, shape ``(n,)``.
        noise_variance: Sensor noise variance of the samples.
        path: Vehicle positions ``(x, y, t)`` at every sample, shape ``(n, 3)``.
        path_length: Distance travelled [map units].
        replans: One record per planning call.
        stop: Why the survey ended: ``"t_max"``, ``"distance_budget"`` or ``"no_plan"``.
        routed: Whether the waypoint source routed a coverage pattern around land.
    """

    planner: str
    samples_X: np.ndarray
    samples_y: np.ndarray
    noise_variance: float
    path: np.ndarray
    path_length: float
    replans: list[ReplanRecord] = field(default_factory=list)
    stop: str = "t_max"
    routed: bool = False

    @property
    def n_observations(self) -> int:
        """Number of samples taken."""
        return int(self.samples_y.shape[0])


@runtime_checkable
class WaypointSource(Protocol):
    """Anything that plans waypoints: the informed planners and the coverage baselines.

    Attributes:
        name: Planner name (``"IIG-ST"``, ``"IIG"``, ``"circle"``, ...).
    """

    name: str

    def plan(self, state: SurveyState) -> np.ndarray:
        """Waypoints ``(x, y, t)`` after ``state.t``, shape ``(k, 3)``, times increasing."""
        ...


def check_waypoints(
    waypoints: np.ndarray, state: SurveyState, max_speed: float, *, name: str = "planner"
) -> np.ndarray:
    """Validate a plan: finite, in time order after ``state.t``, within speed and ``t_max``.

    Args:
        waypoints: Plan, shape ``(k, 3)``.
        state: State the plan was made from.
        max_speed: Vehicle speed limit [map units / time unit].
        name: Planner name for the error message.

    Returns:
        The waypoints as a float array of shape ``(k, 3)``.

    Raises:
        InvalidInputError: If the plan goes back in time, beyond ``t_max``, or faster than
            ``max_speed``.
    """
    wp = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(wp)):
        raise InvalidInputError(f"{name} returned non-finite waypoints")
    if wp.shape[0] == 0:
        return wp
    times = np.concatenate([[state.t], wp[:, 2]])
    dts = np.diff(times)
    if np.any(dts <= 0):
        raise InvalidInputError(
            f"{name} returned waypoints that do not move forward in time: times {wp[:, 2]} "
            f"after t={state.t}"
        )
    if wp[-1, 2] > state.t_max + _EPS * max(1.0, state.t_max):
        raise InvalidInputError(
            f"{name} returned a waypoint at t={wp[-1, 2]} beyond t_max={state.t_max}"
        )
    xy = np.vstack([[state.x, state.y], wp[:, :2]])
    speeds = np.hypot(*np.diff(xy, axis=0).T) / dts
    if np.any(speeds > max_speed * (1.0 + 1e-6)):
        raise InvalidInputError(
            f"{name} returned a leg at speed {speeds.max():.3f} > max_speed {max_speed}"
        )
    return wp


def describe_stop(result: SurveyResult) -> str:
    """Why the survey ended, in words (empty when it ran to ``t_max``)."""
    if result.stop == "t_max":
        return ""
    last = result.replans[-1] if result.replans else None
    where = "" if last is None else f" at t = {last.t:g} ({last.x:.2f}, {last.y:.2f})"
    if result.stop == "no_plan":
        rep = last.report if last is not None else None
        tree = "" if rep is None or rep.tree_size is None else (
            f"; the tree had {rep.tree_size} node(s) after {rep.iterations} iteration(s)")
        return (f"no plan found{where}{tree}: every reachable position was outside the domain, "
                f"on land or within the land buffer, or beyond t_max; after "
                f"{result.n_observations} sample(s). Try a start farther from land "
                f"or a higher speed")
    if result.stop == "distance_budget":
        return (f"the distance budget ran out{where} after {result.n_observations} sample(s) "
                f"and {result.path_length:.1f} map units")
    return result.stop
