r"""Fleet receding-horizon survey: N vehicles, one spatiotemporal map, coordinated IIG-ST.

Multi-robot extension of Booth & Carpin (Sec. "Conclusions": multi-robot surveys are the named
next step; Sec. "Problem Formulation" and "Path selection and planning" for the single-vehicle
loop, which :func:`survey_loop` is for any number of vehicles:
:func:`~stipp_planner.simulation.simulated_survey.run_survey` is this loop with one vehicle).

Model. All vehicles' samples go into one posterior: at every replanning instant each planner
sees the samples of the whole fleet (``SurveyState.samples_X``, in time order and vehicle order
within an instant, as the planner nodes of a graph survey keep them), its own position and
budget.

Coordination (``"sequential"``). The vehicles replan in a fixed order (vehicle 0 first) at the
same instant (sequential greedy allocation). Vehicle ``i`` conditions its information model on
the other vehicles' *current* plans as pending observations: the plans made already in this
round by vehicles ``0 .. i-1`` and the previous round's plans of vehicles ``i+1 .. N-1``, only
their points after the current time. A GP's posterior variance, and so the information gain
(eq. 10), does not depend on the observed values, so pending points enter as extra rows of the
past inputs ``X`` without values (``InformationModel(pending_X=...)``): a vehicle's gain counts
only what the others will not already learn. Each planner draws from its own seeded generator
(``TreePlanner(seed=...)``), so a round is deterministic given the seed. The same plans also
give the minimum separation (:class:`~stipp_planner.planning.separation.SeparationRule`):
candidate nodes closer than ``min_separation`` to another vehicle's planned position at the
same time are invalid.

``"independent"`` (the baseline): no plans are exchanged; each planner conditions on the fleet's
samples only and no separation is enforced (a vehicle knows nothing of the others' intentions).

Execution is in lockstep: after the round every vehicle executes its plan for one replanning
interval, sampling every sampling interval (vehicle 0 first, then 1, ...; the sensor noise is
drawn in that order). A vehicle that finds no plan or runs out of distance stops; the others go
on. With ``N = 1`` this is the single-vehicle survey (``run_survey``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

# The simulator places the vehicles of a graph survey by the same rule (field_sim robots:=N).
from stipp_field_sim.fleet_starts import circle_starts
from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.fleet_rules import COORDINATIONS, pending_points, plan_one
from stipp_planner.planning.receding_horizon import (
    ReplanRecord,
    SurveyResult,
    SurveyState,
    WaypointSource,
    check_waypoints,
)
from stipp_planner.planning.separation import SeparationRule

if TYPE_CHECKING:
    from stipp_field_sim.field import ScalarField

__all__ = [
    "COORDINATIONS",
    "FleetResult",
    "RoundRecord",
    "circle_starts",
    "plan_one",
    "plan_round",
    "survey_loop",
]

_EPS = 1e-9


@dataclass(frozen=True)
class RoundRecord:
    """One replanning round of the fleet.

    Attributes:
        t: Time of the round [time units].
        wall_time: Wall time of all planning calls of the round, in order [s].
        vehicle_wall_times: Wall time of each vehicle's call [s] (``nan`` if it had stopped).
    """

    t: float
    wall_time: float
    vehicle_wall_times: tuple[float, ...]


@dataclass
class FleetResult:
    """Outcome of a fleet survey.

    Attributes:
        planner: Planner name.
        coordination: ``"sequential"`` or ``"independent"``.
        vehicles: One :class:`SurveyResult` per vehicle (its own samples, path, replans, stop).
        samples_X: Every vehicle's samples ``(x, y, t)`` in the order the map received them,
            shape ``(n, 3)``.
        samples_y: Their values, shape ``(n,)``.
        vehicle_of_sample: Vehicle index of each sample, shape ``(n,)``.
        noise_variance: Sensor noise variance.
        rounds: One record per replanning round.
        min_separation: Separation the coordinated planners respected [map units].
    """

    planner: str
    coordination: str
    vehicles: list[SurveyResult]
    samples_X: np.ndarray
    samples_y: np.ndarray
    vehicle_of_sample: np.ndarray
    noise_variance: float
    rounds: list[RoundRecord] = field(default_factory=list)
    min_separation: float = 0.0

    @property
    def n_observations(self) -> int:
        """Samples of the whole fleet."""
        return int(self.samples_y.shape[0])

    @property
    def path_length(self) -> float:
        """Distance travelled by the whole fleet [map units]."""
        return float(sum(v.path_length for v in self.vehicles))

    @property
    def stop(self) -> str:
        """``"t_max"`` if any vehicle surveyed to the end, else the first vehicle's stop."""
        stops = [v.stop for v in self.vehicles]
        return "t_max" if "t_max" in stops else stops[0]

    def as_survey_result(self) -> SurveyResult:
        """The pooled samples as one :class:`SurveyResult` (for the final-map metrics)."""
        return SurveyResult(
            planner=self.planner, samples_X=self.samples_X, samples_y=self.samples_y,
            noise_variance=self.noise_variance, path=self.samples_X.copy(),
            path_length=self.path_length, stop=self.stop,
        )


