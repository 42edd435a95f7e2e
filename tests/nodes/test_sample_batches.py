"""``sample_batches`` (stipp_msgs/SampleArray): the installed mapper and planner take bursts.

Each sample of a batch passes the same gate as a single ``samples`` message: the bad ones are
counted by reason and never reach the GP, whose answers must equal the core GP of the good
ones (oracle: :class:`stipp_planner.gp.posterior.SpatioTemporalGP`). A malformed batch (bytes
that are not a SampleArray) is counted and logged; the node keeps running.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from rclpy.serialization import serialize_message

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.msg import SampleArray
from stipp_msgs.srv import QueryPosterior
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 100.0, 0.0, 100.0)
GOOD = [(10.0 + 8 * i, 20.0 + 5 * i, 5.0 * i, math.sin(i / 2.0), 0.01 + 0.001 * i)
        for i in range(10)]


def sample(x: float, y: float, stamp: float, value: float, noise: float,
           frame: str = "map") -> SampleMsg:
    msg = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id="burst")
    msg.header.stamp = ros_io.seconds_to_stamp(stamp)
    msg.header.frame_id = frame
    return msg


def batch(t0: float) -> tuple[SampleArray, dict[str, int]]:
    """The good samples interleaved with one bad sample of each kind, and the expected counts."""
    x, y, t, _, n = GOOD[3]
    bad = [
        (sample(math.nan, 50.0, t0 + 1, 0.3, 0.01), "non_finite"),
        (sample(50.0, 50.0, t0 + 1, math.inf, 0.01), "non_finite"),
        (sample(150.0, 50.0, t0 + 1, 0.3, 0.01), "out_of_domain"),
        (sample(50.0, 50.0, t0 + 1, 0.3, 0.0), "bad_noise_variance"),
        (sample(50.0, 50.0, t0 + 1, 0.3, 0.01, frame="odom"), "wrong_frame_id"),
        (sample(x, y, t0 + t, 5.0, n), "duplicate"),
        (sample(50.0, 50.0, t0 + 3700.0, 0.3, 0.01), "stamp_in_future"),
        (sample(50.0, 50.0, t0 - 3600.0, 0.3, 0.01), "stamp_before_mission"),
    ]
    arr = SampleArray()
    arr.header.frame_id = "map"
    for i, (x, y, t, v, n) in enumerate(GOOD):
        arr.samples.append(sample(x, y, t0 + t, v, n))
        if 3 <= i < 3 + len(bad):
            arr.samples.append(bad[i - 3][0])
    arr.samples.extend(m for m, _ in bad[len(GOOD) - 3:])
    expected = {"accepted": len(GOOD)}
    for _, reason in bad:
        expected[reason] = expected.get(reason, 0) + 1
    return arr, expected


def mission_start(probe: Probe) -> float:
    """A mission that started 100 s ago (an integral ROS time keeps stamps exact)."""
    return float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 100.0


def test_mapper_admits_each_sample_of_a_batch(tmp_path) -> None:
    probe = Probe("batch_test_probe")
    t0 = mission_start(probe)
    hyper = GPHyperparameters(spatial_lengthscale=20.0, temporal_lengthscale=10.0)
    params = write_params(tmp_path / "mapper.yaml", "mapper", bounds=list(BOUNDS),
                          mission_start=t0, spatial_lengthscale=20.0, temporal_lengthscale=10.0,
                          stamp_tolerance=2.0)
    proc = start_node("stipp_planner", "mapper", tmp_path, "batch_mapper", params)
    try:
        pub = probe.node.create_publisher(SampleArray, "/batch_mapper/sample_batches",
                                          ros_io.QOS_SAMPLES)
        diag = probe.record(DiagnosticArray, "/diagnostics", 10)
        probe.wait(lambda: pub.get_subscription_count() > 0, 30, "the mapper", (proc,))
        arr, expected = batch(t0)
        pub.publish(arr)
        pub.publish(serialize_message(arr)[:-7])  # truncated bytes: not a SampleArray
        expected.update(samples_in_gp=len(GOOD), received=len(arr.samples), rejected_batches=1)

        def counted() -> bool:
            c = diagnostics_values(diag, "/batch_mapper/mapper: samples")
            return all(c.get(k) == str(v) for k, v in expected.items())
        probe.wait(counted, 20, f"diagnostics {expected}", (proc,))
        client = probe.node.create_client(QueryPosterior, "/batch_mapper/query_posterior")
        q = np.array([[15.0, 30.0, 12.0], [50.0, 50.0, 40.0], [90.0, 80.0, 45.0]])
        answer = probe.call(client, QueryPosterior.Request(x=q[:, 0].tolist(),
                                                           y=q[:, 1].tolist(),
                                                           t=q[:, 2].tolist()))
        gp = SpatioTemporalGP(hyper)
        gp.add_observations(np.array([g[:3] for g in GOOD]), np.array([g[3] for g in GOOD]),
                            np.array([g[4] for g in GOOD]))
        mean, var = gp.predict(q)
        assert answer.error == ""
        np.testing.assert_allclose(answer.mean, mean, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(answer.variance, var, rtol=1e-9, atol=1e-12)
        assert proc.alive()
        assert "rejected a sample_batches message: SampleArray: " in proc.output()
    finally:
        proc.interrupt()
        probe.close()


def test_planner_admits_each_sample_of_a_batch(tmp_path) -> None:
    probe = Probe("batch_test_robot")
    t0 = mission_start(probe)
    params = write_params(
        tmp_path / "planner.yaml", "planner", planner="IIG-ST", bounds=list(BOUNDS),
        t_max=200.0, spatial_lengthscale=20.0, temporal_lengthscale=10.0, mission_start=t0,
        stamp_tolerance=2.0, max_iterations=10)
    proc = start_node("stipp_planner", "planner", tmp_path, "batch_planner", params)
    try:
        pub = probe.node.create_publisher(SampleArray, "/batch_planner/sample_batches",
                                          ros_io.QOS_SAMPLES)
        diag = probe.record(DiagnosticArray, "/diagnostics", 10)
        probe.wait(lambda: pub.get_subscription_count() > 0, 30, "the planner", (proc,))
        arr, expected = batch(t0)
        pub.publish(arr)
        expected["samples_in_training_set"] = len(GOOD)

        def counted() -> bool:
            c = diagnostics_values(diag, "/batch_planner/planner: samples")
            return all(c.get(k) == str(v) for k, v in expected.items())
        probe.wait(counted, 20, f"diagnostics {expected}", (proc,))
        assert proc.alive()
    finally:
        proc.interrupt()
        probe.close()
