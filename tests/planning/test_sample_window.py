"""The long-mission bound on the planner's past observations (planning.sample_window)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.gp.bounded import temporal_window
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState
from stipp_planner.planning.sample_window import planning_samples

BOUNDS = (0.0, 500.0, 0.0, 500.0)


def _samples(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = rng.permutation(np.arange(n, dtype=float))  # arrival order is not time order
    X = np.column_stack([rng.uniform(0, 500, n), rng.uniform(0, 500, n), t])
    return X, rng.normal(size=n)


def test_nothing_dropped_returns_the_same_arrays() -> None:
    X, y = _samples(10)
    kept_X, kept_y = planning_samples(X, y, 10)
    assert kept_X is X and kept_y is y
    assert planning_samples(X, y, 100, window=50.0)[0] is X
    empty = planning_samples(np.zeros((0, 3)), np.zeros(0), 3)
    assert empty[0].shape == (0, 3)


def test_cap_keeps_the_newest_in_arrival_order() -> None:
    X, y = _samples(30)
    kept_X, kept_y = planning_samples(X, y, 7)
    assert sorted(kept_X[:, 2]) == list(range(23, 30))
    order = [int(np.flatnonzero(X[:, 2] == t)[0]) for t in kept_X[:, 2]]
    assert order == sorted(order)  # arrival order kept
    np.testing.assert_array_equal(kept_y, y[sorted(order)])


def test_window_drops_the_old_then_the_cap_applies() -> None:
    X, y = _samples(30)
    kept_X, _ = planning_samples(X, y, 100, window=9.5)
    assert sorted(kept_X[:, 2]) == list(range(20, 30))
    kept_X, _ = planning_samples(X, y, 4, window=9.5)
    assert sorted(kept_X[:, 2]) == [26, 27, 28, 29]


@pytest.mark.parametrize("cap,window,match", [
    (0, math.inf, "max_planning_samples must be an integer >= 1, got 0"),
    (2.5, math.inf, "max_planning_samples must be an integer >= 1, got 2.5"),
    (True, math.inf, "max_planning_samples must be an integer >= 1, got True"),
    (5, 0.0, r"the planning window must be > 0 \[time units\], got 0.0"),
    (5, math.nan, r"the planning window must be > 0 \[time units\], got nan"),
])
def test_errors(cap: object, window: float, match: str) -> None:
    X, y = _samples(3)
    with pytest.raises(ConfigError, match=match):
        planning_samples(X, y, cap, window)  # type: ignore[arg-type]


def test_config_validates_the_new_fields() -> None:
    assert PlannerConfig().max_planning_samples == 2000
    assert PlannerConfig().planning_window_epsilon == 0.0
    with pytest.raises(ConfigError, match="max_planning_samples must be > 0, got 0"):
        PlannerConfig(max_planning_samples=0)
    with pytest.raises(ConfigError, match=r"planning_window_epsilon must be in \[0, 1\)"):
        PlannerConfig(planning_window_epsilon=1.0)


def _state(X: np.ndarray, y: np.ndarray, t: float) -> SurveyState:
    return SurveyState(x=250.0, y=250.0, t=t, samples_X=X, samples_y=y, path_length=0.0,
                       remaining_distance=np.inf, t_max=100.0, bounds=BOUNDS)


@pytest.mark.parametrize("epsilon", [0.0, 1e-3])
def test_a_bounded_plan_equals_the_plan_on_the_kept_samples(epsilon: float) -> None:
    # The planner plans with exactly what planning_samples keeps: the same plan as a planner
    # given only those samples (same seed), and a different one from the unbounded planner.
    rng = np.random.default_rng(3)
    n, t_now = 40, 90.0
    X = np.column_stack([rng.uniform(0, 500, n), rng.uniform(0, 500, n),
                         np.linspace(0.0, t_now, n)])
    y = rng.normal(size=n)
    small = dict(max_iterations=15, grid_nx=6, grid_ny=6, grid_nt=8)
    bounded = PlannerConfig(**small, max_planning_samples=12, planning_window_epsilon=epsilon)
    window = (temporal_window(bounded.hyperparameters(), epsilon) if epsilon else math.inf)
    kept_X, kept_y = planning_samples(X, y, 12, window)
    assert kept_X.shape[0] == 12

    def plan(cfg: PlannerConfig, X: np.ndarray,  # noqa: N803
             y: np.ndarray) -> tuple[np.ndarray, float]:
        planner = make_planner("IIG-ST", cfg, np.random.default_rng(0), bounds=BOUNDS, seed=5)
        waypoints = planner.plan(_state(X, y, t_now))
        return waypoints, planner.last_report.gain

    got, gain = plan(bounded, X, y)
    want, want_gain = plan(PlannerConfig(**small), kept_X, kept_y)
    np.testing.assert_array_equal(got, want)
    assert gain == want_gain
    # The unbounded planner saw the older samples too: its gains are not the same.
    assert plan(PlannerConfig(**small), X, y)[1] != gain
