"""Receding-horizon executor with the real vehicle and sensor on a closed-form field."""

from __future__ import annotations

import numpy as np
import pytest
from closed_form_fields import MovingBlob

from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import polyline_length
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.stopping import STOP_REASONS
from stipp_planner.simulation.simulated_survey import run_survey
from stipp_planner.simulation.survey_cli import main, run
from stipp_planner.simulation.survey_summary import final_map_metrics

FAST = PlannerConfig(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=25, bound_lattice=4)
FIELD = MovingBlob()


def _survey(name: str, seed: int, cfg: PlannerConfig = FAST):
    rng = np.random.default_rng(seed)
    planner = make_planner(name, cfg, rng, bounds=FIELD.bounds)
    start = getattr(planner, "start", (250.0, 250.0))
    return run_survey(planner, FIELD, cfg, start=start, rng=np.random.default_rng(seed + 1))


def test_informed_survey_respects_time_speed_and_sampling() -> None:
    res = _survey("IIG-ST", 0)
    assert res.stop == "t_max"
    assert res.n_observations == 21
    np.testing.assert_allclose(res.samples_X[:, 2], 5.0 * np.arange(21))
    step = np.hypot(*np.diff(res.samples_X[:, :2], axis=0).T)
    assert np.all(step <= 100.0 + 1e-6)
    # The vehicle drives straight between waypoints that are its sampling positions.
    assert res.path_length == pytest.approx(polyline_length(res.samples_X), rel=1e-9)
    assert [r.t for r in res.replans] == [10.0 * k for k in range(10)]
    for r in res.replans:
        assert r.report is not None and r.report.stop_reason in STOP_REASONS
        assert r.report.tree_size >= 2 and r.waypoints.shape[0] >= 2
        assert np.all(np.diff(np.concatenate([[r.t], r.waypoints[:, 2]])) > 0)
    # The noise is the configured one: measured values differ from the truth by ~0.1.
    truth = FIELD.value(*res.samples_X.T)
    assert 0.02 < np.std(res.samples_y - truth) < 0.3


def test_survey_is_deterministic_for_a_seed() -> None:
    a, b, c = _survey("IIG-ST", 3), _survey("IIG-ST", 3), _survey("IIG-ST", 4)
    np.testing.assert_array_equal(a.samples_X, b.samples_X)
    np.testing.assert_array_equal(a.samples_y, b.samples_y)
    assert not np.array_equal(a.samples_X, c.samples_X)


def test_distance_budget_ends_the_survey() -> None:
    res = _survey("IIG", 0, FAST.replace(max_distance=250.0))
    assert res.stop == "distance_budget"
    assert res.path_length == pytest.approx(250.0, abs=1e-6)
    assert res.n_observations < 21
    for r in res.replans:
        assert r.report is not None
        legs = np.vstack([[r.x, r.y], r.waypoints[:, :2]])
        assert polyline_length(legs) <= 250.0 + 1e-6


@pytest.mark.parametrize("pattern", ["circle", "lemniscate", "lawnmower"])
def test_coverage_survey_has_the_budgeted_length(pattern: str) -> None:
    res = _survey(pattern, 0)
    assert res.n_observations == 21
    assert res.path_length == pytest.approx(1610.0, rel=1e-9)
    assert len(res.replans) == 10


def test_survey_command_run_and_errors(tmp_path, capsys) -> None:  # noqa: ANN001
    res, metrics = run("circle", FAST, 0, field_=FIELD)
    assert metrics == final_map_metrics(res, FIELD, FAST)
    assert 0.0 < metrics["rmse_t_max"] < 1.0 and 0.0 < metrics["mean_variance_t_max"] <= 1.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("max_sped: 3\n")
    assert main(["--config", str(bad), "--planner", "circle"]) == 2
    err = capsys.readouterr().err
    assert "survey: error:" in err and "unknown planner config key 'max_sped'" in err
