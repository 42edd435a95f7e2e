"""Clocks and dead sensors on a field day: the installed planner on the wall clock (issue 25).

Real processes over DDS on loopback; the test is the robot, publishing ``vehicle/pose`` and
``samples`` stamped with its wall clock (ROS time), and one bad driver per case:

* a pose stamped an hour ahead, before the mission starts and again during it: rejected and
  counted (``stamp_far_from_clock``, ``stamp_in_future``), the mission is not moved and plans
  keep coming (before: it set the mission start, then every pose was ``time_reversed`` and
  every sample ``stamp_before_mission``: 0 plans);
* samples stop while planning goes on: the planner holds within ``stale_timeout`` of the last
  accepted sample and its status says the true silence (before: every plan restarted it);
* a driver that stamps every pose 0 (``ros2 topic pub``'s default): a WARN status and a WARN
  ``/diagnostics`` level that name the cause and the fix (before: "t_max reached", no status).
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, start_node, write_params
from stipp_testing import Process

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import PlannerStatus
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 100.0, 0.0, 100.0)
PARAMS = dict(
    bounds=list(BOUNDS), t_max=1000.0, sampling_interval=1.0, replanning_interval=2.0,
    max_speed=20.0, planning_horizon=6.0, near_radius=20.0, min_child_separation=1.0,
    max_iterations=40, max_wall_time=3.0, grid_nx=8, grid_ny=8, grid_nt=11,
    spatial_lengthscale=20.0, temporal_lengthscale=10.0, sample_wait_timeout=1.0,
    stale_timeout=4.0,
)
HOUR = 3600.0


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("field_day_clocks_probe")
    try:
        yield p
    finally:
        p.close()


class Robot:
    """The test's robot: pose and sample publishers, the planner's outputs recorded."""

    def __init__(self, probe: Probe, tmp: Path, ns: str) -> None:
        self.probe, self.ns = probe, ns
        params = write_params(tmp / f"{ns}.yaml", "planner", **PARAMS)
        self.proc: Process = start_node("stipp_planner", "planner", tmp, ns, params,
                                        robot_qos=True)
        node = probe.node
        self.pub_pose = node.create_publisher(PoseStamped, f"/{ns}/vehicle/pose", 10)
        self.pub_sample = node.create_publisher(SampleMsg, f"/{ns}/samples", 10)
        self.paths = probe.record(PathMsg, f"/{ns}/waypoints", ros_io.QOS_LATCHED, f"{ns}_p")
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", ros_io.QOS_HISTORY,
                                   f"{ns}_s")
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 50, f"{ns}_d")
        self.fqn = f"/{ns}/planner"
        self.last = {"pose": 0.0, "sample": 0.0}
        self.sampling = True
        probe.wait(lambda: self.pub_pose.get_subscription_count() > 0, 60,
                   "the planner's pose subscription", (self.proc,))

    def now(self) -> float:
        return self.probe.node.get_clock().now().nanoseconds * 1e-9

    def drive(self, pose_offset: float = 0.0) -> None:
        """Poses at 5 Hz and (while ``sampling``) a sample at 2 Hz, on the wall clock."""
        wall, stamp = time.monotonic(), self.now()
        if wall - self.last["pose"] >= 0.2:
            self.pub_pose.publish(ros_io.pose_msg(50.0, 50.0, stamp + pose_offset, "map"))
            self.last["pose"] = wall
        if self.sampling and wall - self.last["sample"] >= 0.5:
            self.pub_sample.publish(ros_io.sample_to_msg(Sample(50.0, 50.0, stamp, 0.5, 0.01),
                                                         "map", "robot"))
            self.last["sample"] = wall

    def counts(self) -> dict[str, str]:
        return diagnostics_values(self.diag, f"{self.fqn}: samples")

    def wait(self, condition: object, what: str, pose_offset: float = 0.0) -> None:
        def check() -> bool:
            self.drive(pose_offset)
            return condition()  # type: ignore[operator]
        self.probe.wait(check, 60, what, (self.proc,))

    def plans(self) -> int:
        return sum(1 for p in self.paths if len(p.poses))


def test_a_pose_an_hour_ahead_neither_starts_nor_ends_the_mission(tmp_path: Path,
                                                                  probe: Probe) -> None:
    robot = Robot(probe, tmp_path, "field_day_ahead")
    try:
        # Only poses an hour ahead until the planner has rejected some (discovery may drop some).
        robot.sampling = False
        robot.wait(lambda: int(robot.counts().get("pose_rejected_stamp_far_from_clock", 0)) >= 3,
                   "poses an hour ahead rejected", pose_offset=HOUR)
        robot.sampling = True
        robot.wait(lambda: robot.plans() >= 1, "a plan after the hour-ahead poses")
        # During the mission: an hour-ahead pose is rejected, later poses are not reversed.
        robot.wait(lambda: int(robot.counts().get("pose_rejected_stamp_in_future", 0)) >= 1,
                   "an hour-ahead pose rejected during the mission", pose_offset=HOUR)
        n = robot.plans()
        robot.wait(lambda: robot.plans() >= n + 2, "two more plans after it")
        c = robot.counts()
        assert c["pose_rejected_time_reversed"] == "0", c
        assert c["stamp_before_mission"] == "0" and int(c["accepted"]) >= 4, c
        log = robot.proc.output()
        assert "mission start set to the first pose stamp" in log
        assert "reached; no further replanning" not in log

        # The sensor dies; plans would go on from old data. It holds within stale_timeout of
        # the last accepted sample, and says the true silence.
        robot.sampling = False
        stopped = time.monotonic()
        robot.wait(lambda: any("holding last plan" in s.message for s in robot.status),
                   "a holding status after the samples stopped")
        waited = time.monotonic() - stopped
        hold = next(s for s in robot.status if "holding last plan" in s.message)
        silent = float(re.search(r"no sample for (\d+) s", hold.message).group(1))
        assert PARAMS["stale_timeout"] <= silent + 1.0 and silent <= waited + 1.0, \
            (hold.message, waited)
        assert waited < PARAMS["stale_timeout"] + 3 * PARAMS["replanning_interval"] + 10.0, \
            waited
        assert "Traceback" not in robot.proc.output()
    finally:
        robot.proc.interrupt()


def test_a_driver_that_stamps_zero_gets_a_warn_status_with_cause_and_fix(
        tmp_path: Path, probe: Probe) -> None:
    robot = Robot(probe, tmp_path, "field_day_zero")
    try:
        last = [0.0]

        def pose_stamped_zero() -> None:
            # A driver's rate (10 Hz), not one per poll: a flood starved the planner's timers
            # in a loaded CI run, so its 1 s status never came.
            if time.monotonic() - last[0] >= 0.1:
                robot.pub_pose.publish(ros_io.pose_msg(50.0, 50.0, 0.0, "map"))
                last[0] = time.monotonic()

        def zero_stamped() -> bool:
            pose_stamped_zero()
            return any("0 is the default stamp of ros2 topic pub" in s.message
                       for s in robot.status)
        robot.sampling = False
        robot.probe.wait(zero_stamped, 60, "a WARN status about poses stamped 0", (robot.proc,))
        status = next(s for s in robot.status if "default stamp" in s.message)
        assert status.message.startswith("WARN vehicle/pose: the last ")
        assert "{header: {stamp: now}}" in status.message and "use_sim_time" in status.message

        def warn_level() -> bool:
            pose_stamped_zero()
            return any(st.name == f"{robot.fqn}: samples" and st.level in (1, b"\x01")
                       and "stamped 0.000 s" in st.message
                       for a in robot.diag for st in a.status)
        robot.probe.wait(warn_level, 30, "a WARN /diagnostics level", (robot.proc,))
        assert "reached; no further replanning" not in robot.proc.output()
    finally:
        robot.proc.interrupt()
