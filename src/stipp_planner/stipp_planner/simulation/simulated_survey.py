"""The simulated receding-horizon survey: a planner, the simulator's vehicle and sensor, no ROS.

Booth & Carpin, Sec. "Problem Formulation" and "Path selection and planning": the vehicle
alternates planning and execution, executing 2-3 waypoints per planning interval (paper:
replanning every 10 time units, one sample every 5), adding the samples taken to the map and
replanning, until the distance budget ``B`` or the mission time ``t_max`` runs out (paper:
100 time units). :func:`run_survey` runs it for one vehicle and any planner, on a ground truth
of ``stipp_field_sim`` (its :class:`~stipp_field_sim.vehicle.Vehicle` and
:class:`~stipp_field_sim.sensor.PointSensor`): it is the headless runner of the ``survey`` and
``experiments`` commands, and needs the simulator installed, unlike the robot side. The loop
itself is :func:`~stipp_planner.simulation.fleet.survey_loop` (N >= 1 vehicles), with N = 1.
"""

from __future__ import annotations

import time
from importlib.util import find_spec
from typing import Any

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.receding_horizon import (
    SurveyResult,
    WaypointSource,
)

__all__ = ["START_WORDING", "run_survey", "simulator_missing"]

#: How ``survey`` words a start error (``stipp_field_sim.worlds.place_start``'s ``unit`` and
#: ``hint``): map in km, the ``--start-xy`` flag.
START_WORDING: dict[str, str] = {"unit": " km", "hint": "--start-xy {x:.2f} {y:.2f}"}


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
    from stipp_planner.simulation.fleet import survey_loop

    bounds = tuple(float(b) for b in field_.bounds)
    x0, y0 = float(start[0]), float(start[1])
    if not (bounds[0] <= x0 <= bounds[1] and bounds[2] <= y0 <= bounds[3]):
        raise InvalidInputError(f"start {start} lies outside the domain bounds {bounds}")
    fleet = survey_loop([source], field_, config, starts=[[x0, y0]], rng=rng,
                        coordination="independent", sensor_noise_variance=sensor_noise_variance,
                        t0=t0, clock=clock, sample_interval=sample_interval)
    return fleet.vehicles[0]
