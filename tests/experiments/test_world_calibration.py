"""The world calibration: scores of the coverage circle, resumable, coarse to fine (issue 30)."""

from __future__ import annotations

import json
import math

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments import world_calibration as wc
from stipp_planner.experiments.world_calibration import Candidate, run_calibration

TINY = {"parcel_radius": (30.0,), "parcel_speed": (5.0,), "viscosity": (0.2,),
        "diffusivity": (0.2, 2.0), "time_scale": (0.5,), "span": (120.0,)}


def _refuse(candidate, seeds):
    raise AssertionError(f"recomputed {candidate.key()} on {seeds}")


def test_a_tiny_grid_scores_the_circle_and_a_rerun_recomputes_nothing(tmp_path) -> None:
    first = run_calibration(tmp_path, grid=TINY, world_seeds=(1,), fine_stages=0,
                            confirm_top=1, confirm_seeds=(2,))
    assert first["complete"] and first["computed_now"] == 3 and first["scored"] == 3
    lines = (tmp_path / "calibration.jsonl").read_text().splitlines()
    recs = [json.loads(ln) for ln in lines]
    assert [r["stage"] for r in recs] == ["coarse", "coarse", "confirm"]
    assert {r["params"]["diffusivity"] for r in recs[:2]} == {0.2, 2.0}
    # The confirmation rescored the search's best on the other world, and the choice is it.
    search_best = min(recs[:2], key=lambda r: r["objective"])
    assert recs[2]["key"] == search_best["key"] and recs[2]["world_seeds"] == [2]
    assert first["chosen_from"] == "confirm" and first["best"]["world_seeds"] == [2]
    # What each target alone would pick, from the search's records.
    trade = first["tradeoff"]
    assert trade["fit_only"]["worst_relative_error"] == min(
        r["worst_relative_error"] for r in recs[:2])
    gapped = [r for r in recs[:2] if r["prior_gap"] >= wc.MIN_PRIOR_GAP]
    assert trade["n_with_gap"] == len(gapped)
    assert (trade["gap_only"] is None) == (not gapped)
    for r in recs:
        assert len(r["rmse_t_max"]) == len(r["rmse_all"]) == 4
        assert all(0.0 < v < 3.0 for v in r["rmse_t_max"] + r["rmse_all"])
        # The score is what the record says it is, against the paper's coverage row.
        paper = [v for prior in wc.PRIORS for v in wc.PAPER_COVERAGE[prior]]
        mine = [v for pair in zip(r["rmse_t_max"], r["rmse_all"], strict=True) for v in pair]
        assert r["worst_relative_error"] == pytest.approx(
            max(abs(m - p) / p for m, p in zip(mine, paper, strict=True)))
        assert r["prior_gap"] == pytest.approx(r["rmse_t_max"][0] - r["rmse_t_max"][1])
        assert r["commit"] and isinstance(r["dirty"], bool) and r["cpu_model"]
        assert r["kernel_build"] and r["world"]["resolution"] == wc.FIXED["resolution"]
    before = (tmp_path / "calibration.jsonl").read_bytes()
    again = run_calibration(tmp_path, grid=TINY, world_seeds=(1,), fine_stages=0,
                            confirm_top=1, confirm_seeds=(2,), scorer=_refuse)
    assert again["computed_now"] == 0 and again["complete"]
    assert again["best"] == first["best"]
    assert (tmp_path / "calibration.jsonl").read_bytes() == before
    chosen = wc.calibrated_world(tmp_path / "calibration.json")
    assert chosen.world_seed is None and chosen.t_end == 120.0
    assert "targets met" in (tmp_path / "calibration.md").read_text()


def _fake(candidate: Candidate, seeds) -> dict:
    # A smooth bowl with its minimum at radius 20, impulse 8: the fine stages walk to it.
    obj = abs(math.log(candidate.parcel_radius / 20.0)) + abs(
        math.log(candidate.parcel_speed / 8.0))
    return {"key": candidate.key(), "params": {**vars(candidate)}, "world_seeds": list(seeds),
            "world": {}, "objective": obj, "meets": obj < 0.01, "wall_s": 0.0}


