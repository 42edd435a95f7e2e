"""The planner-geometry calibration on the paper's V values, resumable (issue 30, item 2)."""

from __future__ import annotations

import json
import math

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments import planner_calibration as pc
from stipp_planner.experiments.planner_calibration import (
    GeometryCandidate,
    run_planner_calibration,
)

TINY = {"v_rule": ("outputscale",), "planning_horizon": (20.0,), "start": ("corner",),
        "votes": ((0.4, 0.6),)}


def _refuse(candidate, episodes):
    raise AssertionError(f"recomputed {candidate.key()} ({episodes} episodes)")


def test_a_tiny_grid_scores_v_against_the_paper_and_a_rerun_recomputes_nothing(
        tmp_path) -> None:
    first = run_planner_calibration(tmp_path, grid=TINY, episodes=1)
    assert first["complete"] and first["frozen"] and first["computed_now"] == 1
    rec = json.loads((tmp_path / "planner_calibration.jsonl").read_text().splitlines()[0])
    assert rec["candidate"] == {"v_rule": "outputscale", "planning_horizon": 20.0,
                                "start": "corner", "votes": [0.4, 0.6]}
    assert len(rec["cells"]) == len(pc.PLANNERS) * len(pc.PRIORS) == 8
    assert len(rec["relative_error"]) == 16
    for cell in rec["cells"]:
        paper = pc.PAPER_V[(cell["planner"], *cell["prior"])]
        assert cell["paper"] == list(paper)
        # V is a fraction of the prior variance ln 2: between 0 and it.
        assert 0.0 < cell["v_all"] < math.log(2.0) and 0.0 < cell["v_t_max"] < math.log(2.0)
        assert cell["relative_error"] == pytest.approx(
            [(cell["v_t_max"] - paper[0]) / paper[0], (cell["v_all"] - paper[1]) / paper[1]])
    assert rec["worst_relative_error"] == pytest.approx(max(map(abs, rec["relative_error"])))
    assert rec["objective"] == rec["worst_relative_error"]
    assert rec["mean_observations"] == pytest.approx(21.0, abs=1.0)
    assert rec["commit"] and isinstance(rec["dirty"], bool) and rec["cpu_model"]
    assert rec["kernel_build"]
    assert first["choice"] == rec["candidate"]
    before = (tmp_path / "planner_calibration.jsonl").read_bytes()
    again = run_planner_calibration(tmp_path, grid=TINY, episodes=1, scorer=_refuse)
    assert again["computed_now"] == 0 and again["complete"]
    assert again["best"] == first["best"]
    assert (tmp_path / "planner_calibration.jsonl").read_bytes() == before
    assert "complete: the choice is frozen" in (tmp_path / "planner_calibration.md").read_text()


def _fake(candidate: GeometryCandidate, episodes: int) -> dict:
    # Worst error grows with the distance of the horizon from 40; the corner costs 0.01.
    worst = abs(candidate.planning_horizon - 40.0) / 100.0 + (
        0.01 if candidate.start == "corner" else 0.0)
    return {"key": candidate.key(), "candidate": candidate.to_mapping(),
            "episodes": episodes, "cells": [], "relative_error": [worst],
            "worst_relative_error": worst, "mean_relative_error": worst / 2,
            "objective": worst, "stop_reasons": {"max_iterations": 1}, "wall_s": 0.0}


GRID = {"v_rule": ("outputscale",), "planning_horizon": (30.0, 40.0, 50.0),
        "start": ("centre", "corner"), "votes": ((0.4, 0.6),)}


