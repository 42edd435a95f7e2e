"""How the planner node starts a plan (nodes.plan_start): its planner, state and thread."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from stipp_planner.nodes.plan_start import PlannerCache, start_job
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.fleet_turns import FleetTurns

BOUNDS = [0.0, 500.0, 0.0, 500.0]
SAMPLES = (np.array([[250.0, 250.0, 0.0], [260.0, 250.0, 0.0]]), np.zeros(2))


def test_the_planner_is_built_once_per_setting() -> None:
    cache, cfg = PlannerCache(), PlannerConfig(max_iterations=20)
    first = cache.get("IIG-ST", cfg, BOUNDS, 0, None, None)
    assert cache.get("IIG-ST", cfg, BOUNDS, 0, None, 30.0) is first
    assert first.query_window == 30.0
    assert cache.get("IIG-ST", cfg, BOUNDS, 1, None, None) is not first  # a new seed
    second = cache.get("IIG", cfg, BOUNDS, 1, None, None)
    assert second.name != first.name

    def water(_x: float, _y: float) -> bool:
        return True

    assert cache.get("IIG", cfg, BOUNDS, 1, water, None) is not second  # a new map


def test_a_job_plans_from_the_pose_within_the_distance_left() -> None:
    planner = PlannerCache().get("IIG-ST", PlannerConfig(max_iterations=20), BOUNDS, 0, None,
                                 None)
    pose = SimpleNamespace(x=250.0, y=250.0)
    job = start_job(planner, 0, 0.0, pose, SAMPLES, 30.0, 100.0, math.inf, BOUNDS, "IIG-ST",
                    None, -1.0)
    assert job.done.wait(60.0) and job.error is None
    assert job.state.remaining_distance == 70.0 and job.state.t_max == math.inf
    assert (job.state.x, job.state.y, job.state.bounds) == (250.0, 250.0, tuple(BOUNDS))
    assert job.pending is None and job.separation is None
    assert job.waypoints is not None and job.waypoints.shape[1] == 3


def test_a_fleet_job_carries_the_others_pending_points_and_their_separation() -> None:
    planner = PlannerCache().get("IIG-ST", PlannerConfig(max_iterations=20), BOUNDS, 0, None,
                                 None)
    turns = FleetTurns(2, 1, 30.0, 10.0)
    turns.received(0, 0.0, np.array([[100.0, 100.0, 5.0], [120.0, 100.0, 10.0]]), 0.0)
    job = start_job(planner, 0, 0.0, SimpleNamespace(x=250.0, y=250.0), SAMPLES, 0.0,
                    math.inf, 100.0, BOUNDS, "IIG-ST", turns, -1.0)
    assert job.done.wait(60.0) and job.error is None
    assert job.pending is not None and job.pending.shape == (2, 3)
    assert job.separation is not None
    assert job.separation.min_separation == 0.05 * 500.0  # 5 % of the shorter side
