"""``sample_adapter`` as real processes: standard sensor messages reach the mapper as samples.

Two adapters run beside a mapper in one namespace: one reads ``std_msgs/Float64`` (timed at
receipt) with the position from ``PoseStamped``, the other ``sensor_msgs/Temperature`` (timed
by its stamp, its ``variance`` the noise) with the position from ``NavSatFix`` fixes projected
at a datum off Oahu. The test process is the vehicle: positions at 5 Hz along a known
straight track at constant velocity (so linear interpolation is exact), readings at 4 Hz
stamped between positions, with wall-clock stamps and sensor-data QoS. Checked on the mapper's
``training_set``: every sample sits on the track at its own stamp (to 1 mm), with the right
noise; while the positions stop for 3 s, readings are rejected as ``no_position`` (counted on
``/diagnostics``) and no sample lies in the outage.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from node_harness import Probe, diagnostics_values, start_node, stop_graph, write_params
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import NavSatFix, Temperature
from std_msgs.msg import Float64
from stipp_testing import Process, installed_executable

from stipp_contract import ros_io
from stipp_msgs.msg import SampleArray
from stipp_planner.geo.datum import Datum

pytestmark = pytest.mark.ros

NS = "adapter_test"
DATUM = Datum(21.28, -157.85)
MAX_GAP = 0.5
OUTAGE = (6.0, 9.0)  # survey seconds without positions
END = 13.0


def track(tau: float) -> tuple[float, float]:
    """The vehicle's map position [m] at ``tau`` s after the start: 4 m/s east, 2 m/s north."""
    return 50.0 + 4.0 * tau, 60.0 + 2.0 * tau


def stamp(t: float) -> object:
    return ros_io.seconds_to_stamp(t)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, object]]:
    tmp = tmp_path_factory.mktemp("sample_adapter")
    probe = Probe("sample_adapter_probe")
    procs: list[Process] = []
    try:
        mapper = start_node("stipp_planner", "mapper", tmp, NS, write_params(
            tmp / "mapper.yaml", "mapper", bounds=[0.0, 500.0, 0.0, 500.0],
            training_set_period=0.2, grid_nx=5, grid_ny=5), robot_qos=True)
        float_adapter = start_node("stipp_planner", "sample_adapter", tmp, NS, write_params(
            tmp / "float.yaml", "float_adapter", sensor_type="std_msgs/msg/Float64",
            sensor_id="float64", noise_variance=0.02, max_pose_gap=MAX_GAP),
            extra=["-r", "sensor:=float_sensor", "-r", "__node:=float_adapter"], tag="_float")
        temp_adapter = start_node("stipp_planner", "sample_adapter", tmp, NS, write_params(
            tmp / "temp.yaml", "temp_adapter", sensor_type="sensor_msgs/Temperature",
            sensor_id="temperature", pose_source="navsat",
            datum=[DATUM.latitude, DATUM.longitude], max_pose_gap=MAX_GAP),
            extra=["-r", "sensor:=temperature", "-r", "__node:=temp_adapter"], tag="_temp")
        procs = [mapper, float_adapter, temp_adapter]
        node = probe.node
        qos = qos_profile_sensor_data
        pub_pose = node.create_publisher(PoseStamped, f"/{NS}/vehicle/pose", qos)
        pub_fix = node.create_publisher(NavSatFix, f"/{NS}/vehicle/fix", qos)
        pub_float = node.create_publisher(Float64, f"/{NS}/float_sensor", qos)
        pub_temp = node.create_publisher(Temperature, f"/{NS}/temperature", qos)
        training = probe.record(SampleArray, f"/{NS}/training_set", ros_io.QOS_LATCHED)
        diag = probe.record(DiagnosticArray, "/diagnostics", 100)
        probe.wait(lambda: all(p.get_subscription_count() > 0 for p in
                               (pub_pose, pub_fix, pub_float, pub_temp)),
                   60, "the adapters' subscriptions", tuple(procs))
        now = lambda: node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
        t0 = now()
        # Readings start 1 s after the positions: a best-effort message sent while the
        # adapter's reader is still matching may be lost, and the first ones are not checked.
        next_pos, next_read, k = t0, t0 + 1.07, 0
        float_sent: list[float] = []
        pos_sent: list[float] = []
        while (t := now()) < t0 + END:
            probe.spin()
            tau = t - t0
            if t >= next_pos:
                next_pos += 0.2
                if not OUTAGE[0] <= tau < OUTAGE[1]:
                    x, y = track(tau)
                    pose = PoseStamped()
                    pose.header.stamp, pose.header.frame_id = stamp(t), "map"
                    pose.pose.position.x, pose.pose.position.y = x, y
                    pose.pose.orientation.w = 1.0
                    pub_pose.publish(pose)
                    pos_sent.append(t)
                    lat, lon = DATUM.to_geographic(x, y)
                    fix = NavSatFix(latitude=float(lat), longitude=float(lon),
                                    altitude=math.nan)
                    fix.header.stamp, fix.header.frame_id = stamp(t), "gps"
                    fix.status.status = 0
                    pub_fix.publish(fix)
            if t >= next_read:
                next_read += 0.25
                k += 1
                pub_float.publish(Float64(data=float(k)))
                float_sent.append(t)
                reading = Temperature(temperature=20.0 + 0.1 * k, variance=0.04)
                reading.header.stamp = stamp(t - 0.1)  # measured 0.1 s before it is sent
                pub_temp.publish(reading)
        # Everything sent before the end is decided within max_pose_gap of it.
        def done() -> bool:
            counts = [diagnostics_values(diag, f"/{NS}/{n}: readings")
                      for n in ("float_adapter", "temp_adapter")]
            return all(c and int(c["readings_received"]) == int(c["samples_published"]) + sum(
                int(v) for key, v in c.items() if key.startswith("reading_rejected"))
                and int(c["readings_waiting"]) == 0 for c in counts) and bool(training)
        probe.wait(done, 60, "every reading published or rejected", tuple(procs))
        # The training set (every 0.2 s) may run ahead of an adapter's last /diagnostics (every
        # second): wait until both say the same, adapter by adapter.
        def in_training() -> bool:
            for name, sensor in (("float_adapter", "float64"), ("temp_adapter", "temperature")):
                c = diagnostics_values(diag, f"/{NS}/{name}: readings")
                if sum(m.sensor_id == sensor for m in training[-1].samples) != int(
                        c["samples_published"]):
                    return False
            return done()
        probe.wait(in_training, 60, "every published sample in the mapper's training_set",
                   tuple(procs))
        yield {"t0": t0, "training": training[-1], "diag": diag, "sent": k,
               "float_sent": float_sent, "pos_sent": pos_sent}
    finally:
        stop_graph(procs, probe)