def test_a_capped_sweep_is_partial_unfrozen_and_resumes_only_what_is_missing(
        tmp_path) -> None:
    calls: list[str] = []

    def counting(c, e):
        calls.append(c.key())
        return _fake(c, e)

    part = run_planner_calibration(tmp_path, grid=GRID, max_minutes=0.0, scorer=counting)
    # The cap is checked before each candidate starts: a cap of 0 starts none.
    assert part["scored"] == 0 and not part["complete"] and calls == []
    assert not part["frozen"] and part["choice"] is None
    assert "PARTIAL: 0 of 6" in (tmp_path / "planner_calibration.md").read_text()
    # Half the grid first (the centre), then the whole grid: only the corner is scored.
    run_planner_calibration(tmp_path, grid={**GRID, "start": ("centre",)}, scorer=counting)
    assert len(calls) == 3
    full = run_planner_calibration(tmp_path, grid=GRID, scorer=counting)
    assert full["complete"] and full["frozen"] and full["scored"] == 6
    assert sorted(calls) == sorted(c.key() for c in pc.grid_candidates(GRID))
    assert len(calls) == 6
    assert full["choice"] == {"v_rule": "outputscale", "planning_horizon": 40.0,
                              "start": "centre", "votes": [0.4, 0.6]}
    # A wider grid reuses every record of the smaller one.
    wider = {**GRID, "planning_horizon": (30.0, 40.0, 50.0, 60.0)}
    calls.clear()
    more = run_planner_calibration(tmp_path, grid=wider, scorer=counting)
    assert more["scored"] == 8 and len(calls) == 2


def test_equal_scores_go_to_the_fewest_changes_from_the_paper_protocol(tmp_path) -> None:
    now = pc.paper_protocol_candidate()
    assert now.key() == "v_rule=outputscale,planning_horizon=50,start=centre,votes=0.4/0.6"
    # The fake ignores the votes: 0.2/0.6 sorts first by key, the protocol's 0.4/0.6 wins.
    grid = {**GRID, "planning_horizon": (40.0,), "votes": ((0.2, 0.6), (0.4, 0.6))}
    done = run_planner_calibration(tmp_path, grid=grid, scorer=_fake)
    assert done["choice"]["votes"] == [0.4, 0.6] and done["choice"]["start"] == "centre"


def test_a_candidate_sets_the_planners_fields() -> None:
    from stipp_planner.experiments.suites import advection_scenario

    base = advection_scenario(protocol="paper").config
    cfg = pc.candidate_config(GeometryCandidate("absolute", 50.0, "corner", (0.8, 0.9)), base,
                              (0.0, 500.0, 0.0, 500.0))
    assert cfg.planning_horizon == 50.0 and cfg.start == (50.0, 50.0)
    assert (cfg.path_length_fraction, cfg.path_similarity) == (0.8, 0.9)
    # The trees stop at variance_threshold x outputscale: "absolute" makes that 0.15.
    assert cfg.variance_threshold * cfg.outputscale == pytest.approx(0.15)
    scaled = pc.candidate_config(GeometryCandidate("outputscale", 30.0, "centre", (0.4, 0.6)),
                                 base, (0.0, 500.0, 0.0, 500.0))
    assert scaled.start is None and scaled.variance_threshold == 0.15
    edge = pc.candidate_config(GeometryCandidate("outputscale", 30.0, "edge", (0.4, 0.6)),
                               base, (0.0, 500.0, 0.0, 500.0))
    assert edge.start == (50.0, 250.0)


@pytest.mark.parametrize("bad", [
    {"v_rule": "median"}, {"start": "north"}, {"votes": (1.0, 0.5)},
    {"planning_horizon": 0.0}])
def test_a_bad_candidate_or_grid_is_refused(bad, tmp_path) -> None:
    doc = {"v_rule": "outputscale", "planning_horizon": 30.0, "start": "centre",
           "votes": (0.4, 0.6), **bad}
    with pytest.raises(ConfigError):
        GeometryCandidate(**doc)
    with pytest.raises(ConfigError, match="grid must give"):
        run_planner_calibration(tmp_path, grid={"v_rule": ("outputscale",)}, scorer=_fake)


@pytest.mark.parametrize("command", ["calibrate-world", "calibrate-planner"])
def test_both_searches_refuse_no_workers_before_scoring(tmp_path, capsys, command) -> None:
    from stipp_planner.experiments.cli import main

    assert main([command, "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "--workers must be >= 1, got 0" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_the_paper_protocol_is_the_committed_calibrations_frozen_choice() -> None:
    from pathlib import Path

    out = Path(__file__).resolve().parents[2] / "docs" / "results_table1" / "planner-calibration"
    summary = json.loads((out / "planner_calibration.json").read_text(encoding="utf-8"))
    assert summary["complete"] and summary["frozen"]
    assert summary["choice"] == pc.paper_protocol_candidate().to_mapping()
    # Freezing changed the protocol, not the setup the records were scored under.
    assert summary["setup_id"] == pc._setup_id(summary["episodes"])
