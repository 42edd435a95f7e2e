"""A planner that missed samples recovers them from the mapper's latched training set.

The planner's ``samples`` subscription is a robot's (best effort, volatile: the defaults), so a
planner started after the samples were sent never gets them on ``samples``. The mapper (with
our graph's reliable, durable override) has them and latches its ``training_set``, a reliable
path of our own; the planner takes what it lacks from it. A sample that arrives on both paths
is kept once, de-duplicated by (stamp, x, y, sensor_id), and never counted as a rejection.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

NS = "recovery"
BOUNDS = [0.0, 100.0, 0.0, 100.0]


def test_restarted_planner_recovers_from_the_training_set(tmp_path: Path) -> None:
    probe = Probe("recovery_probe")
    node = probe.node
    t0 = float(math.floor(node.get_clock().now().nanoseconds * 1e-9)) - 50.0
    mapper = start_node("stipp_planner", "mapper", tmp_path, NS, write_params(
        tmp_path / "mapper.yaml", "mapper", bounds=BOUNDS, mission_start=t0,
        training_set_period=0.2, grid_nx=5, grid_ny=5))
    procs = [mapper]
    try:
        pub = node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
        diag = probe.record(DiagnosticArray, "/diagnostics", 50)
        probe.wait(lambda: pub.get_subscription_count() > 0, 30, "the mapper", (mapper,))

        def send(i: int) -> None:
            pub.publish(ros_io.sample_to_msg(
                Sample(10.0 + 7.0 * i, 20.0 + 5.0 * i, t0 + i, math.sin(i), 0.01), "map", "r"))
        for i in range(6):
            send(i)
        probe.wait(lambda: diagnostics_values(diag, f"/{NS}/mapper: samples")
                   .get("samples_in_gp") == "6", 20, "6 samples in the mapper", (mapper,))
        # The planner starts now, with a robot's volatile samples subscription.
        planner = start_node("stipp_planner", "planner", tmp_path, NS, write_params(
            tmp_path / "planner.yaml", "planner", bounds=BOUNDS), robot_qos=True)
        procs.append(planner)

        def planner_counts() -> dict[str, str]:
            return diagnostics_values(diag, f"/{NS}/planner: samples")
        probe.wait(lambda: planner_counts().get("samples_recovered_from_training_set") == "6",
                   60, "6 samples recovered from the training_set", (planner,))
        assert planner_counts()["samples_in_training_set"] == "6"
        # A new sample reaches the planner on both paths: kept once, no rejection.
        probe.wait(lambda: pub.get_subscription_count() >= 2, 30, "the planner's samples sub")
        send(6)
        probe.wait(lambda: planner_counts().get("samples_in_training_set") == "7"
                   and diagnostics_values(diag, f"/{NS}/mapper: samples")
                   .get("samples_in_gp") == "7", 20, "the 7th sample", procs)
        # Both copies have had time to arrive once the mapper has relatched (0.2 s period).
        probe.wait(lambda: planner_counts().get("accepted") == "7", 20, "7 accepted", procs)
        counts = planner_counts()
        assert counts["duplicate"] == "0" and counts["samples_in_training_set"] == "7", counts
        assert "samples from the mapper's training_set" in planner.output()
    finally:
        for p in reversed(procs):
            p.interrupt()
        probe.close()
