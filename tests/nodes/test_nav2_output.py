"""The README's Nav2 recipe, run as written, against a stand-in Nav2 vehicle stack.

The planner is started with the README's ``output:=navigate_through_poses`` command (read from
it; the installed executable, the params-file path taken from the workspace root), plus a
namespace remap and ``t_max:=40.0`` so the survey ends in four plans. The vehicle is
``peers/nav2_stand_in.py``: no stipp code, a plain rclpy ``NavigateThroughPoses`` server that
moves a point along each goal's poses at 2 units/s with feedback, and publishes the pose and
samples. Checked: every plan reaches the stand-in as one goal with the Path's poses and stamps,
each replan replaces the running goal, the feedback is on ``planner/status`` and
``/diagnostics``, the survey ends and the mission end cancels the last goal; and, with the
server absent at start, one goal rejected, one aborted and the server gone once, each is
counted and reported while every plan is still made.
"""

from __future__ import annotations

import math
import re
import shlex
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from stipp_testing import Process, installed_command, readme_blocks

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus

pytestmark = pytest.mark.ros

STAND_IN = Path(__file__).resolve().parent / "peers" / "nav2_stand_in.py"
STATUS_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
T_MAX = 40.0  # four plans, t_0 .. t_3


def readme_nav2_command() -> list[str]:
    """The README's ``output:=navigate_through_poses`` planner command, as argv."""
    blocks = readme_blocks("On a robot", "output:=navigate_through_poses")
    assert len(blocks) == 1, "the 'On a robot' section needs one Nav2 bash block"
    argv = shlex.split(blocks[0])
    assert argv[:4] == ["ros2", "run", "stipp_planner", "planner"], argv
    return installed_command(argv)


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("nav2_output_probe")
    try:
        yield p
    finally:
        p.close()


class Nav2Mission:
    """The README's Nav2 planner and the stand-in Nav2 stack in namespace ``ns``."""

    def __init__(self, probe: Probe, tmp: Path, ns: str, stand_in: list[str],
                 extra: list[str]) -> None:
        self.probe, self.ns = probe, ns
        self.paths: list[PathMsg] = []
        probe.node.create_subscription(PathMsg, f"/{ns}/waypoints", self.paths.append,
                                       ros_io.QOS_LATCHED)
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", STATUS_QOS,
                                   f"{ns}/status")
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 50, "diagnostics")
        argv = [*readme_nav2_command(), "-r", f"__ns:=/{ns}", "-p", f"t_max:={T_MAX}", *extra]
        self.planner = Process(argv, tmp / f"{ns}_planner.log")
        probe.wait(lambda: "ready; waiting for samples" in self.planner.output(), 60,
                   "the planner's 'ready' log", (self.planner,))
        self.stand_in = Process([sys.executable, STAND_IN, "--ns", ns, *stand_in],
                                tmp / f"{ns}_stand_in.log")

    def procs(self) -> tuple[Process, ...]:
        return (self.planner, self.stand_in)

    def events(self, pattern: str) -> list[tuple[str, ...]]:
        return re.findall(r"stand_in: " + pattern, self.stand_in.output())

    def run_to_the_end(self) -> None:
        self.probe.wait(lambda: "no further replanning" in self.planner.output(), 150,
                        "the end of the mission", self.procs())

    def diagnostics(self) -> dict[str, str]:
        name = f"/{self.ns}/planner: samples"
        since = len(self.diag)
        self.probe.wait(lambda: len(self.diag) > since and
                        diagnostics_values(self.diag[since:], name), 20,
                        "fresh planner diagnostics", (self.planner,))
        return diagnostics_values(self.diag, name)

    def plan_statuses(self) -> dict[int, PlannerStatus]:
        return {s.replanning_index: s for s in self.status if "waypoints to t =" in s.message}

    def close(self) -> None:
        self.stand_in.interrupt()
        self.planner.interrupt()
        out = self.planner.log_path.read_text(errors="replace")
        assert "Traceback" not in out, out
        assert "Traceback" not in self.stand_in.log_path.read_text(errors="replace")


@pytest.fixture
def mission_factory(probe: Probe, tmp_path: Path) -> Iterator[Any]:
    made: list[Nav2Mission] = []

    def make(ns: str, stand_in: list[str] | None = None,
             extra: list[str] | None = None) -> Nav2Mission:
        made.append(Nav2Mission(probe, tmp_path, ns, stand_in or [], extra or []))
        return made[-1]
    try:
        yield make
    finally:
        for m in made:
            m.close()


