"""The /diagnostics level by stated thresholds (nodes.health_levels), without DDS (issue 25)."""

from __future__ import annotations

import pytest

from stipp_planner.nodes.health_levels import ERROR, OK, THRESHOLDS, WARN, HealthLevels, Vitals


def test_all_well_is_ok() -> None:
    level, reasons = HealthLevels().decide(0.0, Vitals(
        received=100, rejected=3, silence=1.0, stale_timeout=20.0, plan_wall=4.0,
        max_wall_time=5.0, memory_mb=10.0, max_memory_mb=100.0))
    assert (level, reasons) == (OK, [])


@pytest.mark.parametrize("received,rejected,want", [
    (24, 16, WARN), (24, 5, OK), (24, 6, WARN), (100, 95, ERROR), (9, 9, OK),
])
def test_rejected_fraction(received: int, rejected: int, want: int) -> None:
    level, reasons = HealthLevels().decide(0.0, Vitals(received=received, rejected=rejected))
    assert level == want
    if want:
        assert reasons == [f"{rejected} of the last {received} samples rejected "
                           f"({rejected / received:.0%}; see the counters by reason)"]


def test_rejected_fraction_is_over_the_recent_window() -> None:
    h = HealthLevels()
    assert h.decide(0.0, Vitals(received=100, rejected=90))[0] == ERROR
    window = THRESHOLDS["rejected_window_s"]
    for t in range(1, 200):           # good inputs for a long while
        level, _ = h.decide(float(t), Vitals(received=100 + 10 * t, rejected=90))
    assert level == OK
    level, reasons = h.decide(200.0 + window, Vitals(received=100 + 10 * 199 + 40,
                                                     rejected=90 + 40))
    assert level == ERROR and reasons[0].startswith("40 of the last 40 samples rejected")


def test_staleness_mission_overrun_memory() -> None:
    h = HealthLevels()
    assert h.decide(0.0, Vitals(silence=21.0, stale_timeout=20.0))[0] == WARN
    assert h.decide(0.0, Vitals(silence=61.0, stale_timeout=20.0))[0] == ERROR
    level, reasons = h.decide(0.0, Vitals(mission_over=True))
    assert level == WARN and reasons == ["mission over (t_max reached): no further plans"]
    level, reasons = h.decide(0.0, Vitals(plan_wall=7.0, max_wall_time=5.0))
    assert level == WARN and reasons == ["the last plan took 7.00 s, 1.4 x max_wall_time 5 s"]
    assert h.decide(0.0, Vitals(plan_wall=5.4, max_wall_time=5.0))[0] == OK
    assert h.decide(0.0, Vitals(plan_wall=10.5, max_wall_time=5.0))[0] == ERROR
    assert h.decide(0.0, Vitals(memory_mb=80.0, max_memory_mb=100.0))[0] == WARN
    assert h.decide(0.0, Vitals(memory_mb=100.0, max_memory_mb=100.0))[0] == ERROR


def test_worst_reason_first() -> None:
    level, reasons = HealthLevels().decide(0.0, Vitals(
        mission_over=True, plan_wall=11.0, max_wall_time=5.0))
    assert level == ERROR and reasons[0].startswith("the last plan took 11.00 s")
    assert reasons[1].startswith("mission over")
