"""How the planner node starts the plan of ``t_k``: its planner, its survey state, its thread.

Booth & Carpin, Algorithm 1: at ``t_k`` the tree is grown from the vehicle's position on the
samples so far, within the distance budget left. :class:`PlannerCache` builds the planner
(:func:`~stipp_planner.planning.planners.make_planner`) once per setting, so a warm-started
model and the compiled gain survive between plans; :func:`start_job` composes the
:class:`~stipp_planner.planning.receding_horizon.SurveyState`, adds a fleet's pending points and
separation (multi-robot extension, :mod:`~stipp_planner.nodes.fleet_link`) and runs the call on
a worker thread (:func:`~stipp_planner.nodes.plan_job.run_job`).

Pure (no rclpy).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from stipp_planner.nodes.fleet_protocol import fleet_separation
from stipp_planner.nodes.plan_job import PlanJob, run_job
from stipp_planner.nodes.world_land import planning_water
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.fleet_turns import FleetTurns
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState
from stipp_planner.planning.separation import SeparationRule

__all__ = ["PlannerCache", "start_job"]


class PlannerCache:
    """The planner object, rebuilt only when its settings change."""

    def __init__(self) -> None:
        self._planner: Any = None
        self._key: tuple[Any, ...] | None = None

    def get(self, name: str, config: PlannerConfig, bounds: Sequence[float], seed: int,
            is_valid: Callable[[float, float], bool] | None,
            query_window: float | None) -> Any:
        """The planner for these settings (the same object while they stay).

        Args:
            name: ``IIG-ST``, ``IIG``, ``IIG-ST-adaptive`` or ``IIG-adaptive``.
            config: The planner settings.
            bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
            seed: The ``seed`` parameter (plan ``k`` uses ``default_rng([seed, k])``).
            is_valid: The free-space predicate (by identity: a new map is a new planner).
            query_window: ``open_ended``: past time the query grid covers [s]; else None.
        """
        key = (name, config, tuple(bounds), seed, id(is_valid))
        if key != self._key:
            b = bounds
            self._planner = make_planner(name, config, np.random.default_rng(0),
                                         bounds=(b[0], b[1], b[2], b[3]),
                                         is_valid=planning_water(is_valid, config.step_length),
                                         seed=seed)
            self._key = key
        self._planner.query_window = query_window
        return self._planner


def start_job(planner: Any, k: int, t_k: float, pose: Any, samples: tuple[np.ndarray, np.ndarray],
              travelled: float, max_distance: float, t_max: float, bounds: Sequence[float],
              name: str, turns: FleetTurns | None, min_separation: float) -> PlanJob:
    """Start the plan of ``t_k`` on a worker thread.

    Args:
        planner: From :class:`PlannerCache` (its ``attempt`` and ``clock`` already set).
        k: Replanning index.
        t_k: Replanning instant [s, survey time].
        pose: The vehicle's last accepted pose (``x``, ``y`` [map units]).
        samples: ``X`` (n x 3, survey time) and values (n,).
        travelled: Distance travelled so far [map units].
        max_distance: The distance budget (``max_distance``) [map units].
        t_max: Mission end [s] (``inf`` open-ended).
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        name: The planner's name for the status.
        turns: A sequential fleet's turns (their pending points after ``t_k``), or None.
        min_separation: ``fleet_min_separation`` (negative: the default).

    Returns:
        The running job (``done`` is set when it ends).
    """
    X, y = samples  # noqa: N806
    b = bounds
    state = SurveyState(
        x=pose.x, y=pose.y, t=t_k, samples_X=X, samples_y=y,
        path_length=travelled,
        remaining_distance=max(max_distance - travelled, 0.0),
        t_max=t_max, bounds=(b[0], b[1], b[2], b[3]),
    )
    job = PlanJob(k, t_k, planner, state, time.perf_counter(), name)
    if turns is not None:
        pending = turns.pending(t_k)
        if pending.shape[0]:
            job.pending = pending
            sep = fleet_separation(min_separation, bounds)
            if sep > 0.0:
                job.separation = SeparationRule(pending, sep)
    threading.Thread(target=run_job, args=(job,), name=f"plan-{k}", daemon=True).start()
    return job
