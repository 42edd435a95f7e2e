"""``/diagnostics`` levels by stated thresholds, on installed nodes over DDS (issue 25).

Before, ``/diagnostics`` stayed level OK with 16 of 24 inputs rejected, with the mission over
and with plans overrunning ``max_wall_time``. The thresholds are those of
``stipp_planner.nodes.health_levels`` (unit-tested in ``tests/nodes/test_health_levels.py``,
documented in ``docs/reliability.md``).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from node_harness import Probe, assert_healthy, start_node, stop_graph, write_params

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 100.0, 0.0, 100.0)
NS = "field_day_levels"


def statuses(diag: list, fqn: str) -> list:
    return [st for a in diag for st in a.status if st.name == f"{fqn}: samples"]


def level(st: object) -> int:
    raw = st.level  # type: ignore[attr-defined]
    return raw[0] if isinstance(raw, bytes) else int(raw)


def test_levels_warn_and_error_with_their_reasons(tmp_path: Path) -> None:
    planner_params = write_params(
        tmp_path / "planner.yaml", "planner", bounds=list(BOUNDS), t_max=6.0,
        sampling_interval=1.0, replanning_interval=2.0, max_speed=20.0, planning_horizon=4.0,
        near_radius=20.0, max_iterations=40, max_wall_time=1e-4, grid_nx=6, grid_ny=6,
        grid_nt=7, sample_wait_timeout=0.5)
    mapper_params = write_params(tmp_path / "mapper.yaml", "mapper", bounds=list(BOUNDS),
                                 grid_nx=5, grid_ny=5, stamp_tolerance=2.0)
    probe = Probe("field_day_levels_probe")
    procs = (start_node("stipp_planner", "planner", tmp_path, NS, planner_params,
                        robot_qos=True),
             start_node("stipp_planner", "mapper", tmp_path, NS, mapper_params, robot_qos=True))
    try:
        node = probe.node
        diag = probe.record(DiagnosticArray, "/diagnostics", 100)
        pub_pose = node.create_publisher(PoseStamped, f"/{NS}/vehicle/pose", 10)
        pub = node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
        probe.wait(lambda: pub.get_subscription_count() >= 2
                   and pub_pose.get_subscription_count() >= 1, 60, "subscriptions", procs)

        def now() -> float:
            return node.get_clock().now().nanoseconds * 1e-9

        def burst() -> None:  # 8 good, 16 outside the domain: two thirds rejected
            t0 = now()
            for i in range(24):
                x = 50.0 + i if i % 3 == 0 else 500.0 + i
                pub.publish(ros_io.sample_to_msg(Sample(x, 50.0, t0 + 0.01 * i, 0.5, 0.01),
                                                 "map", "levels"))

        pub_pose.publish(ros_io.pose_msg(50.0, 50.0, now(), "map"))
        burst()
        last = {"pose": time.monotonic(), "burst": time.monotonic()}
        warned: set[str] = set()

        def drive() -> None:
            if time.monotonic() - last["pose"] >= 0.2:
                pub_pose.publish(ros_io.pose_msg(50.0, 50.0, now(), "map"))
                last["pose"] = time.monotonic()
            # A best-effort subscriber may drop part of a burst under load: send the same
            # mix again until both nodes have warned (the rejected fraction stays two thirds).
            if len(warned) < 2 and time.monotonic() - last["burst"] >= 2.0:
                burst()
                last["burst"] = time.monotonic()

        def seen(fqn: str, pattern: str, at_least: int) -> bool:
            drive()
            return any(level(st) >= at_least and re.search(pattern, st.message)
                       for st in statuses(diag, fqn))

        def rejected_warn(fqn: str) -> bool:
            drive()
            for st in statuses(diag, fqn):
                m = re.search(r"(\d+) of the last (\d+) samples rejected", st.message)
                if m and level(st) >= 1 and int(m[2]) >= 10 and int(m[1]) >= 0.25 * int(m[2]):
                    warned.add(fqn)
                    return True
            return False

        for fqn in (f"/{NS}/mapper", f"/{NS}/planner"):
            probe.wait(lambda f=fqn: rejected_warn(f), 60, f"{fqn}: WARN rejected", procs)
        probe.wait(lambda: seen(f"/{NS}/planner", r"the last plan took [\d.]+ s, [\d.]+ x "
                                                  r"max_wall_time 0.0001 s", 2), 60,
                   "planner: ERROR plan overrun", procs)
        probe.wait(lambda: seen(f"/{NS}/planner", r"mission over \(t_max reached\)", 1), 60,
                   "planner: WARN mission over", procs)
        assert_healthy(procs)
    finally:
        stop_graph(procs, probe)
