"""Benchmark: what one replanning call costs on a robot, measured through the installed node.

Booth & Carpin, Algorithm 1: the planner replans every interval from the vehicle's position. This
runs the installed planner exactly as the README's Nav2 recipe does (``planner_robot.yaml``:
anytime growth to the 2 s ``max_wall_time`` budget, batch 16; ``output:=navigate_through_poses``)
on a wall clock against the stand-in Nav2 stack of the tests (``tests/nodes/peers/
nav2_stand_in.py``: pose, samples every 2 s, a NavigateThroughPoses server), for ``--plans``
replanning instants, and reports each call's ``planning_wall_time``, tree size and stop reason
from ``planner/status``, then the median and range. ``--params planner.yaml`` measures the
lockstep file the same way (batch 1, 120 iterations), for comparison. The machine is shared:
the load average is printed beside the figures.

Measured (2026-12-25, load average 9.0-9.7, 8 calls each): ``planner_robot.yaml`` median 3.42 s
(2.18-5.31 s), trees 536 nodes (213-1,023), every call stopped by ``max_wall_time``;
``planner.yaml`` median 5.93 s (2.99-9.61 s), trees 217 nodes (85-288), ``max_iterations``.

Usage: ``tools/run.sh python benchmarks/bench_robot_replanning.py [--plans 8]
[--params planner_robot.yaml]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from host import load_average
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from stipp_msgs.msg import PlannerStatus

ROOT = Path(__file__).resolve().parents[1]
STAND_IN = ROOT / "tests" / "nodes" / "peers" / "nav2_stand_in.py"


def main() -> int:
    """Run the planner and the stand-in; print one line per plan and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plans", type=int, default=8, help="replanning calls to measure")
    parser.add_argument("--params", default="planner_robot.yaml",
                        help="params file of the planner (in its installed config/)")
    args = parser.parse_args()
    ns = f"bench_robot_{os.getpid()}"
    params = ROOT / "install/stipp_planner/share/stipp_planner/config" / args.params
    exe = ROOT / "install/stipp_planner/lib/stipp_planner/planner"
    t_max = 10.0 * (args.plans + 1)
    planner = subprocess.Popen(
        [str(exe), "--ros-args", "--params-file", str(params), "-r", f"__ns:=/{ns}",
         "-p", "bounds:=[0.0, 500.0, 0.0, 500.0]", "-p", "output:=navigate_through_poses",
         "-p", f"t_max:={t_max}"], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    stand_in = subprocess.Popen([sys.executable, str(STAND_IN), "--ns", ns],
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    rclpy.init()
    node = rclpy.create_node("bench_robot_replanning")
    plans: dict[int, PlannerStatus] = {}

    def on_status(msg: PlannerStatus) -> None:
        if "waypoints to t =" in msg.message:
            plans.setdefault(msg.replanning_index, msg)

    node.create_subscription(PlannerStatus, f"/{ns}/planner/status", on_status,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    deadline = time.monotonic() + 30.0 * (args.plans + 2)
    try:
        while len(plans) < args.plans and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            if planner.poll() is not None:
                print("the planner exited", file=sys.stderr)
                return 1
    finally:
        for p in (stand_in, planner):
            p.terminate()
            p.wait(15)
        node.destroy_node()
        rclpy.try_shutdown()
    if len(plans) < args.plans:
        print(f"only {len(plans)} of {args.plans} plans within the deadline", file=sys.stderr)
        return 1
    print(f"{args.params}, through the installed planner, load average {load_average()}")
    for k in sorted(plans):
        s = plans[k]
        print(f"  t_{k}: {s.planning_wall_time:.2f} s wall, tree {s.tree_size} nodes, "
              f"stop {s.stop_reason}")
    walls = [plans[k].planning_wall_time for k in sorted(plans)]
    trees = [plans[k].tree_size for k in sorted(plans)]
    print(f"replanning call: median {statistics.median(walls):.2f} s "
          f"(range {min(walls):.2f}-{max(walls):.2f} s), tree median "
          f"{statistics.median(trees):.0f} nodes (range {min(trees)}-{max(trees)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
