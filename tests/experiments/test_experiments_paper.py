"""The paper's Table 1 transcription and the ordering / ratio comparison."""

from __future__ import annotations

import pytest

from stipp_planner.experiments.paper import (
    PAPER_TABLE1,
    ordering_comparison,
    ordering_markdown,
    paper_table_markdown,
    side_by_side_markdown,
)


def test_transcription_spot_checks() -> None:
    assert PAPER_TABLE1[("advection", "IIG-ST", 30.0, 20.0)]["rmse_t_max"] == (0.733, 0.089)
    assert PAPER_TABLE1[("ocean", "coverage", 100.0, 100.0)]["rmse_all"][0] == 4.56
    assert "variance_t_max" not in PAPER_TABLE1[("ocean", "IIG", 5.0, 100.0)]
    assert len([k for k in PAPER_TABLE1 if k[0] == "advection"]) == 12
    assert len([k for k in PAPER_TABLE1 if k[0] == "ocean"]) == 9
    md = paper_table_markdown("ocean").splitlines()
    assert md[0] == "| planner | l_s | l_t | RMSE t_max | RMSE t_all |"
    assert "| coverage | 5 | 100 | 3.826 | 6.238 |" in md


def _row(planner: str, rmse: float, episode: int = 0) -> dict[str, str]:
    return {"scenario": "advection", "setting": "ls30-lt20", "planner": planner,
            "spatial_lengthscale": "30", "temporal_lengthscale": "20", "in_table": "1",
            "episode": str(episode), "rmse_t_max": str(rmse), "rmse_all": str(rmse),
            "variance_t_max": str(rmse), "variance_all": "0.5"}


def test_ordering_and_ratios_against_hand_values() -> None:
    rows = [_row("IIG-ST", 0.4), _row("IIG-ST", 0.6, 1), _row("IIG", 1.0),
            _row("coverage", 0.8), _row("IIG-ST-adaptive", 0.1)]
    comp = {r.metric: r for r in ordering_comparison(rows, "advection")}
    assert set(comp) == {"rmse_t_max", "rmse_all", "variance_t_max", "variance_all"}
    r = comp["rmse_t_max"]
    # Paper: IIG-ST 0.733 < coverage 0.777 < IIG 0.781; ours: 0.5 < 0.8 < 1.0.
    assert r.paper_order == "IIG-ST < coverage < IIG" and r.our_order == r.paper_order
    assert r.same_best and r.same_order
    assert r.paper_st_vs_iig == pytest.approx(0.733 / 0.781)
    assert r.our_st_vs_iig == pytest.approx(0.5)
    assert r.our_st_vs_coverage == pytest.approx(0.625)
    # Variance at t_max: the paper ties IIG and IIG-ST at 0.686 (tie broken in table order)
    # with coverage lowest; ours puts IIG-ST first.
    v = comp["variance_t_max"]
    assert v.paper_order == "coverage < IIG < IIG-ST" and not v.same_best
    # The variance over all times is 0.5 for every planner here: ties keep the table order.
    assert comp["variance_all"].our_order == "IIG < IIG-ST < coverage"
    assert "| 30 | 20 | rmse_t_max | IIG-ST < coverage < IIG |" in ordering_markdown(
        list(comp.values()))


def test_side_by_side_cells() -> None:
    rows = [_row("IIG-ST", 0.4), _row("IIG-ST", 0.6, 1), _row("IIG-ST-adaptive", 0.1)]
    lines = side_by_side_markdown(rows, "advection").splitlines()
    assert lines[0].startswith("| planner | l_s | l_t | RMSE t_max ours / paper |")
    assert ("| IIG-ST | 30 | 20 | 0.500 (0.141) / 0.733 (0.089) | 0.500 (0.141) / 1.092 "
            "(0.064) |") in "\n".join(lines)
    assert any(ln.startswith("| IIG-ST-adaptive | 30 | 20 | 0.100 / - |") for ln in lines)
    assert any(ln.startswith("| coverage | 100 | 100 | - / 0.721 |") for ln in lines)
    assert len(lines) == 2 + 12 + 1
