"""Stamps against the node's clock (planning.stamp_watch, PoseGate, SampleGate), without DDS.

Issue 25, "Clocks": one pose stamped an hour ahead set the mission start and ended the mission;
a driver that stamps 0 (or any constant) ended it silently; ``nanosec`` = 2**32 - 1 was accepted.
"""

from __future__ import annotations

import math

import pytest

from stipp_planner.nodes.common import SampleGate
from stipp_planner.planning.pose_gate import PoseGate
from stipp_planner.planning.stamp_watch import (
    STAMP_FIX,
    StampWatch,
    near_clock,
    stamp_nanosec_problem,
)

NOW = 1_766_000_000.0  # a wall-clock ROS time [s]
BOUNDS = (0.0, 100.0, 0.0, 100.0)


def poses(**kw: object) -> PoseGate:
    settings = dict(bounds=BOUNDS, frame_id="map", max_speed=10.0, jump_tolerance=5.0,
                    stamp_tolerance=1.0)
    settings.update(kw)
    return PoseGate(**settings)  # type: ignore[arg-type]


def test_near_clock() -> None:
    assert near_clock(NOW + 0.5, NOW, 1.0) and near_clock(NOW - 1.0, NOW, 1.0)
    assert not near_clock(NOW + 3600.0, NOW, 1.0) and not near_clock(0.0, NOW, 1.0)
    assert not near_clock(math.nan, NOW, 1.0) and not near_clock(math.inf, NOW, 1e300)


@pytest.mark.parametrize("nanosec", [1_000_000_000, 2**32 - 1, -1])
def test_nanosec_out_of_range_is_invalid(nanosec: int) -> None:
    assert "is not in [0, 1e9)" in stamp_nanosec_problem(nanosec)
    g = poses()
    verdict = g.admit(10.0, 10.0, NOW, "map", NOW, nanosec)
    assert verdict is not None and verdict[0] == "invalid_stamp" and g.last is None
    s = SampleGate(bounds=BOUNDS, frame_id="map", mission_start=NOW - 10.0)
    verdict = s.admit(10.0, 10.0, NOW, 0.5, 0.01, "map", NOW, nanosec)
    assert verdict is not None and verdict[0] == "invalid_stamp"
    assert s.counts["invalid_stamp"] == 1 and s.counts["accepted"] == 0
    assert stamp_nanosec_problem(999_999_999) is None


def test_a_pose_an_hour_ahead_cannot_start_the_mission_or_block_later_poses() -> None:
    g = poses(awaiting_start=True)
    verdict = g.admit(10.0, 10.0, NOW + 3600.0, "map", NOW)
    assert verdict is not None and verdict[0] == "stamp_far_from_clock"
    assert "+3600.0 s from this node's clock" in verdict[1] and g.last is None
    assert g.admit(10.0, 10.0, NOW + 0.2, "map", NOW) is None  # a sane one starts it
    g.awaiting_start = False
    verdict = g.admit(10.0, 11.0, NOW + 3600.0, "map", NOW + 1.0)
    assert verdict is not None and verdict[0] == "stamp_in_future"
    assert g.last is not None and g.last.stamp == NOW + 0.2  # the track is unmoved
    assert g.admit(10.0, 12.0, NOW + 2.0, "map", NOW + 2.0) is None  # sane poses go on
    assert g.counts["pose_rejected_stamp_far_from_clock"] == 1
    assert g.counts["pose_rejected_stamp_in_future"] == 1
    assert g.counts["pose_rejected_time_reversed"] == 0


def test_a_pose_stamped_zero_cannot_start_the_mission() -> None:
    g = poses(awaiting_start=True)
    assert g.admit(10.0, 10.0, 0.0, "map", NOW)[0] == "stamp_far_from_clock"
    assert g.admit(10.0, 10.0, NOW, "map", NOW) is None


def test_no_clock_judges_nothing() -> None:
    g = poses(awaiting_start=True)
    assert g.admit(10.0, 10.0, 3600.0, "map", None) is None  # sim time before /clock


def test_sample_far_from_the_clock_cannot_start_the_mission() -> None:
    s = SampleGate(bounds=BOUNDS, frame_id="map", awaiting_start=True)
    verdict = s.check(10.0, 10.0, 0.0, 0.5, 0.01, "map", NOW)
    assert verdict is not None and verdict[0] == "stamp_far_from_clock"
    assert s.check(10.0, 10.0, NOW - 0.5, 0.5, 0.01, "map", NOW) is None


def test_watch_reports_a_driver_that_stamps_zero_with_cause_and_fix() -> None:
    w = StampWatch("vehicle/pose", tolerance=1.0, window=20.0)
    for i in range(2):
        assert not w.seen(0.0, NOW + i)
    assert w.problem(NOW + 2) is None  # two in a row: not yet
    w.seen(0.0, NOW + 2)
    problem = w.problem(NOW + 2)
    assert problem is not None and problem.startswith("vehicle/pose: the last 3 messages are "
                                                      "stamped 0.000 s")
    assert "0 is the default stamp of ros2 topic pub" in problem and STAMP_FIX in problem
    assert w.far == 3
    assert w.seen(NOW + 3, NOW + 3) and w.problem(NOW + 3) is None  # sane again


def test_watch_reports_a_constant_stamp_near_the_clock() -> None:
    w = StampWatch("vehicle/pose", tolerance=1e9, window=20.0)
    for i in range(30):
        w.seen(NOW, NOW + i)
    problem = w.problem(NOW + 29)
    assert problem is not None and "the stamp has not advanced for 29 s" in problem
    assert STAMP_FIX in problem
    w.seen(NOW + 30, NOW + 30)
    assert w.problem(NOW + 30) is None


def test_watch_is_quiet_for_a_driver_on_the_clock() -> None:
    w = StampWatch("vehicle/pose", tolerance=1.0, window=20.0)
    for i in range(100):
        assert w.seen(NOW + 0.5 * i, NOW + 0.5 * i + 0.01)
    assert w.problem(NOW + 50) is None and w.far == 0
