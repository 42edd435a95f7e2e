"""Headless fleet survey: build N planners and starts, run them on one map, compute metrics.

The driver behind ``survey --robots N`` (:mod:`~stipp_planner.simulation.survey_cli`) and the
fleet experiments; the loop itself is :func:`~stipp_planner.simulation.fleet.survey_loop`
(multi-robot extension of Booth & Carpin, Sec. "Experimental setting").

Rules (written here once so the CLI, the benchmark and the experiments agree):

* Seeds: vehicle 0's planner gets the survey seed (so ``--robots 1`` is ``survey``); vehicle
  ``i > 0`` gets the first word of ``SeedSequence([seed, i])``. The sensor draws from
  ``default_rng(seed)`` as in ``survey``.
* Starts: one vehicle starts where ``survey`` does (``config.start`` or the domain centre);
  ``N > 1`` vehicles start on a circle of radius a quarter of the shorter side around the
  centre (:func:`~stipp_planner.simulation.fleet.circle_starts`), each moved off a raster's land
  (:func:`stipp_field_sim.worlds.place_fleet_starts`); coverage patterns start at
  their phase points (:mod:`~stipp_planner.planning.fleet_coverage`).
* Minimum separation: by default 5 % of the shorter domain side (25 map units on the paper's
  500 x 500 domain), enforced by the coordinated planners only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.evaluation.duplication import mean_simultaneous_distance
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import COVERAGE_PATTERNS
from stipp_planner.planning.fleet_coverage import fleet_coverage_planners
from stipp_planner.planning.fleet_rules import vehicle_seed
from stipp_planner.planning.planners import INFORMED_PLANNERS, make_planner
from stipp_planner.planning.safe_water import water_predicate
from stipp_planner.simulation.fleet import FleetResult, survey_loop
from stipp_planner.simulation.simulated_survey import START_WORDING
from stipp_planner.simulation.survey_summary import final_map_metrics, summary

__all__ = ["DEFAULT_SEPARATION_FRACTION", "fleet_summary", "run_fleet", "vehicle_seed"]

#: Default minimum separation as a fraction of the shorter domain side.
DEFAULT_SEPARATION_FRACTION = 0.05


def run_fleet(
    planner_name: str,
    config: PlannerConfig,
    seed: int,
    robots: int,
    *,
    coordination: str = "sequential",
    min_separation: float | None = None,
    field_: Any | None = None,
    starts: np.ndarray | None = None,
) -> tuple[FleetResult, dict[str, float]]:
    """Survey ``field_`` (the paper's advection field if ``None``) with ``robots`` vehicles.

    Args:
        planner_name: An informed planner or a coverage pattern.
        config: Planner configuration (the same for every vehicle).
        seed: Survey seed (see the module docstring).
        robots: Number of vehicles (``>= 1``).
        coordination: ``"sequential"`` or ``"independent"``.
        min_separation: [map units]; ``None``: :data:`DEFAULT_SEPARATION_FRACTION` of the
            shorter side.
        field_: Ground truth.
        starts: Given starts ``(robots, 2)`` [map units] (informed planners only).

    Returns:
        The fleet result and the final-map metrics plus ``mean_simultaneous_distance``.

    Raises:
        InvalidInputError: On ``robots < 1``, an unknown planner, or starts given to a
            coverage fleet.
    """
    from stipp_field_sim.worlds import WorldSpec, make_world, place_fleet_starts, place_start

    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 1:
        raise InvalidInputError(f"robots must be an int >= 1, got {robots!r}")
    if field_ is None:
        field_ = make_world(WorldSpec())
    bounds = tuple(float(b) for b in field_.bounds)
    side = min(bounds[1] - bounds[0], bounds[3] - bounds[2])
    is_valid = water_predicate(field_, config.step_length)
    sep = DEFAULT_SEPARATION_FRACTION * side if min_separation is None else min_separation
    if planner_name in COVERAGE_PATTERNS:
        if starts is not None:
            raise InvalidInputError("a coverage fleet starts at its pattern's phase points; "
                                    "do not give starts")
        sources: list[Any] = fleet_coverage_planners(planner_name, bounds, config, robots)
        starts = np.array([s.start for s in sources])
    elif planner_name in INFORMED_PLANNERS:
        sources = [make_planner(planner_name, config,
                                np.random.default_rng(vehicle_seed(seed, i)),
                                bounds=bounds,  # type: ignore[arg-type]
                                seed=vehicle_seed(seed, i), is_valid=is_valid)
                   for i in range(robots)]
        if starts is None:
            if robots == 1:
                start, _ = place_start(field_, config.start, is_valid=is_valid,
                                       **START_WORDING)
                starts = np.array([start], dtype=float)
            else:  # on a circle round the centre, moved off land (a raster's)
                starts = np.array(place_fleet_starts(field_, robots, is_valid=is_valid),
                                  dtype=float)
    else:
        raise InvalidInputError(
            f"planner must be one of {list(INFORMED_PLANNERS + COVERAGE_PATTERNS)}, got "
            f"{planner_name!r}")
    result = survey_loop(sources, field_, config, starts=starts,
                              rng=np.random.default_rng(seed), coordination=coordination,
                              min_separation=float(sep))
    metrics = final_map_metrics(result.as_survey_result(), field_, config)
    metrics["mean_simultaneous_distance"] = mean_simultaneous_distance(
        result.samples_X, result.vehicle_of_sample)
    return result, metrics


def fleet_summary(result: FleetResult, metrics: dict[str, float]) -> dict[str, Any]:
    """JSON-serialisable summary: ``survey``'s fields for the fleet plus a ``robots`` list."""
    # nan (one vehicle: no simultaneous pair) is not JSON.
    info = summary(result.as_survey_result(),
                   {k: (None if isinstance(v, float) and np.isnan(v) else v)
                    for k, v in metrics.items()})
    info["coordination"] = result.coordination
    info["min_separation"] = result.min_separation
    info["vehicle_of_sample"] = result.vehicle_of_sample.tolist()
    info["rounds"] = [{"t": r.t, "wall_time_s": r.wall_time,
                       "vehicle_wall_times_s": [None if np.isnan(w) else w
                                                for w in r.vehicle_wall_times]}
                      for r in result.rounds]
    robots = []
    for i, v in enumerate(result.vehicles):
        one = summary(v, {})
        robots.append({"robot": i, "n_samples": one["n_samples"],
                       "path_length": one["path_length"], "stop": one["stop"],
                       "stop_detail": one["stop_detail"], "start": v.samples_X[0, :2].tolist(),
                       "replans": one["replans"]})
    info["robots"] = robots
    return info
