"""The installed ``field_sim`` (ocean world, with land) driven by the test acting as planner.

Bad Paths (empty, NaN, outside the domain, across land, times going backwards, wrong frame,
stale) are each counted on ``/diagnostics`` and logged, and the vehicle keeps the previous
plan: when the planner only sends bad paths at ``t_1`` the lockstep times out and the vehicle
goes on along the plan of ``t_0``, sampling exactly at its waypoints.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, start_node, write_params
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from stipp_contract import ros_io
from stipp_field_sim.field import segment_is_valid
from stipp_field_sim.ocean import WAVE_GLIDER_SPEED_KM_PER_DAY, default_ocean_field
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

NS = "field_sim_test"
WEEK = 7.0


def land_crossing_target(start: np.ndarray, reach: float) -> np.ndarray:
    """A water point within ``reach`` whose straight leg from ``start`` crosses land."""
    field = default_ocean_field()
    for radius in (0.9 * reach, 0.6 * reach):
        for angle in np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False):
            p = start + radius * np.array([math.cos(angle), math.sin(angle)])
            if field.is_valid(*p) and not segment_is_valid(field, start, p):
                return p
    raise AssertionError("no land-crossing leg found near the start")


def path(rows: list[tuple[float, float, float]], stamp: float, frame: str = "map") -> PathMsg:
    msg = ros_io.waypoints_to_path(np.array(rows, dtype=float).reshape(-1, 3), stamp, "map")
    msg.header.frame_id = frame
    return msg


def test_bad_paths_rejected_and_previous_plan_kept(tmp_path: Path) -> None:
    field = default_ocean_field()
    b = field.bounds
    start = np.array([0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])])
    params = write_params(
        tmp_path / "field_sim.yaml", "field_sim", scenario="ocean", t_max=4 * WEEK,
        sampling_interval=WEEK, replanning_interval=2 * WEEK, clock_step=1.0,
        max_speed=WAVE_GLIDER_SPEED_KM_PER_DAY, grid_nx=5, grid_ny=5, grid_nt=2,
        lockstep_timeout=4.0, exit_when_done=True, seed=5,
    )
    probe = Probe("field_sim_test_planner")
    # Deeper than QOS_LATCHED, so that no bad path is overwritten before it is delivered.
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = probe.node.create_publisher(PathMsg, f"/{NS}/waypoints", qos)
    poses = probe.record(PoseStamped, f"/{NS}/vehicle/pose", ros_io.QOS_POSE)
    samples = probe.record(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
    diag = probe.record(DiagnosticArray, "/diagnostics", 100)
    sim = start_node("stipp_field_sim", "field_sim", tmp_path, NS, params)
    try:
        probe.wait(lambda: bool(poses) and pub.get_subscription_count() > 0, 60,
                   "the pose at t = 0", (sim,))
        x0, y0 = poses[-1].pose.position.x, poses[-1].pose.position.y
        assert (x0, y0) == pytest.approx(tuple(start))
        # Plan A: 100 km east, back, 100 km west, back, on schedule, all water.
        plan_a = [(x0 + 100.0, y0, 7.0), (x0, y0, 14.0), (x0 - 100.0, y0, 21.0), (x0, y0, 28.0)]
        land = land_crossing_target(start, WAVE_GLIDER_SPEED_KM_PER_DAY * WEEK)
        bad_t0 = [
            path([], 0.0),
            path([(x0 + 10.0, math.nan, 7.0)], 0.0),
            path([(b[0] - 50.0, y0, 7.0)], 0.0),
            path([(land[0], land[1], 7.0)], 0.0),
            path([(x0 + 10.0, y0, 14.0), (x0 + 20.0, y0, 7.0)], 0.0),
            path([(x0 + 10.0, y0, 7.0)], 0.0, frame="odom"),
        ]
        for msg in [*bad_t0, path(plan_a, 0.0)]:
            pub.publish(msg)
            probe.spin()
        # t_1 = 14: only bad answers; the lockstep times out and plan A goes on.
        probe.wait(lambda: any(ros_io.stamp_to_seconds(p.header.stamp) == 14.0 for p in poses),
                   30, "the pose at t = 14", (sim,))
        for msg in [path([(x0 + 10.0, math.inf, 21.0)], 14.0), path(plan_a, 0.0)]:
            pub.publish(msg)
            probe.spin()
        probe.wait(lambda: not sim.alive(), 60, "the survey to complete")
        assert sim.popen.returncode == 0, sim.output()
        probe.wait(lambda: len(samples) == 5, 60, "5 samples")
        got = [(m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp)) for m in samples]
        assert got[0] == pytest.approx((x0, y0, 0.0))
        np.testing.assert_allclose(got[1:], plan_a, rtol=0, atol=1e-6)

        def counted() -> bool:
            c = diagnostics_values(diag, f"/{NS}/field_sim: waypoints")
            return c.get("lockstep_timeouts") == "1"
        probe.wait(counted, 60, "the final diagnostics")
        counts = diagnostics_values(diag, f"/{NS}/field_sim: waypoints")
        assert {k: int(v) for k, v in counts.items()} == {
            "path_rejected_empty": 1, "path_rejected_non_finite": 2,
            "path_rejected_out_of_domain_or_land": 2, "path_rejected_time_reversed": 1,
            "path_rejected_wrong_frame_id": 1, "path_rejected_stale": 1, "paths_accepted": 1,
            "lockstep_timeouts": 1, "samples_published": 5, "callback_errors": 0,
            "path_rejected_second_source": 0, "waypoints_publishers": 1,
        }
        log = sim.output()
        assert ("rejected waypoints (empty): the path has no poses; keeping the previous plan"
                in log)
        assert "no plan stamped t_1 = 14 s after 4 s; keeping the last plan" in log
        assert "Traceback" not in log
    finally:
        sim.interrupt()
        probe.close()
