"""Open-ended missions: a query grid that slides with time (planners.TreePlanner.query_window)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState, check_waypoints

BOUNDS = (0.0, 100.0, 0.0, 100.0)
CONFIG = PlannerConfig(t_max=100.0, sampling_interval=1.0, replanning_interval=2.0,
                       planning_horizon=6.0, near_radius=20.0, min_child_separation=1.0,
                       max_iterations=30, grid_nx=6, grid_ny=6, grid_nt=5,
                       spatial_lengthscale=20.0, temporal_lengthscale=10.0)


def state(t: float, n: int = 20) -> SurveyState:
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0, 100, n), rng.uniform(0, 100, n),  # noqa: N806
                         np.linspace(max(t - 40.0, 0.0), t, n)])
    return SurveyState(x=50.0, y=50.0, t=t, samples_X=X, samples_y=np.sin(X[:, 0] / 20.0),
                       path_length=0.0, remaining_distance=math.inf, t_max=math.inf,
                       bounds=BOUNDS)


@pytest.mark.parametrize("t", [10.0, 1e6])
def test_plans_far_beyond_any_t_max_with_a_sliding_grid(t: float) -> None:
    planner = make_planner("IIG-ST", CONFIG, np.random.default_rng(0), bounds=BOUNDS, seed=0)
    planner.query_window = 30.0
    s = state(t)
    wp = check_waypoints(planner.plan(s), s, CONFIG.max_speed)
    assert wp.shape[0] >= 1 and wp[0, 2] == pytest.approx(t + 1.0)
    grid = planner._grid_for(s)  # noqa: SLF001 - the grid this plan used
    assert grid.ts.min() == pytest.approx(max(t - 30.0, 0.0))
    assert grid.ts.max() == pytest.approx(t + CONFIG.planning_horizon)
    # The same size as the fixed mission's grid: the cost per plan does not grow with time.
    fixed = make_planner("IIG-ST", CONFIG, np.random.default_rng(0), bounds=BOUNDS, seed=0)
    finite = dataclasses.replace(s, t_max=100.0, t=10.0)
    assert grid.shape == fixed._grid_for(finite).shape  # noqa: SLF001
