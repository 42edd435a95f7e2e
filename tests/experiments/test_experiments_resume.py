"""The runner: one CSV row per episode, coverage budget from the informed median, resume."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.experiments.runner import (
    COLUMNS,
    episode_key,
    read_episodes,
    run_suite,
    scenario_world,
)
from stipp_planner.experiments.suites import Scenario, Setting, Suite
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.safe_water import SafeWater


def _tiny_suite(seed: int = 7) -> Suite:
    # Iteration caps bind (not the wall time), so a recomputed episode is identical.
    cfg = PlannerConfig(t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4,
                        max_iterations=4, max_wall_time=30.0, coverage_observations=5,
                        coverage_path_length=300.0)
    sc = Scenario("advection", cfg, "circle", (Setting(30.0, 20.0),), "map units", "time units")
    return Suite("tiny", (sc,), planners=("IIG-ST", "IIG"), episodes=2, seed=seed,
                 fit_iterations=2, fit_dense_points=10)


def _metrics(rows: list[dict[str, str]]) -> dict[tuple, tuple[str, str, str]]:
    return {episode_key(r): (r["rmse_t_max"], r["rmse_all"], r["path_length"]) for r in rows}


def test_run_resume_and_repair(tmp_path) -> None:
    suite = _tiny_suite()
    first = run_suite(suite, tmp_path, workers=1, progress=False)
    assert (first.computed, first.fits, first.skipped, first.failed, first.missing) == (
        5, 1, 0, 0, 0)
    csv_path = tmp_path / "episodes.csv"
    with csv_path.open() as fh:
        assert tuple(csv.DictReader(fh).fieldnames) == COLUMNS
    rows = read_episodes(csv_path)
    keys = {episode_key(r) for r in rows}
    assert keys == {("advection", "ls30-lt20", p, e) for p in ("IIG-ST", "IIG")
                    for e in (0, 1)} | {("advection", "ls30-lt20", "coverage", 0)}
    informed = [r for r in rows if r["planner"] != "coverage"]
    cov = next(r for r in rows if r["planner"] == "coverage")
    # The coverage budget is the informed planners' median observations and path length.
    assert int(cov["budget_observations"]) == round(
        np.median([int(r["n_observations"]) for r in informed]))
    assert float(cov["budget_path_length"]) == pytest.approx(
        np.median([float(r["path_length"]) for r in informed]), rel=1e-5)
    assert float(cov["path_length"]) == pytest.approx(float(cov["budget_path_length"]),
                                                      rel=1e-4)
    # Detail paths are relative to the run directory, so it can be moved.
    assert not rows[0]["detail"].startswith("/")
    detail = json.loads((tmp_path / rows[0]["detail"]).read_text())
    assert np.asarray(detail["samples"]).shape == (int(rows[0]["n_observations"]), 4)
    fits = json.loads((tmp_path / "hyperparameter_fit.json").read_text())
    assert set(fits["advection"]) >= {"coverage", "dense"}
    assert fits["advection"]["dense"]["n_points"] == 10

    before = csv_path.read_bytes()
    again = run_suite(suite, tmp_path, workers=1, progress=False)
    assert (again.computed, again.fits, again.skipped) == (0, 0, 5)
    assert csv_path.read_bytes() == before

    # Drop one row and cut the last line in half, as a run killed mid-write would leave it.
    lines = before.decode().splitlines(keepends=True)
    gone = next(i for i, ln in enumerate(lines) if ",IIG,,1," in ln)
    kept = [ln for i, ln in enumerate(lines) if i != gone]
    cut = kept[-1][: len(kept[-1]) // 2]
    csv_path.write_text("".join(kept[:-1]) + cut)
    assert len(read_episodes(csv_path)) == 3
    third = run_suite(suite, tmp_path, workers=1, progress=False)
    assert (third.computed, third.skipped) == (2, 3)
    assert _metrics(read_episodes(csv_path)) == _metrics(rows)
    runs = [json.loads(ln) for ln in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert [r["computed"] for r in runs] == [5, 0, 2]


def test_resume_refuses_another_suite_definition(tmp_path) -> None:
    (tmp_path / "suite.json").write_text(json.dumps(
        {"fingerprint": _tiny_suite(seed=1).fingerprint(), "episodes": 2}))
    with pytest.raises(ConfigError, match="holds results of a different suite definition"):
        run_suite(_tiny_suite(seed=2), tmp_path, workers=1, progress=False)


def test_read_episodes_rejects_foreign_csv(tmp_path) -> None:
    path = tmp_path / "episodes.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(InvalidInputError, match="expected the columns"):
        read_episodes(path)
    assert read_episodes(tmp_path / "missing.csv") == []


def test_workers_must_be_positive(tmp_path) -> None:
    with pytest.raises(ConfigError, match="workers must be a positive integer, got 0"):
        run_suite(_tiny_suite(), tmp_path, workers=0, progress=False)


def test_safe_water_keeps_short_legs_off_land() -> None:
    from stipp_field_sim.field import segment_is_valid

    field_ = scenario_world("ocean")
    step = 330.0
    safe = SafeWater(field_, buffer=step / 4, resolution=0.05 * field_.cell_size)
    rng = np.random.default_rng(0)
    b = field_.bounds
    checked = 0
    for _ in range(4000):
        p0 = np.array([rng.uniform(b[0], b[1]), rng.uniform(b[2], b[3])])
        ang = rng.uniform(0, 2 * np.pi)
        p1 = p0 + rng.uniform(0, step) * np.array([np.cos(ang), np.sin(ang)])
        mid = 0.5 * (p0 + p1)
        if all(safe(float(p[0]), float(p[1])) for p in (p0, mid, p1)):
            checked += 1
            assert segment_is_valid(field_, p0, p1), (p0, p1)
    assert checked > 1000
    # Land itself and points beside it are not safe; the open ocean is.
    land = np.argwhere(~safe.safe)
    assert land.size and not safe(float(safe.xs[land[0][1]]), float(safe.ys[land[0][0]]))
    assert not safe(b[0] - 1.0, b[2])


def test_wall_time_cap_can_be_raised_and_is_part_of_the_definition(tmp_path, capsys) -> None:
    from stipp_planner.experiments.cli import main
    from stipp_planner.experiments.suites import get_suite

    suite = get_suite("table1", "legacy")
    lifted = suite.with_max_wall_time(600.0)
    assert {sc.config.max_wall_time for sc in suite.scenarios} == {1.0}
    assert {sc.config.max_wall_time for sc in get_suite("table1").scenarios} == {60.0}
    assert {sc.config.max_wall_time for sc in lifted.scenarios} == {600.0}
    # Nothing else changes, and a run directory tells the two apart (resume refuses to mix).
    assert [sc.config.replace(max_wall_time=1.0) for sc in lifted.scenarios] == [
        sc.config for sc in suite.scenarios]
    assert lifted.fingerprint() != suite.fingerprint()
    (tmp_path / "suite.json").write_text(json.dumps(
        {"fingerprint": _tiny_suite().fingerprint(), "episodes": 2}))
    with pytest.raises(ConfigError, match="holds results of a different suite definition"):
        run_suite(_tiny_suite().with_max_wall_time(5.0), tmp_path, workers=1, progress=False)
    for bad in (0.0, -1.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ConfigError, match="max_wall_time must be a positive number"):
            suite.with_max_wall_time(bad)  # type: ignore[arg-type]
    assert main(["run", "quick", "--max-wall-time", "0", "--out", str(tmp_path / "q")]) == 2
    assert "max_wall_time must be a positive number of seconds, got 0.0" in capsys.readouterr().err
    assert not (tmp_path / "q").exists()
