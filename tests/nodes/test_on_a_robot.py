"""The README's "On a robot" section, run as written, against a stand-in robot process.

The planner is started with the command the README shows (read from it, so the two cannot
drift; ``ros2 run stipp_planner planner`` is the installed executable here, and the relative
params-file path is taken from the workspace root). The test appends only a namespace remap (so
it shares its domain with nobody) and ``stale_timeout`` (so "samples stop" takes seconds, not
30). ``peers/stand_in_robot.py`` is the vehicle: rclpy, wall-clock stamps, the ROS default QoS
(or sensor-data QoS), pose at 5 Hz, a sample every 2 s, driving toward ``goal_pose``.

Checked: waypoints and goal_pose within 10 s of the first pose, the goal and the Path poses
facing along their legs, the next plan at the replanning interval, the plan held (and said so
on planner/status) when samples stop; the same with sensor-data publishers and with a QoS
override given as a parameter.
"""

from __future__ import annotations

import math
import re
import shlex
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from stipp_testing import ROOT, Process, installed_command, readme_blocks

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus

pytestmark = pytest.mark.ros

ROBOT = Path(__file__).resolve().parent / "peers" / "stand_in_robot.py"
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
INTERVAL = yaml.safe_load((ROOT / "src/stipp_planner/config/planner.yaml").read_text())[
    "/**/planner"]["ros__parameters"]["replanning_interval"]


def readme_command() -> list[str]:
    """The planner command of the README's "On a robot" section, as argv."""
    blocks = readme_blocks("On a robot")
    assert blocks, "the 'On a robot' section has no bash block"
    argv = shlex.split(blocks[0])
    assert argv[:4] == ["ros2", "run", "stipp_planner", "planner"], argv
    return installed_command(argv)


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("on_a_robot_probe")
    try:
        yield p
    finally:
        p.close()


class Mission:
    """The README's planner and a stand-in robot in namespace ``ns``, and what came out."""

    def __init__(self, probe: Probe, tmp: Path, ns: str, qos: str, extra: list[str]) -> None:
        self.probe, self.ns = probe, ns
        self.paths: list[tuple[float, PathMsg]] = []
        self.goals: list[PoseStamped] = []
        node = probe.node
        node.create_subscription(PathMsg, f"/{ns}/waypoints",
                                 lambda m: self.paths.append((time.time(), m)),
                                 ros_io.QOS_LATCHED)
        node.create_subscription(PoseStamped, f"/{ns}/goal_pose", self.goals.append,
                                 ros_io.QOS_LATCHED)
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", STATUS_QOS,
                                   f"{ns}/status")
        argv = [*readme_command(), "-r", f"__ns:=/{ns}", "-p", "stale_timeout:=4.0", *extra]
        self.planner = Process(argv, tmp / f"{ns}_planner.log")
        probe.wait(lambda: "ready; waiting for samples" in self.planner.output(), 60,
                   "the planner's 'ready' log", (self.planner,))
        self.robot = Process([sys.executable, ROBOT, "--ns", ns, "--qos", qos],
                             tmp / f"{ns}_robot.log")

    def mission_start(self) -> float:
        """The first pose's stamp, as the planner logged it."""
        found: list[float] = []

        def logged() -> bool:
            m = re.search(r"mission start set to the first pose stamp, ([0-9.]+) s",
                          self.planner.output())
            if m:
                found.append(float(m.group(1)))
            return bool(found)
        self.probe.wait(logged, 30, "the planner's first pose", (self.planner, self.robot))
        return found[0]

    def path_at(self, stamp: float, timeout: float) -> tuple[float, PathMsg]:
        def found() -> bool:
            return any(abs(ros_io.stamp_to_seconds(p.header.stamp) - stamp) < 1e-6
                       for _, p in self.paths)
        self.probe.wait(found, timeout, f"waypoints stamped {stamp:.3f}",
                        (self.planner, self.robot))
        return next((w, p) for w, p in self.paths
                    if abs(ros_io.stamp_to_seconds(p.header.stamp) - stamp) < 1e-6)

    def __repr__(self) -> str:
        return f"Mission({self.ns})"

    def first_plan(self) -> tuple[float, PathMsg]:
        """Check the first plan and goal: within 10 s of the first pose, facing its legs."""
        first_pose = self.mission_start()  # as logged, to the millisecond
        self.probe.wait(lambda: bool(self.paths), 30, "the first waypoints",
                        (self.planner, self.robot))
        arrived, path = self.paths[0]
        t0 = ros_io.stamp_to_seconds(path.header.stamp)
        assert abs(t0 - first_pose) < 1e-3, "the first plan is for the first pose's instant"
        assert arrived - t0 <= 10.0, f"first waypoints {arrived - t0:.1f} s after the first pose"
        self.probe.wait(lambda: bool(self.goals), 60, "goal_pose")
        goal = self.goals[-1]
        assert goal.pose.position == path.poses[0].pose.position
        assert goal.pose.orientation == path.poses[0].pose.orientation
        for prev, pose in zip(path.poses, path.poses[1:], strict=False):
            a, b = prev.pose.position, pose.pose.position
            if math.hypot(b.x - a.x, b.y - a.y) > 1e-6:
                q = pose.pose.orientation
                yaw = 2.0 * math.atan2(q.z, q.w)
                heading = math.atan2(b.y - a.y, b.x - a.x)
                assert abs(math.remainder(yaw - heading, 2 * math.pi)) < 1e-6
        q = goal.pose.orientation
        assert abs(q.x) < 1e-12 and abs(q.y) < 1e-12 and abs(q.z**2 + q.w**2 - 1.0) < 1e-9
        return t0, path

    def samples_used(self, k: int) -> int:
        self.probe.wait(lambda: any(s.replanning_index == k and "samples" in s.message
                                    for s in self.status), 20, f"the status of plan {k}")
        status = next(s for s in self.status if s.replanning_index == k
                      and "samples" in s.message)
        m = re.search(r"from (\d+) samples", status.message)
        assert m, status.message
        return int(m.group(1))

    def close(self) -> None:
        self.robot.interrupt()
        self.planner.interrupt()
        out = self.planner.log_path.read_text(errors="replace")
        assert "Traceback" not in out, out
        assert "incompatible QoS" not in out, out


