"""Gain against realised map improvement: one row per plan, scored as the episode was."""

from __future__ import annotations

import csv
import json

import pytest

from stipp_planner.experiments.gain_vs_error import plan_outcomes, write_gain_vs_error
from stipp_planner.experiments.runner import run_suite
from stipp_planner.experiments.suites import Setting, Suite, advection_scenario


def test_the_reductions_of_an_episode_add_up_to_its_final_rmse(tmp_path) -> None:
    sc = advection_scenario(quick=True, protocol="paper")
    sc = sc.__class__(**{**sc.__dict__, "config": sc.config.replace(
        max_iterations=5, grid_nx=6, grid_ny=6, grid_nt=4),
        "settings": (Setting(30.0, 20.0),)})
    suite = Suite("gain-test", (sc,), planners=("IIG-ST", "IIG"), episodes=2,
                  fit_iterations=2, fit_dense_points=20, protocol="paper")
    run_suite(suite, tmp_path, workers=1, progress=False)
    rows = plan_outcomes(suite, tmp_path)
    episodes = list(csv.DictReader((tmp_path / "episodes.csv").open(encoding="utf-8")))
    informed = [e for e in episodes if e["planner"] in ("IIG-ST", "IIG")]
    assert len(informed) == 4
    for e in informed:
        mine = [r for r in rows if r["planner"] == e["planner"]
                and r["episode"] == int(e["episode"])]
        detail = json.loads((tmp_path / e["detail"]).read_text(encoding="utf-8"))
        assert len(mine) == len(detail["replans"]) >= 2
        assert sum(r["new_samples"] for r in mine) == int(e["n_observations"]) - \
            detail["replans"][0]["n_samples"]
        assert all(r["gain"] > 0 for r in mine)
    files = write_gain_vs_error(rows, tmp_path)
    assert "Spearman" in files[1].read_text(encoding="utf-8")
    assert files[2].stat().st_size > 5_000


def test_the_last_plans_after_is_the_episodes_own_score(tmp_path) -> None:
    from stipp_planner.experiments import gain_vs_error as gv

    sc = advection_scenario(quick=True, protocol="paper")
    sc = sc.__class__(**{**sc.__dict__, "config": sc.config.replace(
        max_iterations=5, grid_nx=6, grid_ny=6, grid_nt=4),
        "settings": (Setting(30.0, 20.0),)})
    suite = Suite("gain-test", (sc,), planners=("IIG",), episodes=1, fit_iterations=2,
                  fit_dense_points=20, protocol="paper")
    run_suite(suite, tmp_path, workers=1, progress=False)
    e = next(r for r in csv.DictReader((tmp_path / "episodes.csv").open(encoding="utf-8"))
             if r["planner"] == "IIG")
    detail = json.loads((tmp_path / e["detail"]).read_text(encoding="utf-8"))
    import numpy as np

    from stipp_planner.experiments.runner import episode_truth

    setting = sc.settings[0]
    truth, grid = episode_truth(sc, setting, None)
    samples = np.asarray(detail["samples"])
    rmse, _ = gv._map_scores(samples, np.asarray(detail["noise_variance"]),
                             sc.config_for(setting).hyperparameters(), truth, grid)
    assert rmse == pytest.approx(float(e["rmse_all"]), rel=1e-5)