GRID = {"parcel_radius": (10.0, 40.0), "parcel_speed": (4.0, 16.0), "viscosity": (0.2,),
        "diffusivity": (0.2,), "time_scale": (1.0,), "span": (100.0,)}


def test_a_capped_search_resumes_where_it_stopped_and_refines_deterministically(
        tmp_path) -> None:
    calls: list[tuple] = []

    def counting(c, s):
        calls.append((c.key(), tuple(s)))
        return _fake(c, s)

    capped = run_calibration(tmp_path / "a", grid=GRID, fine_stages=2, fine_top=1,
                             max_minutes=0.0, scorer=counting)
    assert not capped["complete"] and capped["scored"] == 0 and not calls
    resumed = run_calibration(tmp_path / "a", grid=GRID, fine_stages=2, fine_top=1,
                              scorer=counting)
    whole = run_calibration(tmp_path / "b", grid=GRID, fine_stages=2, fine_top=1,
                            scorer=_fake)
    assert resumed["complete"] and resumed["best"]["key"] == whole["best"]["key"]
    assert len(calls) == len(set(calls)) == whole["scored"]
    # Coarse 4, then one-at-a-time moves around the best: it gets closer each stage.
    stages = [json.loads(ln)["stage"] for ln in
              (tmp_path / "b" / "calibration.jsonl").read_text().splitlines()]
    assert stages.count("coarse") == 4 and "fine-1" in stages and "fine-2" in stages
    assert stages.count("confirm") == 3 and stages[-3:] == ["confirm"] * 3
    coarse_best = min(_fake(Candidate(r, s, 0.2, 0.2, 1.0, 100.0), ())["objective"]
                      for r in (10.0, 40.0) for s in (4.0, 16.0))
    assert whole["best"]["objective"] < coarse_best


def test_a_grid_without_every_parameter_is_refused(tmp_path) -> None:
    with pytest.raises(ConfigError, match="grid must give positive values for each of"):
        run_calibration(tmp_path, grid={"parcel_radius": (10.0,)}, scorer=_fake)


def test_a_moved_span_stays_a_whole_number_of_frames() -> None:
    c = Candidate(30.0, 10.0, 0.2, 2.0, 1.0, 150.0)
    assert c.moved("span", 1.278).span == 192.0 and c.moved("span", 1 / 1.278).span == 117.0
    assert c.moved("parcel_radius", 1.278).parcel_radius == 38.34
    wc.candidate_world(c.moved("span", 1.278), 1)  # a valid world


def test_the_committed_choice_reproduces_its_recorded_score_on_a_world() -> None:
    from pathlib import Path

    path = (Path(__file__).resolve().parents[2] / "docs" / "results_table1"
            / "world-calibration" / "calibration.json")
    doc = json.loads(path.read_text())
    best = doc["best"]
    world = wc.calibrated_world(path)
    cand = Candidate(**best["params"])
    assert wc.candidate_world(cand) == world  # the choice is the candidate's world
    again = wc.score_candidate(cand, best["world_seeds"][:1])
    assert again["per_seed"][0] == best["per_seed"][0]


def test_a_suite_runs_each_calibrated_world_with_the_step_it_was_scored_with() -> None:
    from pathlib import Path

    from stipp_field_sim.advection_diffusion import resolved_substeps
    from stipp_planner.experiments.runner import scenario_world

    path = (Path(__file__).resolve().parents[2] / "docs" / "results_table1"
            / "world-calibration" / "calibration.json")
    world = wc.calibrated_world(path)
    assert world.substeps == 0  # automatic: sized per world
    cand = Candidate(**json.loads(path.read_text())["best"]["params"])
    for seed in (1, 3):
        suite_world = scenario_world("advection", None, world, seed).config
        assert suite_world == wc.candidate_world(cand, seed)
        assert resolved_substeps(suite_world) == wc.stable_substeps(suite_world)
