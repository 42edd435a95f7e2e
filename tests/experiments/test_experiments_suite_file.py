"""``experiments run SUITE.yaml``: a Table-1-style comparison on a user's own NetCDF raster.

A tiny suite on the real OC-CCI chlorophyll file around Oahu (``data/``): one episode of IIG-ST and
IIG and the coverage baseline with their median budget, through the CLI, with the report and
figures; the episodes' rows say why each ended.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml
from stipp_testing import data_file

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.cli import main
from stipp_planner.experiments.suite_file import load_suite_file


def write_suite(tmp_path: Path, **extra: object) -> Path:
    doc = {
        "name": "oahu-tiny",
        "netcdf": {"path": str(data_file("oc-cci-chlor_a-oahu-monthly.nc")),
                   "variable": "chlor_a"},
        "scenario": "oahu", "episodes": 1, "planners": ["IIG-ST", "IIG"],
        "coverage": "lemniscate",
        # Iteration caps only (no wall cap), so the loaded machine cannot change a plan.
        "config": {"max_iterations": 40, "max_wall_time": 60.0, "grid_nx": 10, "grid_ny": 10,
                   "grid_nt": 8, "t_max": 248.0},
        "fit_iterations": 10, "fit_dense_points": 60, **extra,
    }
    path = tmp_path / "oahu.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_a_suite_file_runs_table1_style_on_a_users_raster(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    suite_path = write_suite(tmp_path, settings=[[7.0, 400.0]])
    suite = load_suite_file(suite_path)
    (sc,) = suite.scenarios
    assert sc.name == "oahu" and sc.length_unit == "km" and sc.source.variable == "chlor_a"
    assert sc.config.t_max == 248.0 and sc.config.sampling_interval == pytest.approx(248 / 24)
    assert [s.key for s in sc.settings] == ["ls7-lt400"]
    out = tmp_path / "run"
    assert main(["run", str(suite_path), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    assert "3 computed, 0 already done, 0 failed" in capsys.readouterr().out
    with (out / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(r["planner"] for r in rows) == ["IIG", "IIG-ST", "coverage"]
    for r in rows:
        assert r["scenario"] == "oahu" and r["stop"] == "t_max"
        assert int(r["n_observations"]) == 25
        detail = json.loads((out / r["detail"]).read_text())
        assert detail["stop_detail"] == ""
    cov = next(r for r in rows if r["planner"] == "coverage")
    assert cov["pattern"] == "lemniscate"
    fingerprint = json.loads((out / "suite.json").read_text())["fingerprint"]
    assert fingerprint["scenarios"][0]["source"]["variable"] == "chlor_a"
    assert (out / "table1_oahu.md").is_file() and (out / "summary.md").is_file()
    assert any((out / "figures").glob("*.png"))
    # Resume: nothing left to do.
    assert main(["run", str(suite_path), "--out", str(out), "--workers", "1",
                 "--no-progress", "--no-report"]) == 0
    assert "0 computed, 3 already done" in capsys.readouterr().out


def test_suite_file_errors_are_clear(tmp_path: Path) -> None:
    bad = write_suite(tmp_path, colour="red")
    with pytest.raises(ConfigError, match=r"unknown keys \['colour'\]"):
        load_suite_file(bad)
    path = tmp_path / "x.yaml"
    path.write_text("netcdf: {variable: v}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="'path' and 'variable' are required"):
        load_suite_file(path)
    assert main(["run", "no-such-suite"]) == 2
    assert main(["run", str(tmp_path / "missing.yaml")]) == 2
