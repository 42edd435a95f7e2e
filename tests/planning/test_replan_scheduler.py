"""The planner's replanning schedule (planning.replan_scheduler), without DDS."""

from __future__ import annotations

import math

import pytest

from stipp_planner.planning.replan_scheduler import ReplanScheduler, instant_index, nearest_index


def sched(**kw: float) -> ReplanScheduler:
    settings = dict(interval=10.0, t_max=100.0, sample_wait_timeout=5.0, stale_timeout=30.0)
    settings.update(kw)
    return ReplanScheduler(**settings)


def test_plans_at_each_instant_once_pose_and_sample_are_in() -> None:
    s = sched()
    assert s.decide(0.0, None, 0.0).action == "idle"          # no pose yet
    assert s.decide(0.0, 0.0, 0.0).action == "idle"           # no sample stamped >= 0
    s.sample_arrived(0.0, 0.1)
    d = s.decide(0.0, 0.0, 0.2)
    assert (d.action, d.k, d.t_k, d.waited_out) == ("plan", 0, 0.0, False)
    s.planned(0, 0.3)
    s.published(0.0)
    assert s.decide(5.0, 5.0, 1.0).action == "idle"           # planned k = 0 already
    assert s.decide(10.0, 9.5, 2.0).action == "idle"          # pose not yet at t_1
    s.sample_arrived(10.0, 2.0)
    d = s.decide(10.0, 10.0, 2.1)
    assert (d.action, d.k) == ("plan", 1)


def test_plans_without_the_sample_after_the_wait() -> None:
    s = sched()
    assert s.decide(0.0, 0.0, 100.0).action == "idle"
    assert s.decide(0.0, 0.0, 104.9).action == "idle"
    d = s.decide(0.0, 0.0, 105.0)
    assert d.action == "plan" and d.waited_out


def test_joins_at_the_current_instant_and_stops_at_t_max() -> None:
    s = sched()
    s.sample_arrived(73.0, 0.0)
    d = s.decide(73.0, 73.0, 0.0)
    assert (d.action, d.k, d.t_k) == ("plan", 7, 70.0)
    s.planned(7, 0.0)
    d = s.decide(100.0, 100.0, 1.0)
    assert d.action == "done" and s.done
    assert s.decide(110.0, 110.0, 2.0).action == "idle"
    # A longer t_max (a parameter change) re-opens the mission.
    s = s.rebuilt(t_max=200.0)
    s.sample_arrived(110.0, 2.0)
    assert s.decide(110.0, 110.0, 3.0).action == "plan"


def test_open_ended_never_stops() -> None:
    s = sched(t_max=math.inf)
    s.sample_arrived(1e6, 0.0)
    d = s.decide(1e6, 1e6, 0.0)
    assert (d.action, d.k) == ("plan", 100_000)


def test_holds_when_samples_stop_and_resumes() -> None:
    s = sched(stale_timeout=3.0)
    s.sample_arrived(0.0, 0.0)
    s.decide(0.0, 0.0, 0.0)
    s.planned(0, 1.0)
    s.published(0.0)
    assert s.check_stale(2.9) is None
    silent = s.check_stale(3.5)
    assert silent == pytest.approx(3.5) and s.holding
    d = s.decide(10.0, 10.0, 5.0)
    assert (d.action, d.k) == ("hold", 1)
    assert s.decide(10.0, 10.0, 5.1).action == "idle"         # one hold status per instant
    assert s.sample_arrived(10.0, 6.0) is True and not s.holding
    assert s.decide(10.0, 10.0, 6.1).action == "plan"


def test_shift_restarts_the_schedule_for_a_new_mission_start() -> None:
    s = sched()
    s.sample_arrived(1.8e9, 0.0)     # mission_start 0 on a wall clock: survey time ~1.8e9
    assert s.decide(1.8e9, 1.8e9, 0.0).action == "done"
    s.shift(1.8e9 - 5.0)             # mission_start moved to 5 s before now
    assert not s.done and s.latest_sample_t == pytest.approx(5.0)
    d = s.decide(5.0, 5.0, 1.0)
    assert (d.action, d.k) == ("plan", 0)


def test_replan_now_after_a_rejection() -> None:
    s = sched()
    s.sample_arrived(0.0, 0.0)
    s.decide(0.0, 0.0, 0.0)
    s.planned(0, 0.0)
    assert not s.replan_now(3)                      # not the instant last planned
    assert s.replan_now(0) and s.attempt == 1
    d = s.decide(0.0, 0.0, 0.1)
    assert (d.action, d.k) == ("plan", 0)


def test_planning_never_restarts_the_silence() -> None:
    """Issue 25: a plan every 10 s restarted a 30 s stale_timeout, so a dead sensor never held."""
    s = sched(stale_timeout=8.0)
    s.sample_arrived(0.0, 0.0)
    s.decide(0.0, 0.0, 0.0)
    s.planned(0, 2.0)
    s.published(0.0)
    for wall in (3.0, 5.0, 7.9):
        assert s.check_stale(wall) is None
    s.planned(1, 7.95)                               # another plan from the old data
    silent = s.check_stale(8.1)
    assert silent == pytest.approx(8.1) and s.holding
    assert s.silence(35.0) == pytest.approx(35.0)    # what the status says: the true silence


def test_one_rule_for_the_index_of_an_instant() -> None:
    assert [instant_index(t, 10.0) for t in (0.0, 9.999, 9.9999995, 10.0, 25.0)] == \
        [0, 0, 1, 1, 2]
    assert [nearest_index(t, 10.0) for t in (4.0, 6.0, 19.9999, 20.0)] == [0, 1, 2, 2]
    s = sched(interval=10.0)
    s.k = 3
    assert s.t_k == 30.0
    assert s.instant_at(20.0000005) == 2 and s.instant_at(20.5) is None
