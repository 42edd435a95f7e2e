"""Suites over seeded worlds: each episode pairs the planners on one world (issue 30, item 1)."""

from __future__ import annotations

import csv
import json

import pytest

from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig
from stipp_planner.errors import ConfigError
from stipp_planner.experiments.runner import (
    COLUMNS,
    LEGACY_COLUMNS,
    read_episodes,
    run_suite,
    scenario_world,
)
from stipp_planner.experiments.suites import Scenario, Setting, Suite
from stipp_planner.planning.config import PlannerConfig

WORLD = AdvectionDiffusionConfig(resolution=40, output_resolution=20, t_end=20.0, substeps=2)


def _suite(world_seeds: tuple[int, ...]) -> Suite:
    cfg = PlannerConfig(t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4,
                        max_iterations=4, max_wall_time=30.0, coverage_observations=5,
                        coverage_path_length=300.0)
    sc = Scenario("advection", cfg, "circle", (Setting(30.0, 20.0),), "map units",
                  "time units", world=WORLD, world_seeds=world_seeds)
    return Suite("seeded", (sc,), planners=("IIG-ST", "IIG"), episodes=2, seed=7,
                 fit_iterations=2, fit_dense_points=10)


def test_episodes_pair_the_planners_on_one_world_and_coverage_runs_on_each(tmp_path) -> None:
    report = run_suite(_suite((3, 4)), tmp_path, workers=1, progress=False)
    assert (report.computed, report.failed, report.missing) == (6, 0, 0)
    rows = read_episodes(tmp_path / "episodes.csv")
    worlds = {(r["planner"], int(r["episode"])): r["world_seed"] for r in rows}
    assert worlds == {("IIG-ST", 0): "3", ("IIG", 0): "3", ("IIG-ST", 1): "4",
                      ("IIG", 1): "4", ("coverage", 0): "3", ("coverage", 1): "4"}
    cov = {r["world_seed"]: r for r in rows if r["planner"] == "coverage"}
    # One deterministic circle, two worlds: the same path, other readings and scores.
    assert cov["3"]["path_length"] == cov["4"]["path_length"]
    assert cov["3"]["rmse_t_max"] != cov["4"]["rmse_t_max"]
    d3, d4 = (json.loads((tmp_path / cov[w]["detail"]).read_text())["samples"]
              for w in ("3", "4"))
    assert [s[:3] for s in d3] == [s[:3] for s in d4] and [s[3] for s in d3] != [
        s[3] for s in d4]
    suite_doc = json.loads((tmp_path / "suite.json").read_text())
    assert suite_doc["fingerprint"]["scenarios"][0]["world_seeds"] == [3, 4]
    run = json.loads((tmp_path / "runs.jsonl").read_text().splitlines()[-1])
    assert len(run["commit"]) == 40 and isinstance(run["dirty"], bool)
    assert run["cpu_model"] and run["kernel_build"]
    # The world of a row is the world the factory builds from its seed.
    field = scenario_world("advection", None, WORLD, 4)
    assert field.config.world_seed == 4 and field.config.resolution == 40


def test_a_file_without_the_world_seed_column_reads_as_the_unseeded_world(tmp_path) -> None:
    run_suite(_suite((5,)), tmp_path, workers=1, progress=False)
    path = tmp_path / "episodes.csv"
    rows = read_episodes(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=LEGACY_COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    legacy = read_episodes(path)
    assert [r["world_seed"] for r in legacy] == [""] * len(rows)
    assert [r["rmse_t_max"] for r in legacy] == [r["rmse_t_max"] for r in rows]
    read_episodes(path, repair=True)
    with path.open() as fh:
        assert tuple(csv.DictReader(fh).fieldnames) == COLUMNS


def test_world_seeds_belong_to_the_advection_scenario_only() -> None:
    cfg = PlannerConfig()
    with pytest.raises(ConfigError, match="world settings and world seeds are for the "
                                          "advection scenario, not 'ocean'"):
        Scenario("ocean", cfg, "lemniscate", (Setting(5.0, 100.0),), "km", "days",
                 world_seeds=(1,))
    with pytest.raises(ConfigError, match="world_seeds must be a tuple of distinct"):
        Scenario("advection", cfg, "circle", (Setting(30.0, 20.0),), "map units",
                 "time units", world_seeds=(1, 1))
    with pytest.raises(ConfigError, match="world settings and world seeds are for the "
                                          "advection scenario, not 'ocean'"):
        scenario_world("ocean", None, None, 3)


def test_the_calibrated_world_is_an_opt_in_of_the_advection_scenario_only(tmp_path) -> None:
    from stipp_planner.experiments.suites import get_suite
    from stipp_planner.experiments.world_calibration import calibrated_world

    base = get_suite("table1")
    (tmp_path / "calibration.json").write_text(json.dumps(
        {"choice": {"world": {"resolution": 100, "output_resolution": 50, "t_end": 150.0}}}))
    world = calibrated_world(tmp_path / "calibration.json")
    suite = base.with_world(world, (1, 2, 3, 4, 5))
    adv, ocean = suite.scenario("advection"), suite.scenario("ocean")
    assert adv.world == world and adv.world_seeds == (1, 2, 3, 4, 5)
    assert [adv.episode_world_seed(i) for i in range(7)] == [1, 2, 3, 4, 5, 1, 2]
    assert ocean == base.scenario("ocean")
    doc = suite.fingerprint()["scenarios"][0]
    assert doc["world"]["t_end"] == 150.0 and doc["world_seeds"] == [1, 2, 3, 4, 5]
    # The default suites' fingerprints (and so their committed runs) are unchanged.
    assert "world" not in base.fingerprint()["scenarios"][0]
    with pytest.raises(ConfigError, match="has no advection scenario"):
        get_suite("table1-ocean").with_world(world, (1,))
    (tmp_path / "empty.json").write_text(json.dumps({"choice": None}))
    with pytest.raises(ConfigError, match="has no chosen world"):
        calibrated_world(tmp_path / "empty.json")


def test_a_run_that_changed_only_docs_is_not_dirty(tmp_path) -> None:
    import subprocess

    from stipp_planner.experiments.provenance import git_state

    def git(*args: str) -> None:
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
                       cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "docs").mkdir()
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "docs" / "results.md").write_text("old\n")
    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "one")
    assert git_state(tmp_path)["dirty"] is False
    (tmp_path / "docs" / "results.md").write_text("new results\n")  # what a run writes
    assert git_state(tmp_path)["dirty"] is False
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_state(tmp_path)["dirty"] is True
