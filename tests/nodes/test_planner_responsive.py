"""The planner stays responsive while it plans, and one vehicle gets one planner.

Real processes over DDS. (1) During a 5 s plan the planner's parameter service answers (each
call within 1 s) and a parameter change is accepted but takes effect only at the next plan.
(2) A second planner on the same ``waypoints`` is reported by both planners (log and
``planner/status``) and by ``field_sim``; the one that started later stands by, so field_sim
follows one source.
"""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import PlannerStatus
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
SLOW = dict(planner="IIG-ST", seed=1, bounds=[0.0, 100.0, 0.0, 100.0], t_max=1000.0,
            sampling_interval=1.0, replanning_interval=2.0, planning_horizon=6.0,
            near_radius=20.0, min_child_separation=0.0, max_iterations=100_000,
            max_wall_time=5.0, variance_threshold=1e-9, grid_nx=8, grid_ny=8, grid_nt=11,
            spatial_lengthscale=20.0, temporal_lengthscale=10.0, mission_start=-1.0,
            stale_timeout=60.0, sample_wait_timeout=1.0)


def test_parameters_answer_during_a_plan(tmp_path: Path) -> None:
    ns = "planner_busy"
    probe = Probe("planner_busy_probe")
    planner = start_node("stipp_planner", "planner", tmp_path, ns,
                         write_params(tmp_path / "planner.yaml", "planner", **SLOW))
    try:
        node = probe.node
        pub_pose = node.create_publisher(type(ros_io.pose_msg(0, 0, 0, "map")),
                                         f"/{ns}/vehicle/pose", ros_io.QOS_POSE)
        pub_sample = node.create_publisher(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES)
        status = probe.record(PlannerStatus, f"/{ns}/planner/status", STATUS_QOS)
        probe.wait(lambda: "ready; waiting for samples" in planner.output(), 60,
                   "the planner's 'ready' log", (planner,))
        probe.wait(lambda: pub_pose.get_subscription_count() > 0
                   and pub_sample.get_subscription_count() > 0, 30, "the subscriptions")
        # Only a pose stamped within stamp_tolerance (1 s) of the planner's clock starts the
        # mission; under load one can arrive later than that, so the pose (and a sample of the
        # same instant) is sent again every 0.5 s until one has started it.
        sent = [-math.inf]

        def started() -> bool:
            if "mission start set" in planner.output():
                return True
            if time.monotonic() - sent[0] >= 0.5:
                sent[0] = time.monotonic()
                t = node.get_clock().now().nanoseconds * 1e-9
                pub_pose.publish(ros_io.pose_msg(50.0, 50.0, t, "map"))
                pub_sample.publish(ros_io.sample_to_msg(Sample(50.0, 50.0, t, 0.3, 0.01), "map",
                                                        "r"))
            return False
        probe.wait(started, 30, "the first pose", (planner,))
        fqn = f"/{ns}/planner"
        latencies: list[float] = []
        changed = False
        while not any(s.replanning_index == 0 for s in status):
            tic = time.monotonic()
            assert probe.get_parameter(fqn, "max_wall_time") == (1.0 if changed else 5.0)
            latencies.append(time.monotonic() - tic)
            if len(latencies) == 3:
                result = probe.set_parameter(fqn, "planner", "IIG")
                assert result.successful, result.reason
                assert probe.set_parameter(fqn, "max_wall_time", 1.0).successful
                changed = True
            pause = time.monotonic() + 0.25
            probe.wait(lambda end=pause: time.monotonic() >= end, 2, "a pause")
            assert planner.alive(), planner.output()
            assert len(latencies) < 200, "plan 0 never finished"
        first = next(s for s in status if s.replanning_index == 0)
        # The calls were made while plan 0 ran for its whole 5 s, and each answered in < 1 s.
        assert first.planning_wall_time >= 4.5, first
        assert len(latencies) >= 4 and max(latencies) < 1.0, latencies
        # The change took effect between plans: plan 0 kept IIG-ST and 5 s, the next is IIG.
        assert first.planner == "IIG-ST"
        now = node.get_clock().now().nanoseconds * 1e-9
        pub_sample.publish(ros_io.sample_to_msg(Sample(52.0, 50.0, now, 0.2, 0.01), "map", "r"))
        pub_pose.publish(ros_io.pose_msg(52.0, 50.0, now, "map"))
        probe.wait(lambda: any(s.replanning_index > 0 and s.tree_size > 0 for s in status), 30,
                   "the next plan", (planner,))
        nxt = next(s for s in status if s.replanning_index > 0 and s.tree_size > 0)
        assert nxt.planner == "IIG" and nxt.planning_wall_time < 4.0, nxt
        assert "parameters applied; now IIG" in planner.output()
        # planner/status is latched with depth 1: a late joiner gets the newest only.
        late = probe.record(PlannerStatus, f"/{ns}/planner/status", ros_io.QOS_LATCHED, "late")
        probe.wait(lambda: bool(late), 60, "planner/status for a late joiner")
        newest = max(s.replanning_index for s in status)
        assert len(late) == 1 and late[0].replanning_index == newest
    finally:
        planner.interrupt()
        probe.close()


