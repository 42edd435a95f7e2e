"""The ``paper`` protocol of the table1 suites: its choices, where they are recorded, its rows."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.runner import read_episodes, run_suite
from stipp_planner.experiments.suites import (
    PAPER_CHOICES,
    PROTOCOLS,
    Scenario,
    Setting,
    Suite,
    advection_scenario,
    get_suite,
)
from stipp_planner.planning.config import PlannerConfig


@pytest.mark.parametrize("name", ["table1", "table1-advection", "table1-ocean", "table1-quick"])
def test_table1_suites_default_to_the_paper_protocol(name: str) -> None:
    suite = get_suite(name)
    assert suite.protocol == "paper" == PROTOCOLS[0]
    for sc in suite.scenarios:
        cfg, step = sc.config, sc.config.step_length
        assert cfg.outputscale == pytest.approx(math.log(2.0)) == pytest.approx(0.6931, abs=1e-4)
        assert (cfg.steer, cfg.batch_size, cfg.max_iterations) == ("rrt", 16, 200)
        assert cfg.expand_distance == pytest.approx(0.62 * step)
        assert cfg.near_radius == pytest.approx(0.62 * step)
        assert cfg.max_wall_time == 60.0  # a safety net: the iteration budget binds
        assert sc.coverage_planners == {"coverage": "stated", "coverage-matched": "matched"}
        if sc.name == "advection":  # Sec. IV-A: "21 observations, 1610 map units"
            assert (cfg.coverage_observations, cfg.coverage_path_length) == (21, 1610.0)
            assert sc.land_check == "buffer"  # no land: the check is never asked
        else:
            assert sc.land_check == "segment"
    # The choices and their reasons are in the fingerprint, i.e. in every run's suite.json.
    fp = suite.fingerprint()
    assert fp["protocol"] == {"name": "paper", "choices": PAPER_CHOICES}
    assert any(k.startswith("outputscale = ln 2") for k in PAPER_CHOICES)
    assert any(k.startswith("steer = rrt") for k in PAPER_CHOICES)
    assert all(len(why) > 40 for why in PAPER_CHOICES.values())
    for sc in fp["scenarios"]:
        assert sc["coverage_rows"] == {"coverage": "stated", "coverage-matched": "matched"}
        assert sc["config"]["steer"] == "rrt"


def test_legacy_protocol_and_quick_keep_the_earlier_choices() -> None:
    for suite in (get_suite("table1", "legacy"), get_suite("quick")):
        assert suite.protocol == "legacy"
        assert "protocol" not in suite.fingerprint()
        for sc in suite.scenarios:
            assert (sc.config.outputscale, sc.config.steer) == (1.0, "rig")
            assert sc.config.expand_distance == math.inf
            assert sc.coverage_planners == {"coverage": "matched"}
            assert sc.land_check == "buffer"
    legacy = get_suite("table1", "legacy")
    assert [sc.config.max_iterations for sc in legacy.scenarios] == [50, 40]
    assert get_suite("table1").fingerprint() != legacy.fingerprint()


def test_protocol_errors() -> None:
    with pytest.raises(ConfigError, match=r"protocol must be one of \['paper', 'legacy'\], got "
                                          "'papr'"):
        get_suite("table1", "papr")
    with pytest.raises(ConfigError, match="protocol must be one of"):
        advection_scenario(protocol="x")
    sc = advection_scenario()
    with pytest.raises(ConfigError, match="protocol must be one of"):
        Suite("s", (sc,), protocol="x")
    with pytest.raises(ConfigError, match="coverage_rows must be"):
        dataclasses.replace(sc, coverage_rows=("stated",))
    with pytest.raises(ConfigError, match="land_check must be 'buffer' or 'segment'"):
        dataclasses.replace(sc, land_check="none")


def test_cli_protocol_flag(tmp_path, capsys) -> None:
    from stipp_planner.experiments.cli import main

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "table1: 20 episodes" in out and "(paper protocol)" in out
    assert "steer=rrt" in out and "quick: 2 episodes" in out
    path = tmp_path / "mine.yaml"
    path.write_text("netcdf: x.nc\n")
    assert main(["run", str(path), "--protocol", "paper", "--out", str(tmp_path / "o")]) == 2
    assert "--protocol applies to the named suites" in capsys.readouterr().err


def test_paper_protocol_runs_two_coverage_rows_and_records_its_choices(tmp_path) -> None:
    # A tiny advection scenario with the paper protocol's rows: "coverage" at the config's
    # stated budget, "coverage-matched" at the informed planners' median.
    cfg = PlannerConfig(t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4, max_iterations=4,
                        max_wall_time=30.0, coverage_observations=5, coverage_path_length=300.0,
                        steer="rrt", expand_distance=62.0, near_radius=62.0, batch_size=4,
                        outputscale=math.log(2.0))
    sc = Scenario("advection", cfg, "circle", (Setting(30.0, 20.0),), "map units",
                  "time units", coverage_rows=("stated", "matched"))
    suite = Suite("tiny-paper", (sc,), planners=("IIG-ST", "IIG"), episodes=2, seed=7,
                  fit_iterations=2, fit_dense_points=10, protocol="paper")
    report = run_suite(suite, tmp_path, workers=1, progress=False)
    assert (report.computed, report.failed, report.missing) == (6, 0, 0)
    rows = read_episodes(tmp_path / "episodes.csv")
    by = {r["planner"]: r for r in rows if r["planner"].startswith("coverage")}
    assert sorted(by) == ["coverage", "coverage-matched"]
    assert (int(by["coverage"]["budget_observations"]),
            float(by["coverage"]["budget_path_length"])) == (5, 300.0)
    informed = [r for r in rows if not r["planner"].startswith("coverage")]
    assert float(by["coverage-matched"]["budget_path_length"]) == pytest.approx(
        np.median([float(r["path_length"]) for r in informed]), rel=1e-5)
    # Legs of the rrt steer never exceed the expand distance from the nearest node, and every
    # path is within the vehicle's step per interval.
    for r in informed:
        detail = json.loads((tmp_path / r["detail"]).read_text())
        xy = np.asarray(detail["samples"])[:, :2]
        assert np.all(np.hypot(*np.diff(xy, axis=0).T) <= 100.0 + 1e-6)
    doc = json.loads((tmp_path / "suite.json").read_text())
    assert doc["fingerprint"]["protocol"]["name"] == "paper"
    assert doc["fingerprint"]["protocol"]["choices"] == PAPER_CHOICES
    assert doc["fingerprint"]["scenarios"][0]["config"]["steer"] == "rrt"
