"""The planner's and the mapper's /diagnostics counters, level and message, without DDS."""

from __future__ import annotations

import numpy as np
from stipp_testing import LogLines

from stipp_contract.callback_guard import CallbackGuard
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.gp.bounded import BoundedPolicy, BoundedSpatioTemporalGP
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes.common import SampleGate
from stipp_planner.nodes.diagnostics_summary import (
    PlannerState,
    mapper_memory_mb,
    mapper_summary,
    planner_summary,
)
from stipp_planner.nodes.gp_feed import GPFeed
from stipp_planner.nodes.health_levels import ERROR, OK, WARN, HealthLevels
from stipp_planner.nodes.planning_samples import PlanningSamples
from stipp_planner.nodes.sample_inbox import SampleInbox
from stipp_planner.planning.fleet_turns import FleetTurns
from stipp_planner.planning.replan_scheduler import ReplanScheduler

HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
VALUES = {"max_memory_mb": 512.0, "grid_nx": 25, "grid_ny": 25}


def gate() -> SampleGate:
    return SampleGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map")


def admitted(g: SampleGate, n: int) -> None:
    for i in range(n):
        assert g.admit(10.0 + i, 10.0, 1.0, 0.0, 0.1, "map", 1.0) is None


def mapper(g: SampleGate, gp: object, feed: GPFeed, inbox: SampleInbox,
           values: dict[str, float] = VALUES) -> tuple[dict[str, object], str, int]:
    return mapper_summary(g, gp, feed, inbox, CallbackGuard(LogLines()), HealthLevels(),
                          geo_counts={"fixes_rejected": 0}, held_for_clock=2, refit_failures=1,
                          posterior_skipped=0, map_view_skipped=3, wall=0.0, now=12.5,
                          values=values)


def test_the_mapper_counters_add_up_and_the_message_counts_the_samples() -> None:
    g, gp, feed, inbox = gate(), SpatioTemporalGP(HYPER), GPFeed(512.0, 625), SampleInbox()
    admitted(g, 3)
    g.admit(10.0, 10.0, 1.0, 0.0, 0.1, "map", 1.0)  # a duplicate
    gp.add_observations(np.array([[10.0, 10.0, 1.0]]), np.zeros(1))
    feed.pending = [(SampleMsg(), 0.0), (SampleMsg(), 0.0)]
    feed.newest_stamp = 10.0
    inbox.put([SampleMsg()], 0.0)
    counts, message, level = mapper(g, gp, feed, inbox)
    assert counts["accepted"] == counts["samples_in_gp"] + counts["pending"] == 3
    assert counts["duplicate"] == 1 and counts["inbox"] == 1 and counts["received"] == 1
    assert counts["held_for_clock"] == 2 and counts["refit_failures"] == 1
    assert counts["map_view_skipped"] == 3 and counts["fixes_rejected"] == 0
    assert counts["newest_sample_age_s"] == "2.500" and counts["callback_errors"] == 0
    assert counts["update_latency_ms_p50"] == "nan"  # nothing went through the feed
    assert (message, level) == ("3 accepted, 1 rejected", OK)
    assert not any(key.startswith("bounded_") for key in counts)


def test_the_mapper_level_follows_its_memory_and_a_bounded_gp_adds_its_summary() -> None:
    g, feed, inbox = gate(), GPFeed(512.0, 625), SampleInbox()
    gp = SpatioTemporalGP(HYPER)
    gp.add_observations(np.column_stack([np.arange(100.0), np.zeros(100), np.zeros(100)]),
                        np.zeros(100))
    need = mapper_memory_mb(100, 625)
    assert need == (8.0 * 100**2 + 24.0 * 100 * 625) / 2**20
    _, message, level = mapper(g, gp, feed, inbox, {**VALUES, "max_memory_mb": need * 0.9})
    assert level == ERROR and "max_memory_mb" in message
    bounded = BoundedSpatioTemporalGP(HYPER, BoundedPolicy())
    counts, _, _ = mapper(g, bounded, feed, inbox)
    assert counts["samples_in_gp"] == 0 and any(k.startswith("bounded_") for k in counts)


def planner(state: PlannerState, schedule: ReplanScheduler | None = None,
            turns: FleetTurns | None = None) -> tuple[dict[str, object], str, int]:
    g = gate()
    admitted(g, 4)
    schedule = schedule or ReplanScheduler(interval=10.0, t_max=100.0,
                                           sample_wait_timeout=5.0, stale_timeout=20.0)
    return planner_summary(g, PlanningSamples(), schedule, turns, HealthLevels(), 100.0,
                           state, pose_counts={"pose_jump": 1}, geo_counts={},
                           guard_counts={"callback_errors": 0}, goal_counts={"goals_sent": 2})


def state(**kw: object) -> PlannerState:
    base = {"planning": False, "standby": False, "rivals": "", "received": 4,
            "held_for_clock": 0, "waypoints_publishers": 1, "clock_problem": "",
            "pose_stamps_far": 0, "last_plan_wall": None, "stale_timeout": 20.0,
            "max_wall_time": 5.0}
    return PlannerState(**{**base, **kw})


def test_the_planner_counters_and_its_quiet_message() -> None:
    counts, message, level = planner(state(planning=True))
    assert counts["accepted"] == 4 and counts["pose_jump"] == 1 and counts["goals_sent"] == 2
    assert counts["planning"] == "true" and counts["standby"] == "false"
    assert counts["holding_last_plan"] == "false" and counts["waypoints_publishers"] == 1
    assert "fleet_turns_skipped" not in counts
    assert (message, level) == ("4 accepted, 0 rejected", OK)
    counts, _, _ = planner(state(), turns=FleetTurns(2, 1, 30.0, 10.0))
    assert counts["fleet_turns_skipped"] == 0 and counts["fleet_silent"] == 0


def test_the_planner_message_names_the_rivals_first_then_the_clock_then_the_health() -> None:
    _, message, level = planner(state(last_plan_wall=12.0))  # 2.4 x max_wall_time
    assert level == ERROR and "2.4 x max_wall_time" in message
    _, message, level = planner(state(last_plan_wall=12.0, clock_problem="stamps off"))
    assert (message, level) == ("stamps off", ERROR)
    _, message, level = planner(state(clock_problem="stamps off",
                                      rivals="2 publishers on /waypoints"))
    assert (message, level) == ("2 publishers on /waypoints", WARN)


def test_a_planner_holding_its_last_plan_warns() -> None:
    schedule = ReplanScheduler(interval=10.0, t_max=100.0, sample_wait_timeout=5.0,
                               stale_timeout=20.0)
    schedule.holding = True
    counts, message, level = planner(state(), schedule)
    assert counts["holding_last_plan"] == "true"
    assert (message, level) == ("holding the last plan: no samples", WARN)