def _plans_of_others(plans: list[np.ndarray], i: int, t: float) -> np.ndarray:
    return pending_points(plans, i, t)


def plan_round(
    sources: Sequence[WaypointSource],
    states: Sequence[SurveyState | None],
    plans: list[np.ndarray],
    max_speed: float,
    *,
    coordination: str = "sequential",
    min_separation: float = 0.0,
    clock: object = time.perf_counter,
) -> list[ReplanRecord | None]:
    """One replanning instant of the fleet: every vehicle plans, in order (module docstring).

    Args:
        sources: One planner per vehicle, in the replanning order.
        states: What each vehicle's planner sees (``None``: the vehicle has stopped).
        plans: Each vehicle's current plan ``(k_i, 3)``; updated in place with the new plans
            (a stopped vehicle's plan is emptied).
        max_speed: Vehicle speed limit [map units / time unit] for the plan check.
        coordination: ``"sequential"`` or ``"independent"``.
        min_separation: [map units], sequential only.
        clock: Wall clock [s].

    Returns:
        One record per vehicle (``None`` for a stopped one).

    Raises:
        InvalidInputError: If a planner returns an invalid plan.
    """
    coordinated = coordination == "sequential" and len(sources) > 1
    out: list[ReplanRecord | None] = []
    for i, (source, state) in enumerate(zip(sources, states, strict=True)):
        if state is None:
            plans[i] = np.zeros((0, 3))
            out.append(None)
            continue
        pending = rule = None
        if coordinated:
            others = _plans_of_others(plans, i, state.t)
            if others.shape[0]:
                pending = others
                if min_separation > 0.0:
                    rule = SeparationRule(others, min_separation)
        tic = clock()  # type: ignore[operator]
        wp = check_waypoints(plan_one(source, state, pending, rule), state, max_speed,
                             name=source.name)
        wall = float(clock() - tic)  # type: ignore[operator]
        out.append(ReplanRecord(
            t=state.t, x=state.x, y=state.y, n_samples=state.samples_y.shape[0],
            wall_time=wall, waypoints=wp, report=getattr(source, "last_report", None),
        ))
        plans[i] = wp
    return out

def sensor_interval(config: PlannerConfig, sample_interval: float | None = None) -> float:
    """Time between the simulated vehicle's readings [time units].

    Args:
        config: The planner's configuration.
        sample_interval: An explicit rate (e.g. every arm of an experiment senses along its
            legs, whatever its planner counts); ``None``: the configuration's.

    Raises:
        InvalidInputError: If the rate is not a positive finite number, or ``None`` with
            ``sample_spacing``: the simulated sensor reads at a fixed rate in time.
    """
    if sample_interval is not None:
        if not (isinstance(sample_interval, (int, float)) and 0 < sample_interval < math.inf):
            raise InvalidInputError(
                f"sample_interval must be a positive finite time, got {sample_interval!r}")
        return float(sample_interval)
    if config.sensing != "along_legs":
        return config.sampling_interval
    if config.sample_interval > 0:
        return config.sample_interval
    raise InvalidInputError(
        "the simulated vehicle's sensor reads at a fixed rate in time; with sensing: "
        f"along_legs and sample_spacing={config.sample_spacing} give it a sample_interval")



