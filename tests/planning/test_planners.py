"""Planner interface: coverage sources, plan validation, the factory, IIG vs IIG-ST."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import polyline_length
from stipp_planner.planning.planners import CoveragePlanner, make_planner
from stipp_planner.planning.receding_horizon import SurveyState, WaypointSource, check_waypoints

BOUNDS = (0.0, 500.0, 0.0, 500.0)


def _state(x: float = 250.0, y: float = 250.0, t: float = 0.0, t_max: float = 100.0,
           n: int = 1) -> SurveyState:
    X = np.array([[x, y, t]] * n, dtype=float)
    return SurveyState(x=x, y=y, t=t, samples_X=X, samples_y=np.zeros(n), path_length=0.0,
                       remaining_distance=np.inf, t_max=t_max, bounds=BOUNDS)


def test_coverage_planner_hands_out_the_rest_of_the_pattern() -> None:
    cfg = PlannerConfig()
    planner = make_planner("circle", cfg, np.random.default_rng(0), bounds=BOUNDS)
    assert isinstance(planner, CoveragePlanner) and isinstance(planner, WaypointSource)
    assert planner.name == "circle" and planner.start_time == 0.0
    full = planner.waypoints
    assert full.shape == (21, 3) and polyline_length(full) == pytest.approx(1610.0)
    x0, y0 = planner.start
    wp = planner.plan(_state(x0, y0, 0.0))
    np.testing.assert_array_equal(wp, full[1:])
    mid = planner.plan(_state(*full[10, :2], t=50.0))
    np.testing.assert_array_equal(mid, full[11:])
    assert planner.plan(_state(*full[20, :2], t=100.0)).shape == (0, 3)
    # A shorter mission clips the pattern at t_max.
    assert planner.plan(_state(x0, y0, 0.0, t_max=20.0)).shape == (4, 3)


@pytest.mark.parametrize("name", ["lemniscate", "lawnmower"])
def test_other_patterns_build_with_the_budget(name: str) -> None:
    planner = make_planner(name, PlannerConfig(), np.random.default_rng(0), bounds=BOUNDS)
    assert planner.waypoints.shape == (21, 3)
    assert polyline_length(planner.waypoints) == pytest.approx(1610.0)


def test_check_waypoints() -> None:
    st = _state()
    ok = np.array([[300.0, 250.0, 5.0], [300.0, 340.0, 10.0]])
    np.testing.assert_array_equal(check_waypoints(ok, st, 20.0), ok)
    with pytest.raises(InvalidInputError, match="do not move forward in time"):
        check_waypoints(np.array([[250.0, 250.0, 0.0]]), st, 20.0, name="x")
    with pytest.raises(InvalidInputError, match=r"waypoint at t=105.0 beyond t_max=100.0"):
        check_waypoints(np.array([[250.0, 250.0, 105.0]]), st, 20.0)
    with pytest.raises(InvalidInputError, match=r"leg at speed 30.000 > max_speed 20.0"):
        check_waypoints(np.array([[400.0, 250.0, 5.0]]), st, 20.0)
    with pytest.raises(InvalidInputError, match="non-finite waypoints"):
        check_waypoints(np.array([[np.nan, 250.0, 5.0]]), st, 20.0)
    assert check_waypoints(np.zeros((0, 3)), st, 20.0).shape == (0, 3)


def test_factory_and_coverage_errors() -> None:
    with pytest.raises(InvalidInputError, match="planner must be one of"):
        make_planner("RRT", PlannerConfig(), np.random.default_rng(0), bounds=BOUNDS)
    with pytest.raises(InvalidInputError, match=r"waypoints must have shape \(n >= 1, 3\)"):
        CoveragePlanner("x", np.zeros((0, 3)))
    with pytest.raises(InvalidInputError, match="increasing time order"):
        CoveragePlanner("x", np.array([[0, 0, 5.0], [0, 0, 5.0]]))
    # 1,610 units over 11 observations needs 161 units per 5 time units: too fast.
    cfg = PlannerConfig(coverage_observations=11)
    with pytest.raises(InvalidInputError, match="coverage budget needs steps of"):
        make_planner("circle", cfg, np.random.default_rng(0), bounds=BOUNDS)


def _tree_planner_state() -> SurveyState:
    X = np.array([[250.0, 250.0, 0.0], [300.0, 200.0, 5.0], [330.0, 280.0, 10.0]])
    return SurveyState(x=330.0, y=280.0, t=10.0, samples_X=X, samples_y=np.array([0.1, 0.5, 0.2]),
                       path_length=200.0, remaining_distance=np.inf, t_max=100.0, bounds=BOUNDS)


SMALL = PlannerConfig(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=30, bound_lattice=4)


def _plan(name: str, cfg: PlannerConfig = SMALL, hyper=None):  # noqa: ANN001, ANN202
    planner = make_planner(name, cfg, np.random.default_rng(7), bounds=BOUNDS,
                           hyperparameters=hyper)
    wp = planner.plan(_tree_planner_state())
    return planner, wp


def test_iig_is_iig_st_with_the_time_blind_kernel() -> None:
    from stipp_planner.planning.planners import TreePlanner

    iig, wp_iig = _plan("IIG")
    assert iig.planning_hyperparameters().temporal_kernel == "none"
    same = TreePlanner("x", SMALL.hyperparameters().spatial_only(), SMALL,
                       np.random.default_rng(7))
    np.testing.assert_array_equal(same.plan(_tree_planner_state()), wp_iig)
    # A temporal factor equal to 1 everywhere is the spatial kernel: the same plan.
    flat = SMALL.hyperparameters().replace(temporal_lengthscale=1e12)
    st_flat, wp_flat = _plan("IIG-ST", hyper=flat)
    np.testing.assert_allclose(wp_flat, wp_iig, rtol=0, atol=1e-6)
    np.testing.assert_allclose(st_flat.last_tree.information, iig.last_tree.information,
                               rtol=1e-8)
    # With l_t = 20 the kernels differ and so do the gains.
    st, _ = _plan("IIG-ST")
    assert st.last_report.gain != pytest.approx(iig.last_report.gain, rel=1e-3)
    assert st.last_report.stop_reason == "max_iterations" and st.last_report.tree_size > 5


def test_adaptive_refits_warm_started_once_enough_samples() -> None:
    cfg = SMALL.replace(adaptive_iterations=5, adaptive_min_samples=3)
    planner, wp = _plan("IIG-ST-adaptive", cfg)
    assert wp.shape[1] == 3 and wp.shape[0] >= 1
    assert planner.hyperparameters != cfg.hyperparameters()
    assert planner.last_report.hyperparameters is not None
    assert planner.last_report.hyperparameters["spatial_lengthscale"] == pytest.approx(
        planner.hyperparameters.spatial_lengthscale)
    few, _ = _plan("IIG-ST-adaptive", cfg.replace(adaptive_min_samples=4))
    assert few.hyperparameters == cfg.hyperparameters()


def test_iig_adaptive_refits_its_time_blind_model_and_plans_time_blind() -> None:
    cfg = SMALL.replace(adaptive_iterations=5, adaptive_min_samples=3)
    planner, wp = _plan("IIG-adaptive", cfg)
    assert wp.shape[1] == 3 and wp.shape[0] >= 1
    assert planner.adaptive and planner.spatial_only
    assert planner.planning_hyperparameters().temporal_kernel == "none"
    fitted = planner.hyperparameters
    assert fitted.spatial_lengthscale != cfg.hyperparameters().spatial_lengthscale
    # The samples' times are dropped before the fit: the spatial fit is the one of the same
    # samples all at one time (the temporal part, whatever the fit makes of it, is not used).
    from stipp_planner.gp.gpytorch_model import fit_hyperparameters

    state = _tree_planner_state()
    at_once = np.column_stack([state.samples_X[:, :2], np.zeros(len(state.samples_y))])
    want = fit_hyperparameters(at_once, state.samples_y, init=cfg.hyperparameters(),
                               iterations=5)
    assert fitted.spatial_lengthscale == pytest.approx(want.spatial_lengthscale, rel=1e-6)
    st, _ = _plan("IIG-ST-adaptive", cfg)
    assert st.hyperparameters.spatial_lengthscale != pytest.approx(fitted.spatial_lengthscale,
                                                                   rel=1e-6)


def test_a_map_already_below_the_threshold_still_gets_a_plan() -> None:
    # Threshold 1.0 is met by the prior itself: the rule ends planning only once a branch
    # covers the replanning interval, so the plan still does.
    cfg = PlannerConfig(variance_threshold=1.0, max_iterations=200, grid_nx=6, grid_ny=6,
                        grid_nt=5)
    planner = make_planner("IIG-ST", cfg, np.random.default_rng(0), bounds=BOUNDS)
    waypoints = planner.plan(_state())
    assert waypoints.shape[0] >= cfg.steps_per_replan
    assert planner.last_report is not None
    assert planner.last_report.stop_reason == "variance_threshold"
    assert planner.last_report.iterations < cfg.max_iterations


def test_variance_threshold_scales_with_the_prior_variance() -> None:
    from stipp_planner.gp.hyperparameters import GPHyperparameters

    cfg = PlannerConfig(variance_threshold=0.15)
    planner = make_planner("IIG-ST", cfg, np.random.default_rng(0), bounds=BOUNDS)
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
    assert planner.tree_settings(hyper).variance_threshold == pytest.approx(0.15)
    shrunk = planner.tree_settings(hyper.replace(outputscale=0.1))
    assert shrunk.variance_threshold == pytest.approx(0.015)
    assert make_planner("IIG-ST", cfg.replace(stop_rules=()), np.random.default_rng(0),
                        bounds=BOUNDS).tree_settings(hyper).variance_threshold is None
