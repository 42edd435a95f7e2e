"""The headless survey senses along the legs: one reading per time unit, on the straight legs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from closed_form_fields import MovingBlob

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.simulation.simulated_survey import run_survey
from stipp_planner.simulation.survey_cli import main

FAST = PlannerConfig(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=25, bound_lattice=4)
LEGS = FAST.replace(sensing="along_legs", sample_interval=1.0)
FIELD = MovingBlob()


def _survey(cfg: PlannerConfig, seed: int = 0, **kwargs: object):
    planner = make_planner("IIG-ST", cfg, np.random.default_rng(seed), bounds=FIELD.bounds)
    return run_survey(planner, FIELD, cfg, start=(250.0, 250.0),
                      rng=np.random.default_rng(seed + 1), **kwargs)


def _check_readings_on_legs(X: np.ndarray) -> None:
    """101 readings at t = 0..100; those between two waypoints lie on the straight leg."""
    np.testing.assert_allclose(X[:, 2], np.arange(101.0), atol=1e-9)
    for k in range(20):
        a, b = X[5 * k], X[5 * k + 5]
        for j in range(1, 5):
            np.testing.assert_allclose(X[5 * k + j], a + (b - a) * (j / 5.0), atol=1e-6)


def test_along_legs_survey_reads_once_per_time_unit_on_the_legs() -> None:
    res = _survey(LEGS)
    assert res.stop == "t_max" and res.n_observations == 101
    _check_readings_on_legs(res.samples_X)
    for r in res.replans:
        assert r.n_samples == 1 + round(r.t)  # the planner saw every reading taken so far
        assert r.report is not None and r.report.tree_size >= 2


def test_a_nodes_planner_on_a_vehicle_that_senses_along_legs() -> None:
    res = _survey(FAST, sample_interval=1.0)  # an experiment arm: only the planner differs
    assert res.n_observations == 101
    _check_readings_on_legs(res.samples_X)
    assert _survey(FAST).n_observations == 21  # the paper's vehicle


def test_spacing_needs_a_rate_for_the_simulated_sensor() -> None:
    cfg = FAST.replace(sensing="along_legs", sample_spacing=20.0)
    with pytest.raises(InvalidInputError, match="reads at a fixed rate in time"):
        _survey(cfg)
    with pytest.raises(InvalidInputError, match="positive finite time"):
        _survey(FAST, sample_interval=-1.0)


def test_survey_command_senses_along_legs(tmp_path, capsys) -> None:  # noqa: ANN001
    config = tmp_path / "fast.yaml"
    config.write_text(yaml.safe_dump(FAST.replace(max_iterations=10).to_mapping()))
    out = tmp_path / "survey.json"
    assert main(["--config", str(config), "--sensing", "along_legs", "--quiet",
                 "--json", str(out)]) == 0
    info = json.loads(out.read_text())
    _check_readings_on_legs(np.asarray(info["samples"]))
    assert "observations=101" in capsys.readouterr().out
    assert main(["--config", str(config), "--sample-interval", "1", "--quiet"]) == 2
    assert "--sample-interval needs --sensing along_legs" in capsys.readouterr().err
    assert main(["--config", str(config), "--sensing", "along_legs", "--sample-interval", "2",
                 "--quiet"]) == 2
    assert "whole multiple" in capsys.readouterr().err
