"""The simulated receding-horizon survey: a planner, the simulator's vehicle and sensor, no ROS.

Booth & Carpin, Sec. "Problem Formulation" and "Path selection and planning": the vehicle
alternates planning and execution, executing 2-3 waypoints per planning interval (paper:
replanning every 10 time units, one sample every 5), adding the samples taken to the map and
replanning, until the distance budget ``B`` or the mission time ``t_max`` runs out (paper:
100 time units). :func:`run_survey` implements this loop once for every planner, on a ground
truth of ``stipp_field_sim`` (its :class:`~stipp_field_sim.vehicle.Vehicle` and
:class:`~stipp_field_sim.sensor.PointSensor`): it is the headless runner of the ``survey`` and
``experiments`` commands, and needs the simulator installed, unlike the robot side.
"""

from __future__ import annotations

import time
from importlib.util import find_spec
from typing import Any

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.leg_sensing import sensor_interval
from stipp_planner.planning.receding_horizon import (
    ReplanRecord,
    SurveyResult,
    SurveyState,
    WaypointSource,
    check_waypoints,
)

__all__ = ["run_survey", "simulator_missing"]

_EPS = 1e-9


def simulator_missing(command: str) -> str:
    """Why ``command`` cannot run here ('' if it can): it simulates, and the simulator is absent.

    The robot side of ``stipp_planner`` does not depend on ``stipp_field_sim``; the simulated
    commands check for it first, so a robot's install says what is missing instead of raising
    ``ModuleNotFoundError`` halfway.
    """
    if find_spec("stipp_field_sim") is not None:
        return ""
    return (f"`{command}` simulates its surveys and needs the stipp_field_sim package, which is "
            "not installed (the planner side does not depend on it); build the whole workspace "
            "(colcon build --base-paths src) to use it")


def run_survey(
    source: WaypointSource,
    field_: Any,
    config: PlannerConfig,
    *,
    start: tuple[float, float],
    rng: np.random.Generator,
    sensor_noise_variance: float | None = None,
    t0: float = 0.0,
    clock: object = time.perf_counter,
    sample_interval: float | None = None,
) -> SurveyResult:
    """Run a full receding-horizon survey of ``field_`` driven by ``source``.

    The vehicle takes its first sample at ``start`` and ``t0``; then, until ``t_max`` or the
    distance budget, it asks ``source`` for a plan, executes it for one replanning interval
    (sampling every ``sampling_interval``) and replans with the new samples.

    Args:
        source: The planner.
        field_: Ground-truth field (a ``stipp_field_sim.field.ScalarField``).
        config: Vehicle, mission and timing parameters.
        start: Start position ``(x, y)`` [map units].
        rng: Randomness of the sensor noise.
        sensor_noise_variance: Sensor noise variance; ``config.noise_variance`` if ``None``.
        t0: Start time [time units].
        clock: Wall clock [s] for the planning-time records.
        sample_interval: Time between the vehicle's sensor readings [time units], on its
            legs as at its waypoints (continuous sensing, issue 29); ``None``: the planner's
            ``sample_interval`` with ``sensing: along_legs``, else ``sampling_interval``
            (one reading per waypoint, the paper).

    Returns:
        The samples, the path, its length and one record per planning call.

    Raises:
        InvalidInputError: If the start is outside the domain, ``t0`` is not before
            ``t_max``, or the source returns an invalid plan.
    """
    from stipp_field_sim.sensor import PointSensor
    from stipp_field_sim.vehicle import Budget, Vehicle

    if not t0 < config.t_max:
        raise InvalidInputError(f"t0 ({t0}) must be before t_max ({config.t_max})")
    bounds = tuple(float(b) for b in field_.bounds)
    x0, y0 = float(start[0]), float(start[1])
    if not (bounds[0] <= x0 <= bounds[1] and bounds[2] <= y0 <= bounds[3]):
        raise InvalidInputError(f"start {start} lies outside the domain bounds {bounds}")
    noise = config.noise_variance if sensor_noise_variance is None else sensor_noise_variance
    sensor = PointSensor(field_, noise, rng)
    vehicle = Vehicle(
        x0, y0, t0, config.max_speed, sensor_interval(config, sample_interval),
        Budget(max_distance=config.max_distance, t_max=config.t_max), field=field_,
    )
    samples = [vehicle.measure_here(sensor)]
    replans: list[ReplanRecord] = []
    stop = "t_max"
    while True:
        if vehicle.t >= config.t_max - _EPS * max(1.0, config.t_max):
            stop = "t_max"
            break
        if vehicle.budget_exhausted:
            stop = "distance_budget" if vehicle.remaining_distance <= _EPS else "t_max"
            break
        state = SurveyState(
            x=float(vehicle.x), y=float(vehicle.y), t=float(vehicle.t),
            samples_X=np.array([[s.x, s.y, s.t] for s in samples], dtype=float),
            samples_y=np.array([s.value for s in samples], dtype=float),
            path_length=float(vehicle.path_length),
            remaining_distance=float(vehicle.remaining_distance),
            t_max=config.t_max, bounds=bounds,  # type: ignore[arg-type]
        )
        tic = clock()  # type: ignore[operator]
        waypoints = check_waypoints(source.plan(state), state, config.max_speed,
                                    name=source.name)
        wall = clock() - tic  # type: ignore[operator]
        replans.append(ReplanRecord(
            t=state.t, x=state.x, y=state.y, n_samples=state.samples_y.shape[0],
            wall_time=float(wall), waypoints=waypoints,
            report=getattr(source, "last_report", None),
        ))
        if waypoints.shape[0] == 0:
            stop = "no_plan"
            break
        vehicle.set_waypoints(waypoints)
        t_next = min(state.t + config.replanning_interval, config.t_max)
        samples.extend(vehicle.run_until(t_next, sensor))
    X = np.array([[s.x, s.y, s.t] for s in samples], dtype=float).reshape(-1, 3)
    y = np.array([s.value for s in samples], dtype=float)
    return SurveyResult(
        planner=source.name, samples_X=X, samples_y=y, noise_variance=float(noise),
        path=X.copy(), path_length=float(vehicle.path_length), replans=replans, stop=stop,
    )
