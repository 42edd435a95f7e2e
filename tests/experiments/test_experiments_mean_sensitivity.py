"""Mean sensitivity: the zero mean reproduces a run's metrics, the sample mean shifts the map."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from stipp_planner.errors import DataError
from stipp_planner.experiments.mean_sensitivity import (
    CSV_COLUMNS,
    rescore_episode,
    run_mean_sensitivity,
)
from stipp_planner.experiments.runner import run_suite
from stipp_planner.experiments.suites import Suite, advection_scenario
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters


def test_sample_mean_shifts_the_map_by_the_constant_far_from_the_data() -> None:
    # Samples at t ~ 0 under l_t = 1: at t = 100 the posterior is the prior, so against a zero
    # truth the zero-mean map scores 0 and the constant-mean map scores |c|.
    rng = np.random.default_rng(7)
    xy = rng.uniform(0.0, 100.0, (6, 2))
    samples = np.column_stack([xy, np.zeros(6), 2.0 + rng.normal(0.0, 0.1, 6)])
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=1.0,
                              outputscale=1.0, noise_variance=0.01)
    grid = QueryGrid.regular((0.0, 100.0, 0.0, 100.0), (0.0, 100.0), 5, 5, 3)
    truth = np.zeros(grid.shape)
    scores = rescore_episode({"samples": samples.tolist(), "noise_variance": 0.01}, hyper,
                             truth, grid)
    c = float(samples[:, 3].mean())
    assert scores["prior_mean"] == pytest.approx(c, abs=1e-12)
    assert scores["rmse_t_max_zero"] == pytest.approx(0.0, abs=1e-9)
    assert scores["rmse_t_max_sample_mean"] == pytest.approx(c, rel=1e-9)
    # Near the data (t = 0) both maps follow the samples, not the constant.
    assert scores["rmse_all_sample_mean"] < c


def _tiny_suite() -> Suite:
    sc = advection_scenario(protocol="paper")
    sc = dataclasses.replace(sc, config=sc.config.replace(
        t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4, max_iterations=3,
        coverage_observations=5, coverage_path_length=300.0))
    return Suite("tiny", (sc,), planners=("IIG",), episodes=2, fit_iterations=2,
                 fit_dense_points=20, protocol="paper")


def test_tiny_run_reproduces_stored_metrics_and_refuses_a_wrong_truth(tmp_path) -> None:
    run = tmp_path / "run"
    report = run_suite(_tiny_suite(), run, workers=1, progress=False)
    assert report.failed == 0
    files = run_mean_sensitivity(run, tmp_path / "out")
    assert [p.name for p in files] == ["mean_sensitivity.csv", "mean_sensitivity.md"]
    with files[0].open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        rows = list(reader)
    # 2 IIG episodes per setting + the two coverage rows, 6 settings.
    assert len(rows) == 6 * 4
    for r in rows:
        assert float(r["rmse_t_max_zero"]) == pytest.approx(float(r["stored_rmse_t_max"]),
                                                            rel=1e-5)
        assert math.isfinite(float(r["rmse_all_sample_mean"]))
    text = files[1].read_text()
    assert "| advection | ls30-lt20 | coverage |" in text
    assert "reproduce the stored metrics of all 24 episodes" in text

    # A stored metric that the rebuilt truth does not give is refused, with the file named.
    detail_path = next((run / "episodes").rglob("IIG-000.json"))
    detail = json.loads(detail_path.read_text())
    detail["metrics"]["rmse_t_max"] += 1e-6
    detail_path.write_text(json.dumps(detail))
    with pytest.raises(DataError, match="recomputed zero-mean rmse_t_max .* differs from the "
                       "stored"):
        run_mean_sensitivity(run, tmp_path / "out2")
