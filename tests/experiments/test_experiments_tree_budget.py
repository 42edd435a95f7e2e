"""The tree-budget study: one resumable suite per (setting, budget), merged with its budget."""

from __future__ import annotations

import csv
import dataclasses

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.runner import COLUMNS
from stipp_planner.experiments.suites import Scenario, advection_scenario
from stipp_planner.experiments.tree_budget import (
    BUDGET_COLUMNS,
    budget_suite,
    parse_setting,
    run_tree_budget,
)


def test_budget_suite_moves_only_the_iteration_budget() -> None:
    a, b = budget_suite(50, [(30.0, 20.0)], 3), budget_suite(4000, [(30.0, 20.0)], 3)
    ca, cb = a.scenarios[0].config, b.scenarios[0].config
    assert (ca.max_iterations, cb.max_iterations) == (50, 4000)
    assert ca.replace(max_iterations=4000) == cb  # step, radius, batch size ... unchanged
    assert (ca.steer, ca.batch_size, a.protocol) == ("rrt", 16, "paper")
    assert a.planners == ("IIG-ST", "IIG")
    with pytest.raises(ConfigError, match="tree budget must be a positive integer, got 0"):
        budget_suite(0, [(30.0, 20.0)], 3)
    with pytest.raises(ConfigError, match="needs at least one"):
        budget_suite(5, [], 3)
    assert parse_setting("30:20") == (30.0, 20.0)
    for bad in ("30", "30:x", "30:-1", "a:b:c"):
        with pytest.raises(ConfigError, match="a setting"):
            parse_setting(bad)


def _tiny() -> Scenario:
    sc = advection_scenario(protocol="paper")
    return dataclasses.replace(sc, config=sc.config.replace(
        t_max=20.0, grid_nx=4, grid_ny=4, grid_nt=4, coverage_observations=5,
        coverage_path_length=300.0))


def test_tiny_study_merges_budgets_and_pairs_episodes(tmp_path, capsys) -> None:
    files = run_tree_budget(tmp_path, budgets=(3, 1), settings=[(30.0, 20.0)], episodes=2,
                            workers=1, progress=False, scenario=_tiny())
    assert sorted(p.name for p in files) == ["difference_vs_budget.png", "episodes.csv",
                                             "statistics.csv", "summary.md"]
    assert "tree budget 1, ls30-lt20: 5 computed" in capsys.readouterr().out
    with (tmp_path / "episodes.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == BUDGET_COLUMNS == (*COLUMNS, "tree_budget")
        rows = list(reader)
    # Informed rows only, two planners x two episodes per budget; the budget binds.
    assert sorted((r["tree_budget"], r["planner"], r["episode"]) for r in rows) == sorted(
        (b, p, e) for b in ("1", "3") for p in ("IIG-ST", "IIG") for e in ("0", "1"))
    for r in rows:
        assert float(r["iterations_median"]) == float(r["tree_budget"])
        assert (tmp_path / r["detail"]).is_file()
    with (tmp_path / "statistics.csv").open() as fh:
        stats = list(csv.DictReader(fh))
    assert [(s["tree_budget"], s["setting"], s["pairs"]) for s in stats] == [
        ("1", "ls30-lt20", "2"), ("3", "ls30-lt20", "2")]
    assert "| 3 | ls30-lt20 | 2 |" in (tmp_path / "summary.md").read_text()
    # A rerun resumes: nothing is computed again.
    run_tree_budget(tmp_path, budgets=(1, 3), settings=[(30.0, 20.0)], episodes=2, workers=1,
                    progress=False, scenario=_tiny())
    assert capsys.readouterr().out.count("0 computed, 5 already done") == 2
