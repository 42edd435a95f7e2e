"""The planner's intake of vehicle/pose (nodes.pose_intake) with a real gate, no DDS."""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from stipp_testing import LogLines

from stipp_planner.nodes.pose_intake import admit_pose
from stipp_planner.planning.pose_gate import PoseGate
from stipp_planner.planning.stamp_watch import StampWatch


def pose(x: float, y: float, t: float, frame_id: str = "map") -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    msg.pose.position.x, msg.pose.position.y = x, y
    return msg


def intake() -> tuple[PoseGate, StampWatch, LogLines]:
    gate = PoseGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map", max_speed=20.0,
                    jump_tolerance=50.0, stamp_tolerance=1.0)
    return gate, StampWatch("vehicle/pose", 1.0, 20.0), LogLines()


def test_a_pose_is_watched_gated_and_becomes_the_newest() -> None:
    gate, watch, log = intake()
    assert admit_pose(gate, watch, pose(100.0, 100.0, 10.5), 10.5, False, log) == 10.5
    assert gate.last is not None and (gate.last.x, gate.last.y) == (100.0, 100.0)
    assert watch.last_stamp == 10.5 and watch.far == 0 and log.lines == []
    # No clock yet (simulated time unset): the watch does not see it, the gate still judges.
    assert admit_pose(gate, watch, pose(110.0, 100.0, 11.5), None, False, log) == 11.5
    assert watch.last_stamp == 10.5


def test_a_rejected_pose_is_counted_and_logged_and_changes_nothing() -> None:
    gate, watch, log = intake()
    assert admit_pose(gate, watch, pose(100.0, 100.0, 10.0, "odom"), 10.0, False, log) is None
    assert gate.last is None and gate.counts["pose_rejected_wrong_frame_id"] == 1
    assert log.lines[0][0] == "warn" and log.lines[0][1].startswith(
        "rejected pose (wrong_frame_id)")
    # Awaiting the mission start, a pose far from the clock cannot start it.
    assert admit_pose(gate, watch, pose(100.0, 100.0, 0.0), 500.0, True, log) is None
    assert gate.counts["pose_rejected_stamp_far_from_clock"] == 1 and watch.far == 1


def test_three_consistent_jumped_poses_are_a_relocalisation() -> None:
    gate, watch, log = intake()
    assert admit_pose(gate, watch, pose(100.0, 100.0, 10.0), 10.0, False, log) == 10.0
    results = [admit_pose(gate, watch, pose(400.0, 400.0 + i, 11.0 + i), 11.0 + i, False, log)
               for i in range(3)]
    assert results[:2] == [None, None] and results[2] == 13.0
    assert gate.counts["pose_rejected_jump"] == 2
    assert log.lines[-1] == ("warn", "accepting the vehicle at (400, 402) after 3 consistent "
                                     "poses away from the last one (re-localisation?)")