FIELD = dict(t_max=40.0, ad_resolution=64, ad_output_resolution=32, ad_substeps=5, ad_dt=1.0,
             field_seed=0, use_cache=False, grid_nx=10, grid_ny=10, grid_nt=5,
             exit_when_done=False, lockstep_timeout=60.0, planner_wait_timeout=60.0,
             noise_variance=0.01, planner="IIG-ST")
PLANNER = dict(t_max=40.0, grid_nx=8, grid_ny=8, grid_nt=6, max_iterations=20,
               max_wall_time=60.0, use_sim_time=True)


def test_two_planners_on_one_vehicle(tmp_path: Path) -> None:
    ns = "two_planners"
    probe = Probe("two_planners_probe")
    status = probe.record(PlannerStatus, f"/{ns}/planner/status", STATUS_QOS)
    diag = probe.record(DiagnosticArray, "/diagnostics", 50)
    remap = ["-r", f"/clock:=/{ns}/clock"]
    pp = write_params(tmp_path / "planner.yaml", "planner", **PLANNER)
    first = start_node("stipp_planner", "planner", tmp_path, ns, pp, remap, tag="_a")
    procs = [first]
    try:
        probe.wait(lambda: "ready; waiting" in first.output(), 60, "planner A", (first,))
        second = start_node("stipp_planner", "planner", tmp_path, ns, pp, remap, tag="_b")
        procs.append(second)
        probe.wait(lambda: "stands by" in second.output() and "keeps publishing" in
                   first.output(), 60, "both planners reporting each other", (first, second))
        for p in (first, second):
            assert f"2 publishers on /{ns}/waypoints" in p.output()
        sim = start_node("stipp_field_sim", "field_sim", tmp_path, ns,
                         write_params(tmp_path / "field_sim.yaml", "field_sim", **FIELD), remap)
        procs.append(sim)
        probe.wait(lambda: "survey complete" in sim.output(), 120, "the survey", tuple(procs))
        # field_sim checks its waypoints publishers at the start and then every second: a
        # survey this short may end before discovery has shown it both planners.
        probe.wait(lambda: f"2 publishers on /{ns}/waypoints" in sim.output()
                   and "one planner per vehicle" in sim.output(), 20,
                   "field_sim reporting the two planners", (sim,))
        # Both planners say so on planner/status; only the first one's plans went out. The
        # later one says "stands by" when it finds its rival and in every plan it keeps back;
        # whether it plans at all depends on discovery: the lockstep survey may end before it
        # has matched field_sim's samples (its newest status is then the rival report).
        probe.wait(lambda: any("stands by" in s.message for s in status)
                   and any("keeps publishing" in s.message for s in status), 20,
                   "both planners' statuses")
        counts: dict[str, str] = {}

        def field_sim_counts() -> bool:
            # field_sim publishes its counters every second and once more at the end: the
            # newest message on record may still be one from before the last plans.
            counts.update(diagnostics_values(diag, f"/{ns}/field_sim: waypoints"))
            return (counts.get("waypoints_publishers") == "2"
                    and counts.get("paths_accepted") == "4")
        with contextlib.suppress(TimeoutError):
            probe.wait(field_sim_counts, 20, "field_sim's final counters")
        assert counts.get("waypoints_publishers") == "2", counts
        # One plan per instant t_0 ... t_3 followed, none rejected as stale or a second source.
        assert counts["paths_accepted"] == "4", counts
        assert counts["lockstep_timeouts"] == "0", counts
        for p in procs:
            assert "Traceback" not in p.output()
    finally:
        for p in reversed(procs):
            p.interrupt()
        probe.close()