def test_nav2_recipe_each_plan_a_goal_replans_replace_it_survey_ends(
        mission_factory: Any) -> None:
    m = mission_factory("nav2_readme")
    m.run_to_the_end()
    m.probe.wait(lambda: m.events(r"goal (\d+) canceled"), 30,
                 "the mission end's cancel of the running goal", m.procs())
    accepted = m.events(r"goal (\d+) accepted: (\d+) poses stamped ([0-9.]+) \.\. ([0-9.]+)")
    plans = m.plan_statuses()
    assert sorted(plans) == [0, 1, 2, 3], [s.message for s in m.status]
    assert len(accepted) == len(plans) == len(m.paths)
    # Each goal carries its plan's poses with their planned arrival stamps.
    for (n, count, first, last), path in zip(accepted, m.paths, strict=True):
        stamps = [ros_io.stamp_to_seconds(p.header.stamp) for p in path.poses]
        assert int(count) == len(stamps), n
        assert abs(float(first) - stamps[0]) < 1e-3 and abs(float(last) - stamps[-1]) < 1e-3
    # Each replan replaced the running goal (the stand-in, like Nav2, preempts it).
    for n in range(2, len(accepted) + 1):
        assert (m.events(f"goal {n - 1} preempted by goal {n}")
                or m.events(f"goal {n - 1} succeeded")), m.stand_in.output()
    assert m.events(rf"goal {len(accepted)} canceled")
    # Feedback on planner/status and counts on /diagnostics.
    feedback = re.compile(r"vehicle goal active \(plan (\d+)\), (\d+) poses remaining, "
                          r"([0-9.]+) map units, ([0-9.]+) s remaining")
    moving = [f.groups() for s in m.status if (f := feedback.search(s.message))]
    assert moving, [s.message for s in m.status]
    assert {int(k) for k, *_ in moving} >= {1, 2}  # feedback of several goals
    assert all(int(n) >= 1 and float(dist) > 0 and math.isclose(float(eta), float(dist) / 2.0,
                                                                 abs_tol=0.2)
               for _, n, dist, eta in moving)  # the stand-in's ETA: distance at 2 units/s
    d = m.diagnostics()
    assert d["goal_output"] == "navigate_through_poses"
    assert d["goal_action"] == "navigate_through_poses"
    assert int(d["goals_sent"]) == int(d["goals_accepted"]) == len(accepted)
    assert int(d["goals_replaced"]) >= len(accepted) - 1
    assert int(d["goals_canceled_at_mission_end"]) == 1
    assert int(d["goals_rejected"]) == int(d["goals_aborted"]) == 0
    assert d["goal_state"] == "canceled"
    # The robot file's planning calls, measured through the node (printed for the README).
    walls = sorted(s.planning_wall_time for s in plans.values())
    print(f"robot file: planning calls {walls[0]:.2f}-{walls[-1]:.2f} s wall, median "
          f"{(walls[1] + walls[2]) / 2:.2f} s, trees "
          f"{sorted(s.tree_size for s in plans.values())} nodes")


def test_absent_server_rejected_aborted_lost_goals_are_counted_planning_goes_on(
        mission_factory: Any) -> None:
    # Server absent until the first plan; goal 2 rejected, goal 4 aborted; the server goes
    # away after goal 5 and comes back with the next plan.
    m = mission_factory("nav2_faults", ["--serve-after", "1", "--reject", "2", "--abort", "4",
                                        "--vanish-after", "5"])
    m.run_to_the_end()
    plans = m.plan_statuses()
    assert sorted(plans) == [0, 1, 2, 3], [s.message for s in m.status]  # planning went on
    assert m.events(r"goal 2 rejected") and m.events(r"goal 4 aborted")
    assert m.events(r"action server gone")
    d = m.diagnostics()
    assert int(d["goals_server_absent"]) >= 1
    assert int(d["goals_rejected"]) == 1
    assert int(d["goals_aborted"]) == 1
    assert int(d["goals_server_lost"]) >= 1
    assert int(d["goals_retries"]) >= 2
    out = m.planner.output()
    assert "no action server navigate_through_poses" in out
    assert "rejected by navigate_through_poses; resending its plan" in out
    assert "aborted by navigate_through_poses (stand-in: injected abort)" in out
    assert "went away with goal" in out
    reported = [s.message for s in m.status if "goals: " in s.message
                and "1 rejected, 1 aborted" in s.message]
    assert reported, [s.message for s in m.status]


def test_a_held_plan_leaves_the_running_goal_alone(mission_factory: Any) -> None:
    m = mission_factory("nav2_hold", extra=["-p", "stale_timeout:=4.0"])
    m.probe.wait(lambda: m.events(r"goal 1 accepted"), 60, "the first goal", m.procs())
    m.stand_in.popen.send_signal(signal.SIGUSR1)  # the sensor dies; the vehicle drives on
    m.probe.wait(lambda: any("holding last plan" in s.message for s in m.status), 60,
                 "a 'holding last plan' status", m.procs())
    held = max(s.replanning_index for s in m.status if "holding last plan" in s.message)
    sent = int(m.diagnostics()["goals_sent"])
    # The next instant passes held: no new goal, the running one is neither canceled nor
    # replaced, and the vehicle's feedback keeps coming.
    m.probe.wait(lambda: any("holding last plan" in s.message and s.replanning_index > held
                             for s in m.status), 60, "the next instant held", m.procs())
    d = m.diagnostics()
    assert int(d["goals_sent"]) == sent
    assert d["goal_state"] == "active"
    assert not m.events(r"goal \d+ (canceled|preempted)")
    assert any("holding last plan" in s.message and "vehicle goal active" in s.message
               for s in m.status)