@pytest.fixture
def mission_factory(probe: Probe, tmp_path: Path) -> Iterator[Any]:
    made: list[Mission] = []

    def make(ns: str, qos: str = "default", extra: list[str] | None = None) -> Mission:
        made.append(Mission(probe, tmp_path, ns, qos, extra or []))
        return made[-1]
    try:
        yield make
    finally:
        for m in made:
            m.close()


def test_readme_command_plans_replans_and_holds(mission_factory: Any) -> None:
    m = mission_factory("robot_readme")
    t0, _ = m.first_plan()
    # Replanning at the interval of the README's params file, with the robot's samples.
    m.path_at(t0 + INTERVAL, 3 * INTERVAL)
    assert m.samples_used(1) >= 2
    # The sensor stops: the planner holds its plan and says so on planner/status.
    m.robot.popen.send_signal(signal.SIGUSR1)
    m.probe.wait(lambda: any("holding last plan" in s.message for s in m.status), 40,
                 "a 'holding last plan' status", (m.planner,))
    held = max(s.replanning_index for s in m.status if "holding last plan" in s.message)
    n_paths = len(m.paths)
    # The next instant passes with a hold status and no new plan.
    m.probe.wait(lambda: any("holding last plan" in s.message and s.replanning_index > held
                             for s in m.status), 3 * INTERVAL, "the next instant held",
                 (m.planner,))
    assert len(m.paths) == n_paths
    assert "holding the last plan" in m.planner.output()


def test_sensor_data_qos_publishers(mission_factory: Any) -> None:
    m = mission_factory("robot_sensor_qos", qos="sensor")
    t0, _ = m.first_plan()
    m.path_at(t0 + INTERVAL, 3 * INTERVAL)
    assert m.samples_used(1) >= 2  # best-effort samples reached the planner


def test_qos_override_parameter(mission_factory: Any) -> None:
    ns = "robot_qos_override"
    key = f"qos_overrides./{ns}/samples.subscription.reliability"
    m = mission_factory(ns, extra=["-p", f"{key}:=reliable"])
    t0, _ = m.first_plan()
    assert m.probe.get_parameter(f"/{ns}/planner", key) == "reliable"
    infos = [i for i in m.probe.node.get_subscriptions_info_by_topic(f"/{ns}/samples")
             if i.node_name == "planner"]
    assert infos and infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    m.path_at(t0 + INTERVAL, 3 * INTERVAL)
    assert m.samples_used(1) >= 2