def test_every_sample_lies_on_the_track_at_its_stamp(run: dict) -> None:
    t0 = run["t0"]
    samples = run["training"].samples
    by_sensor = {s: [m for m in samples if m.sensor_id == s] for s in ("float64", "temperature")}
    assert len(by_sensor["float64"]) >= 20 and len(by_sensor["temperature"]) >= 20, \
        {k: len(v) for k, v in by_sensor.items()}
    for m in samples:
        tau = ros_io.stamp_to_seconds(m.header.stamp) - t0
        x, y = track(tau)
        assert math.hypot(m.x - x, m.y - y) < 1e-3, (m.sensor_id, tau, m.x, m.y, x, y)
        assert m.header.frame_id == "map"
    assert {m.noise_variance for m in by_sensor["temperature"]} == {0.04}
    assert {m.noise_variance for m in by_sensor["float64"]} == {0.02}
    # Temperature: its own stamp (the values say which reading it was).
    for m in by_sensor["temperature"]:
        k = round((m.value - 20.0) / 0.1)
        assert ros_io.stamp_to_seconds(m.header.stamp) == pytest.approx(
            run["float_sent"][k - 1] - 0.1, abs=1e-6)
    # Float64: the time of receipt, after it was sent.
    for m in by_sensor["float64"]:
        sent = run["float_sent"][int(m.value) - 1]
        assert 0.0 <= ros_io.stamp_to_seconds(m.header.stamp) - sent < 2.0


def test_readings_without_a_nearby_position_are_counted_not_paired(run: dict) -> None:
    t0 = run["t0"]
    for m in run["training"].samples:
        tau = ros_io.stamp_to_seconds(m.header.stamp) - t0
        # Positions at most 0.2 s apart outside the outage: inside it, none within MAX_GAP.
        assert not OUTAGE[0] + MAX_GAP < tau < OUTAGE[1] - MAX_GAP, (m.sensor_id, tau)
    # Temperature readings carry their stamps: exactly those without a position sent within
    # MAX_GAP before and after them have none (the track's rule, applied to what was sent).
    pos = np.array(run["pos_sent"])
    stamps = np.array(run["float_sent"]) - 0.1

    def bracketed(r: float) -> bool:
        return bool(np.any((pos <= r + 1e-9) & (r - pos <= MAX_GAP)) and
                    np.any((pos >= r - 1e-9) & (pos - r <= MAX_GAP)))
    unbracketed = {k for k, r in enumerate(stamps, start=1) if not bracketed(r)}
    published = {round((m.value - 20.0) / 0.1) for m in run["training"].samples
                 if m.sensor_id == "temperature"}
    # No reading without a position either side is paired, whatever the transport lost.
    assert not published & unbracketed, sorted(published & unbracketed)
    counts = diagnostics_values(run["diag"], f"/{NS}/temp_adapter: readings")
    # Best-effort readings and fixes may be dropped under load (the adapter's sensor-data
    # queue is 5 deep): each lost reading lowers the count by at most one, each lost fix may
    # leave a reading unbracketed. Exact when nothing is lost.
    lost_readings = len(stamps) - int(counts["readings_received"])
    lost_fixes = len(pos) - int(counts["fixes_accepted"])
    assert lost_readings + lost_fixes <= 4, counts
    rejected = int(counts["reading_rejected_no_position"])
    assert len(unbracketed) - lost_readings <= rejected <= len(unbracketed) + lost_fixes, \
        (counts, len(unbracketed))
    assert int(counts["samples_published"]) == len(published)
    for name in ("float_adapter", "temp_adapter"):
        counts = diagnostics_values(run["diag"], f"/{NS}/{name}: readings")
        # Every reading between the last position before the outage and the first after it
        # (3 to 3.2 s at 4 readings / s: 11 to 13) has no position on one side within 0.5 s;
        # so may the last ones (after the last position).
        assert 11 <= int(counts["reading_rejected_no_position"]) <= 13 + 3, counts
    fixes = diagnostics_values(run["diag"], f"/{NS}/temp_adapter: readings")
    assert int(fixes["fixes_accepted"]) > 40 and fixes["fix_rejected_no_fix"] == "0"


def test_navsat_without_a_datum_exits_2(tmp_path: Path) -> None:
    proc = Process([installed_executable("stipp_planner", "sample_adapter"), "--ros-args",
                    "-r", "__ns:=/adapter_nodatum", "-p", "pose_source:=navsat"],
                   tmp_path / "nodatum.log")
    assert proc.popen.wait(timeout=60) == 2
    assert "datum is required" in proc.output()
