"""The fleet suite: paired episodes of 1 and 2 vehicles through the installed ``experiments``."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess

import pytest

from stipp_planner.experiments.fleet_suite import COLUMNS, fleet_configs

pytestmark = pytest.mark.skipif(shutil.which("experiments") is None,
                                reason="the experiments console script is not installed")


def test_fleet_configs_are_the_table1_protocol() -> None:
    plan, evaluation = fleet_configs("paper", quick=False)
    assert plan == evaluation
    assert (plan.spatial_lengthscale, plan.temporal_lengthscale) == (30.0, 20.0)
    assert (plan.steer, plan.max_iterations, plan.batch_size) == ("rrt", 200, 16)
    assert abs(plan.outputscale - 0.6931) < 1e-4
    quick, evaluation = fleet_configs("paper", quick=True)
    assert (quick.grid_nx, quick.max_iterations) == (8, 20)
    assert (evaluation.grid_nx, evaluation.grid_nt) == (25, 50)


def _run(out, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["experiments", "fleet", "--quick", "--episodes", "2", "--robots", "1", "2",
         "--out", str(out), *extra],
        capture_output=True, text=True, timeout=600, env=os.environ.copy(), check=False)


def test_quick_suite_pairs_episodes_and_resumes(tmp_path) -> None:
    out = tmp_path / "fleet"
    first = _run(out, "--workers", "2")
    assert first.returncode == 0, first.stderr
    with (out / "episodes.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == COLUMNS
        rows = list(reader)
    # N = 1: coordinated IIG-ST and the circle; N = 2: both IIG-ST and the split circle.
    cells = [("1", "IIG-ST seq"), ("1", "circle split"), ("2", "IIG-ST ind"),
             ("2", "IIG-ST seq"), ("2", "circle split")]
    assert sorted((r["robots"], r["method"], r["episode"]) for r in rows) == sorted(
        (*c, e) for c in cells for e in ("0", "1"))
    for r in rows:
        assert 0.0 < float(r["rmse_t_max"]) < 10.0
        # One vehicle samples alone: no simultaneous pair, no duplication figure.
        assert (r["duplication"] == "") == (r["robots"] == "1")
        if r["robots"] == "2":
            assert float(r["duplication"]) > 0.0
    stats = (out / "statistics.md").read_text()
    assert "| N=2 IIG-ST seq | N=2 IIG-ST ind | RMSE t_max | 2 |" in stats
    assert "| N=2 IIG-ST seq | N=2 IIG-ST ind | simultaneous distance [map units] | 2 |" in stats
    # One vehicle has no simultaneous samples: no such comparison against N = 1.
    assert "| N=2 circle split | N=1 circle split | simultaneous distance" not in stats
    assert (out / "fleet.png").stat().st_size > 10_000
    assert "| 2 | IIG-ST seq | 2 |" in (out / "table.md").read_text()
    # A rerun computes nothing and reports the same rows.
    before = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    again = _run(out, "--no-figures")
    assert again.returncode == 0, again.stderr
    assert re.search(r"episode \d+:", again.stdout) is None  # no survey was run again
    assert "10 surveys" in again.stdout
    after = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert after == before


def test_invalid_options_are_refused(tmp_path) -> None:
    bad = subprocess.run(["experiments", "fleet", "--robots", "0", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120, check=False)
    assert bad.returncode == 2
    assert "--robots must be >= 1" in bad.stderr
