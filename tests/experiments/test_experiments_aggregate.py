"""Table 1 aggregation (mean (std), ddof = 1) and its formats against hand-computed values."""

from __future__ import annotations

import csv
import math

import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.experiments.aggregate import (
    aggregate,
    format_mean_std,
    survey_statistics,
    table_markdown,
    write_tables,
)
from stipp_planner.experiments.runner import COLUMNS


def _row(planner: str, episode: int, ls: float, lt: float, rmse: float, var: float = 0.5,
         in_table: bool = True, scenario: str = "advection") -> dict[str, str]:
    row = {c: "" for c in COLUMNS}
    row.update(scenario=scenario, setting=f"ls{ls:g}-lt{lt:g}", spatial_lengthscale=str(ls),
               temporal_lengthscale=str(lt), in_table=str(int(in_table)), planner=planner,
               episode=str(episode), rmse_t_max=str(rmse), rmse_all=str(2 * rmse),
               variance_t_max=str(var), variance_all=str(var), n_observations="21",
               path_length=str(1000 + 100 * episode), plan_wall_median="0.2",
               episode_wall="3")
    return row


ROWS = [
    _row("IIG-ST", 0, 30, 20, 0.5), _row("IIG-ST", 1, 30, 20, 0.7), _row("IIG-ST", 2, 30, 20, 0.9),
    _row("IIG", 0, 30, 20, 1.0), _row("IIG", 1, 30, 20, 1.0),
    _row("coverage", 0, 30, 20, 0.777),
    _row("IIG", 0, 100, 20, 2.0),
    _row("IIG", 0, 30, 200, 3.0, in_table=False),
]


def test_mean_and_sample_std_per_planner_and_prior() -> None:
    table = aggregate(ROWS)
    # Paper order: IIG, IIG-ST, coverage; within a planner by l_s then l_t.
    assert [(r.planner, r.spatial_lengthscale, r.temporal_lengthscale) for r in table] == [
        ("IIG", 30, 20), ("IIG", 30, 200), ("IIG", 100, 20), ("IIG-ST", 30, 20),
        ("coverage", 30, 20)]
    st = table[3]
    assert st.n == 3 and st.mean["rmse_t_max"] == pytest.approx(0.7)
    assert st.std["rmse_t_max"] == pytest.approx(0.2)  # sqrt((0.04 + 0 + 0.04) / 2)
    assert st.mean["rmse_all"] == pytest.approx(1.4) and st.std["rmse_all"] == pytest.approx(0.4)
    assert table[0].std["rmse_t_max"] == 0.0
    assert math.isnan(table[4].std["rmse_t_max"]) and table[4].n == 1


def test_table_only_drops_figure3_priors_and_scenario_filter() -> None:
    table = aggregate(ROWS, table_only=True)
    assert all(r.temporal_lengthscale != 200 for r in table) and len(table) == 4
    assert aggregate(ROWS, scenario="ocean") == []


def test_paper_cell_format() -> None:
    assert format_mean_std(0.7812, 0.0661) == "0.781 (0.066)"
    assert format_mean_std(0.777, math.nan) == "0.777"
    assert format_mean_std(1236.4, 36.2, 0) == "1236 (36)"


def test_markdown_table_lines() -> None:
    md = table_markdown(aggregate(ROWS, table_only=True), length_unit="km", time_unit="days")
    lines = md.splitlines()
    assert lines[0] == ("| planner | l_s [km] | l_t [days] | n | RMSE t_max | RMSE t_all | "
                        "V t_max | V t_all |")
    assert "| IIG-ST | 30 | 20 | 3 | 0.700 (0.200) | 1.400 (0.400) | 0.500 (0.000) | " \
           "0.500 (0.000) |" in lines
    assert "| coverage | 30 | 20 | 1 | 0.777 | 1.554 | 0.500 | 0.500 |" in lines
    assert len(lines) == 2 + 4


def test_survey_statistics_pool_priors() -> None:
    stats = {(r.scenario, r.planner): r for r in survey_statistics(ROWS)}
    iig = stats[("advection", "IIG")]
    # IIG path lengths over its 4 rows: 1000, 1100, 1000, 1000.
    assert iig.n == 4 and iig.mean["path_length"] == pytest.approx(1025.0)
    assert iig.std["path_length"] == pytest.approx(50.0)


def test_write_tables_csv_round_trip(tmp_path) -> None:
    files = write_tables(ROWS, tmp_path, {"advection": ("map units", "time units")})
    names = sorted(p.name for p in files)
    assert names == ["survey_statistics.md", "table1_advection.csv", "table1_advection.md",
                     "table_all_advection.csv", "table_all_advection.md"]
    with (tmp_path / "table1_advection.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    st = next(r for r in rows if r["planner"] == "IIG-ST")
    assert float(st["rmse_t_max_mean"]) == pytest.approx(0.7)
    assert float(st["rmse_t_max_std"]) == pytest.approx(0.2)
    assert st["rmse_t_max"] == "0.700 (0.200)"
    cov = next(r for r in rows if r["planner"] == "coverage")
    assert cov["rmse_t_max_std"] == "" and cov["n"] == "1"


def test_non_numeric_metric_is_reported() -> None:
    bad = [_row("IIG", 0, 30, 20, 1.0)]
    bad[0]["rmse_t_max"] = "oops"
    with pytest.raises(InvalidInputError, match="expected a number in column 'rmse_t_max', "
                                                "received 'oops'"):
        aggregate(bad)