def survey_loop(
    sources: Sequence[WaypointSource],
    field_: ScalarField,
    config: PlannerConfig,
    *,
    starts: ArrayLike,
    rng: np.random.Generator,
    coordination: str = "sequential",
    min_separation: float = 0.0,
    sensor_noise_variance: float | None = None,
    t0: float = 0.0,
    clock: object = time.perf_counter,
    sample_interval: float | None = None,
) -> FleetResult:
    """The headless receding-horizon survey of ``field_``: one vehicle per source, N >= 1.

    Booth & Carpin, Sec. "Problem Formulation" and "Path selection and planning": each vehicle
    takes its first sample at its start and ``t0``; then, until ``t_max`` or its distance
    budget, the planners plan in order (the module docstring), every vehicle executes its plan
    for one replanning interval (sampling every ``sampling_interval``) and they replan with the
    new samples. The one loop of the headless surveys: ``run_survey`` is it with N = 1.

    Args:
        sources: One planner per vehicle, in the replanning order (vehicle 0 first). Tree
            planners should each have their own ``seed`` for a deterministic survey.
        field_: Ground-truth field.
        config: Vehicle, mission and timing parameters (the same for every vehicle).
        starts: Start positions ``(x, y)``, shape ``(N, 2)`` [map units] (e.g.
            :func:`circle_starts`).
        rng: Randomness of the sensor noise (one sensor for the fleet).
        coordination: ``"sequential"`` (plans exchanged, pending observations, separation)
            or ``"independent"``.
        min_separation: Separation at the same sampling instant [map units]; sequential only.
        sensor_noise_variance: Sensor noise variance; ``config.noise_variance`` if ``None``.
        t0: Start time [time units].
        clock: Wall clock [s] for the planning-time records.
        sample_interval: Time between each vehicle's sensor readings [time units] (continuous
            sensing, issue 29); ``None``: :func:`sensor_interval` of ``config``.

    Returns:
        The fleet's samples, one :class:`SurveyResult` per vehicle and one record per round.

    Raises:
        InvalidInputError: On no sources, a starts array not of shape ``(N, 2)``, a start outside
            the domain, an unknown coordination, a negative separation, ``t0`` not before
            ``t_max`` or an invalid plan.
    """
    from stipp_field_sim.sensor import PointSensor
    from stipp_field_sim.vehicle import Budget, Vehicle

    n = len(sources)
    if n < 1:
        raise InvalidInputError("survey_loop: expected at least one planner, received 0")
    if coordination not in COORDINATIONS:
        raise InvalidInputError(
            f"survey_loop: expected coordination in {list(COORDINATIONS)}, received "
            f"{coordination!r}")
    if not (math.isfinite(min_separation) and min_separation >= 0.0):
        raise InvalidInputError(
            f"survey_loop: expected min_separation >= 0, received {min_separation!r}")
    xy0 = np.asarray(starts, dtype=float)
    if xy0.shape != (n, 2) or not np.all(np.isfinite(xy0)):
        raise InvalidInputError(
            f"survey_loop: expected finite starts of shape ({n}, 2), received "
            f"{xy0.shape}")
    if not t0 < config.t_max:
        raise InvalidInputError(f"t0 ({t0}) must be before t_max ({config.t_max})")
    bounds = tuple(float(b) for b in field_.bounds)
    for x0, y0 in xy0:
        if not (bounds[0] <= x0 <= bounds[1] and bounds[2] <= y0 <= bounds[3]):
            raise InvalidInputError(
                f"start ({x0}, {y0}) lies outside the domain bounds {bounds}")
    noise = config.noise_variance if sensor_noise_variance is None else sensor_noise_variance
    sensor = PointSensor(field_, noise, rng)
    vehicles = [
        Vehicle(float(x0), float(y0), t0, config.max_speed,
                sensor_interval(config, sample_interval),
                Budget(max_distance=config.max_distance, t_max=config.t_max), field=field_)
        for x0, y0 in xy0
    ]
    own: list[list] = [[] for _ in range(n)]
    pooled: list = []
    owner: list[int] = []

    def take(i: int, new: list) -> None:
        own[i].extend(new)
        pooled.extend(new)
        owner.extend([i] * len(new))

    for i, v in enumerate(vehicles):
        take(i, [v.measure_here(sensor)])
    plans = [np.zeros((0, 3)) for _ in range(n)]
    replans: list[list[ReplanRecord]] = [[] for _ in range(n)]
    stops: list[str | None] = [None] * n
    rounds: list[RoundRecord] = []
    coordinated = coordination == "sequential"
    t = float(t0)
    tol = _EPS * max(1.0, config.t_max)
    while True:
        if t >= config.t_max - tol:  # the mission's end, whatever distance is left
            break
        for i, v in enumerate(vehicles):
            if stops[i] is None and v.budget_exhausted:
                stops[i] = "distance_budget" if v.remaining_distance <= _EPS else "t_max"
        if all(s is not None for s in stops):
            break
        # The planners see the samples in time order, vehicle order within an instant: the
        # order a planner node of the graph keeps them in, whatever order they arrived in.
        order = np.lexsort((np.asarray(owner), np.array([s.t for s in pooled])))
        samples_X = np.array([[pooled[j].x, pooled[j].y, pooled[j].t] for j in order],
                             dtype=float)
        samples_y = np.array([pooled[j].value for j in order], dtype=float)
        states = [None if stops[i] is not None else SurveyState(
            x=float(v.x), y=float(v.y), t=float(v.t), samples_X=samples_X,
            samples_y=samples_y, path_length=float(v.path_length),
            remaining_distance=float(v.remaining_distance), t_max=config.t_max,
            bounds=bounds,  # type: ignore[arg-type]
        ) for i, v in enumerate(vehicles)]
        round_tic = clock()  # type: ignore[operator]
        records = plan_round(sources, states, plans, config.max_speed,
                             coordination=coordination, min_separation=min_separation,
                             clock=clock)
        walls = [math.nan] * n
        for i, rec in enumerate(records):
            if rec is None:
                continue
            replans[i].append(rec)
            walls[i] = rec.wall_time
            if rec.waypoints.shape[0] == 0:
                stops[i] = "no_plan"
        rounds.append(RoundRecord(t=t, wall_time=float(clock() - round_tic),  # type: ignore[operator]
                                  vehicle_wall_times=tuple(walls)))
        t_next = min(t + config.replanning_interval, config.t_max)
        for i, v in enumerate(vehicles):
            if stops[i] is None:
                v.set_waypoints(plans[i])
                take(i, v.run_until(t_next, sensor))
        t = t_next
    results = []
    for i, v in enumerate(vehicles):
        X = np.array([[s.x, s.y, s.t] for s in own[i]], dtype=float).reshape(-1, 3)  # noqa: N806
        results.append(SurveyResult(
            planner=sources[i].name, samples_X=X,
            samples_y=np.array([s.value for s in own[i]], dtype=float),
            noise_variance=float(noise),
            path=X.copy(), path_length=float(v.path_length), replans=replans[i],
            stop=stops[i] or "t_max",
        ))
    return FleetResult(
        planner=sources[0].name, coordination=coordination, vehicles=results,
        samples_X=np.array([[s.x, s.y, s.t] for s in pooled], dtype=float).reshape(-1, 3),
        samples_y=np.array([s.value for s in pooled], dtype=float),
        vehicle_of_sample=np.asarray(owner, dtype=np.int64), noise_variance=float(noise),
        rounds=rounds, min_separation=float(min_separation) if coordinated else 0.0,
    )
