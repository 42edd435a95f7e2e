"""The installed ``mapper`` on simulated time: samples ahead of a lagging ``/clock`` are held.

``/clock`` comes on its own topic (best effort, depth 1) and lockstep publishes a replanning
interval in one burst, so a sample can arrive before the clock that covers its stamp. The
mapper must hold it (counted as ``held_for_clock``) and admit it once the clock reaches it,
not reject it as "in the future" and lose it (a CI run lost one this way). A stamp an hour
ahead is not a lag: it is rejected at once.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from rosgraph_msgs.msg import Clock as ClockMsg

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

NS = "mapper_sim_time"


def test_a_sample_ahead_of_the_clock_is_held_until_the_clock_reaches_it(tmp_path: Path) -> None:
    probe = Probe("mapper_sim_time_probe")
    now = {"t": 100.0}
    clock = probe.node.create_publisher(ClockMsg, "/clock", 10)
    # The clock runs as a simulator's does: republished often (its subscription is best effort).
    probe.node.create_timer(
        0.05, lambda: clock.publish(ClockMsg(clock=ros_io.seconds_to_stamp(now["t"]))))
    pub = probe.node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
    diag = probe.record(DiagnosticArray, "/diagnostics", 10)
    params = write_params(tmp_path / "mapper.yaml", "mapper", use_sim_time=True,
                          bounds=[0.0, 100.0, 0.0, 100.0], grid_nx=5, grid_ny=5,
                          stamp_tolerance=1.0)
    proc = start_node("stipp_planner", "mapper", tmp_path, NS, params)

    def send(stamp: float, x: float) -> None:
        msg = SampleMsg(x=x, y=50.0, value=0.5, noise_variance=0.01, sensor_id="test")
        msg.header.stamp, msg.header.frame_id = ros_io.seconds_to_stamp(stamp), "map"
        pub.publish(msg)

    def counts_are(expected: dict[str, int]) -> bool:
        c = diagnostics_values(diag, f"/{NS}/mapper: samples")
        return all(c.get(k) == str(v) for k, v in expected.items())

    try:
        probe.wait(lambda: pub.get_subscription_count() > 0, 30, "the mapper", (proc,))
        send(100.0, 10.0)
        probe.wait(lambda: counts_are({"accepted": 1, "samples_in_gp": 1}), 30,
                   "the sample at the clock's time", (proc,))
        send(108.0, 20.0)         # 8 s ahead of the clock: a lag, held
        send(100.0 + 3600.0, 30.0)  # an hour ahead: not a lag, rejected
        probe.wait(lambda: counts_are({"accepted": 1, "held_for_clock": 1,
                                       "stamp_in_future": 1, "received": 3}), 30,
                   "the sample 8 s ahead held, the one an hour ahead rejected", (proc,))
        now["t"] = 108.0
        probe.wait(lambda: counts_are({"accepted": 2, "samples_in_gp": 2, "held_for_clock": 0,
                                       "stamp_in_future": 1, "received": 3}), 30,
                   "the held sample admitted once the clock reached it", (proc,))
        assert "Traceback" not in proc.output()
    finally:
        proc.interrupt()
        probe.close()
