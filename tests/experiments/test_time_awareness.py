"""The time-awareness axis study on a tiny scenario: its points, worlds, merge and statistics."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from stipp_planner.errors import ConfigError
from stipp_planner.experiments import time_awareness as ta
from stipp_planner.experiments.statistics import holm_adjust
from stipp_planner.experiments.suites import advection_scenario
from stipp_planner.experiments.world_calibration import calibrated_world

WORLD_FILE = (Path(__file__).resolve().parents[2] / "docs" / "results_table1"
              / "world-calibration" / "calibration.json")


def test_the_base_point_is_run_once_and_each_point_moves_one_thing() -> None:
    names = [p.name for p in ta.points()]
    assert names == ["temporal-5", "temporal-10", "temporal-20", "mission-200", "mission-400",
                     "domain-750", "domain-1000"]
    base = calibrated_world(WORLD_FILE)
    fast = ta.point_world(ta.AxisPoint("temporal", 5.0), base)
    assert fast.time_scale == pytest.approx(base.time_scale * ta.BASE_TEMPORAL_LENGTHSCALE / 5)
    assert (fast.domain_size, fast.t_end) == (base.domain_size, base.t_end)
    long = ta.point_world(ta.AxisPoint("mission", 400.0), base)
    assert long.t_end == 450.0
    wide = ta.point_world(ta.AxisPoint("domain", 1000.0), base)
    assert (wide.domain_size, wide.resolution, wide.output_resolution) == (
        1000.0, 2 * base.resolution, 2 * base.output_resolution)
    suite = ta.point_suite(ta.AxisPoint("mission", 200.0), base)
    sc = suite.scenarios[0]
    assert sc.config.t_max == 200.0 and sc.world_seeds == ta.WORLD_SEEDS
    assert [(s.spatial_lengthscale, s.temporal_lengthscale) for s in sc.settings] == [
        (ta.BASE_SPATIAL_LENGTHSCALE, 10.0)]
    with pytest.raises(ConfigError, match="axis must be one of"):
        ta.AxisPoint("speed", 1.0)


def test_a_tiny_study_merges_pairs_and_corrects_within_one_family(tmp_path) -> None:
    tiny = advection_scenario(quick=True, protocol="paper")
    tiny = tiny.__class__(**{**tiny.__dict__, "config": tiny.config.replace(
        max_iterations=5, grid_nx=6, grid_ny=6, grid_nt=4)})
    files = ta.run_time_awareness(tmp_path, WORLD_FILE, axes=["temporal"], episodes=2,
                                  workers=1, progress=False, scenario=tiny,
                                  world_seeds=(1,), fit_iterations=2)
    assert [f.name for f in files] == ["episodes.csv", "statistics.csv", "summary.md",
                                       "difference_vs_axis.png"]
    rows = list(csv.DictReader((tmp_path / "episodes.csv").open(encoding="utf-8")))
    assert len(rows) == 3 * 2 * 2 and {r["axis"] for r in rows} == {"temporal"}
    stats = list(csv.DictReader((tmp_path / "statistics.csv").open(encoding="utf-8")))
    # The base point appears on every axis of the table, counted once in the family.
    assert {(s["axis"], float(s["value"])) for s in stats} >= {
        ("temporal", 5.0), ("temporal", 10.0), ("temporal", 20.0), ("mission", 100.0),
        ("domain", 500.0)}
    temporal = sorted((s for s in stats if s["axis"] == "temporal"),
                      key=lambda s: float(s["value"]))
    raw = [float(s[f"{m}_p"]) for s in temporal for m in ("rmse_t_max", "rmse_all")]
    holm = [float(s[f"{m}_p_holm"]) for s in temporal for m in ("rmse_t_max", "rmse_all")]
    want = holm_adjust(raw)
    for got, exp in zip(holm, want, strict=True):
        assert (math.isnan(got) and math.isnan(exp)) or got == pytest.approx(exp)
    for s in temporal:
        assert int(s["pairs"]) == 2 and float(s["fitted_temporal_lengthscale"]) > 0
    assert "p Holm" in (tmp_path / "summary.md").read_text(encoding="utf-8")
