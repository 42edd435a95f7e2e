"""The quick suite end to end through the ``experiments`` CLI: outputs complete, well formed."""

from __future__ import annotations

import csv
import json
import math
import time

import numpy as np
import pytest
from matplotlib.image import imread

from stipp_planner.experiments.cli import main
from stipp_planner.experiments.runner import COLUMNS
from stipp_planner.experiments.suites import get_suite

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_quick_suite_end_to_end(tmp_path, capsys) -> None:
    out = tmp_path / "quick"
    tic = time.perf_counter()
    assert main(["run", "quick", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    assert time.perf_counter() - tic < 120.0
    assert "14 computed, 0 already done" in capsys.readouterr().out

    suite = get_suite("quick")
    with (out / "episodes.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == COLUMNS
        rows = list(reader)
    per_scenario = len(suite.planners) * suite.episodes + 1
    assert len(rows) == len(suite.scenarios) * per_scenario
    for sc in suite.scenarios:
        mine = [r for r in rows if r["scenario"] == sc.name]
        assert sorted({r["planner"] for r in mine}) == sorted([*suite.planners, "coverage"])
        assert {r["pattern"] for r in mine if r["planner"] == "coverage"} == {sc.coverage}
        nt = sc.config.grid_nt
        for r in mine:
            for col in ("rmse_t_max", "rmse_all", "variance_t_max", "variance_all",
                        "nlpd_t_max", "nlpd_all", "path_length", "episode_wall"):
                assert math.isfinite(float(r[col])), (col, r[col])
            for col in ("curve_times", "rmse_curve", "variance_curve"):
                assert len(r[col].split()) == nt
            assert r["grid"] == f"{sc.config.grid_nx}x{sc.config.grid_ny}x{nt}"
            detail = json.loads((out / r["detail"]).read_text())
            assert np.asarray(detail["samples"]).shape == (int(r["n_observations"]), 4)

    fits = json.loads((out / "hyperparameter_fit.json").read_text())
    assert sorted(fits) == sorted(sc.name for sc in suite.scenarios)
    for sc in suite.scenarios:
        md = (out / f"table1_{sc.name}.md").read_text().splitlines()
        assert len(md) == 2 + len(suite.planners) + 1
        assert [ln.split("|")[1].strip() for ln in md[2:]] == [
            "IIG", "IIG-ST", "IIG-ST-adaptive", "coverage"]
    with (out / "statistics.csv").open() as fh:
        stats = list(csv.DictReader(fh))
    assert {(s["planner_a"], s["planner_b"]) for s in stats} == {
        ("IIG-ST", "IIG"), ("IIG-ST", "coverage"), ("IIG", "coverage"),
        ("IIG-ST-adaptive", "IIG-ST"), ("IIG-ST-adaptive", "IIG")}
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figures == ["fig2_coverage.png", "fig3_advection.png", "fig3_ocean.png",
                       "fig4_ocean.png", "paths_advection.png", "paths_ocean.png"]
    for name in figures:
        path = out / "figures" / name
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        img = imread(path)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
        assert float(np.std(img[..., :3])) > 0.01  # not blank
    summary = (out / "summary.md").read_text()
    assert "## Table 1, advection" in summary and "figures/fig4_ocean.png" in summary

    # A second run resumes (nothing to do) and the report can be regenerated on its own.
    assert main(["run", "quick", "--out", str(out), "--workers", "2", "--no-progress",
                 "--no-report"]) == 0
    assert "0 computed, 14 already done" in capsys.readouterr().out
    assert main(["report", str(out)]) == 0


def test_cli_rejects_unknown_suite_and_bad_directory(tmp_path, capsys) -> None:
    # SUITE is a name or a suite file (YAML), so an unknown one is an error of its own.
    assert main(["run", "table2"]) == 2
    assert "unknown suite 'table2'; expected one of" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "no episodes.csv rows to report" in capsys.readouterr().err


def test_cli_list_names_every_suite(capsys) -> None:
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for name in ("table1-advection", "table1-ocean", "table1", "quick"):
        assert f"{name}:" in text
