"""kill -9 of graph processes mid-survey (issue 8, item 2): real processes, real DDS, lockstep.

Reduced survey (the settings of tests/nodes/test_survey_graph.py with t_max = 30 or 40: a small
advection-diffusion field, 20 tree iterations per plan). Oracles:

* mapper: a second mapper in another namespace on the same ``samples`` (never killed) and the
  core :class:`SpatioTemporalGP` on the samples the test recorded. The killed-and-restarted
  mapper must hold every sample (DDS transient-local history of ``samples``) and answer the
  same posterior within 1e-9 (relative; the blocks are added in another grouping).
* planner: the headless runner with the graph's per-replanning generator. A planner killed
  after the plan of t = 10 and restarted must make the remaining plans itself (no lockstep
  timeout) and the survey's samples must equal the uninterrupted (headless) survey (1e-9).
* field_sim: the planner must keep its last plan latched and say so (status + log).
* recorder: tests/nodes/test_recorder_process.py::
  test_kill_9_loses_under_a_second_and_a_restart_continues_in_a_new_split.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, start_node, write_params
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from stipp_testing import Process

from stipp_contract import ros_io
from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_msgs.msg import PlannerStatus
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.srv import QueryPosterior
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.simulation.simulated_survey import run_survey

pytestmark = pytest.mark.ros

SEED, START = 11, (250.0, 250.0)
# The reduced survey of tests/nodes/test_survey_graph.py.
FIELD = dict(ad_resolution=64, ad_output_resolution=32, ad_substeps=5, ad_dt=1.0,
             field_seed=0, use_cache=False, grid_nx=10, grid_ny=10, grid_nt=5,
             exit_when_done=True, lockstep_timeout=60.0, planner_wait_timeout=60.0,
             scenario="advection_diffusion", ad_domain_size=500.0, noise_variance=0.01)
PLANNER = dict(grid_nx=8, grid_ny=8, grid_nt=6, max_iterations=20, max_wall_time=60.0,
               use_sim_time=True)
QUERY = np.array([[x, y, t] for x in (50.0, 250.0, 450.0) for y in (100.0, 400.0)
                  for t in (0.0, 20.0, 40.0)])


class Graph:
    """field_sim + planner (+ mappers) in namespace ``ns`` and what the test recorded."""

    def __init__(self, probe: Probe, tmp: Path, ns: str, t_max: float,
                 planner: dict[str, Any] | None = None, **field: Any) -> None:
        self.probe, self.tmp, self.ns, self.t_max = probe, tmp, ns, t_max
        self.samples = probe.record(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES, f"{ns}s")
        self.paths = probe.record(PathMsg, f"/{ns}/waypoints", ros_io.QOS_LATCHED, f"{ns}w")
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", ros_io.QOS_HISTORY,
                                   f"{ns}p")
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 50, f"{ns}d")
        self.planner_params = write_params(tmp / f"{ns}_planner.yaml", "planner", seed=SEED,
                                           **{**PLANNER, "t_max": t_max, **(planner or {})})
        fp = write_params(tmp / f"{ns}_field_sim.yaml", "field_sim", seed=SEED,
                          start_x=START[0], start_y=START[1], planner="IIG-ST",
                          **{**FIELD, "t_max": t_max, **field})
        self.field_sim = start_node("stipp_field_sim", "field_sim", tmp, ns, fp)
        self.planner: Process | None = None
        self.others: list[Process] = []

    def start_planner(self, tag: str = "", extra: list[str] | None = None) -> Process:
        self.planner = start_node("stipp_planner", "planner", self.tmp, self.ns,
                                  self.planner_params, tag=tag, extra=extra)
        return self.planner

    def start_mapper(self, ns: str, tag: str = "") -> Process:
        mp = write_params(self.tmp / f"{ns}_mapper.yaml", "mapper", use_sim_time=True,
                          grid_nx=5, grid_ny=5, posterior_period=0.2)
        proc = start_node("stipp_planner", "mapper", self.tmp, ns, mp, tag=tag,
                          extra=["-r", f"samples:=/{self.ns}/samples"],
                          topics_namespace=self.ns)  # the overrides follow the remap
        self.others.append(proc)
        return proc

    def sample_times(self) -> list[float]:
        return [ros_io.stamp_to_seconds(m.header.stamp) for m in self.samples]

    def wait(self, cond: Any, timeout: float, what: str, procs: tuple[Process, ...]) -> None:
        self.probe.wait(cond, timeout, what, procs)

    def stop(self) -> None:
        for p in [self.field_sim, self.planner, *self.others]:
            if p is not None:
                p.interrupt()


def mapper_counts(g: Graph, ns: str) -> dict[str, str]:
    return diagnostics_values(g.diag, f"/{ns}/mapper: samples")


def query(probe: Probe, client: Any) -> QueryPosterior.Response:
    return probe.call(client, QueryPosterior.Request(
        x=QUERY[:, 0].tolist(), y=QUERY[:, 1].tolist(), t=QUERY[:, 2].tolist()))


def test_mapper_killed_mid_survey_recovers_every_sample(tmp_path: Path) -> None:
    probe = Probe("faults_mapper_probe")
    g = Graph(probe, tmp_path, "fault_m", 40.0)
    relay = Relay(probe, "fault_m", 10.0)  # the vehicle waits at t = 20 until released
    try:
        ref = g.start_mapper("fault_m_ref")
        victim = g.start_mapper("fault_m")
        g.wait(lambda: len(g.samples) >= 1, 60, "the sample at t = 0", (g.field_sim,))
        g.wait(lambda: mapper_counts(g, "fault_m").get("accepted") == "1"
               and mapper_counts(g, "fault_m_ref").get("accepted") == "1", 60,
               "both mappers to take the sample at t = 0", (ref, victim))
        g.start_planner(extra=["-r", "waypoints:=relay"])
        g.wait(lambda: 20.0 in relay.made and len(g.samples) == 5, 60, "t = 20",
               (g.field_sim, g.planner))
        g.wait(lambda: mapper_counts(g, "fault_m").get("samples_in_gp") == "5", 60,
               "5 samples in the mapper", (victim,))
        victim.kill()  # mid-survey: 5 of 9 samples taken
        assert victim.popen.returncode == -9
        g.diag.clear()  # forget the killed mapper's counters (same name)
        restarted = g.start_mapper("fault_m", tag="_restart")
        g.wait(lambda: mapper_counts(g, "fault_m").get("samples_in_gp") == "5", 60,
               "the restarted mapper to recover the 5 samples", (restarted,))
        relay.release()
        g.wait(lambda: not g.field_sim.alive(), 90, "the survey to complete", (g.planner, ref))
        assert "survey complete at t = 40 s: 9 samples" in g.field_sim.output()
        g.wait(lambda: len(g.samples) == 9, 60, "every sample", ())
        g.wait(lambda: mapper_counts(g, "fault_m").get("samples_in_gp") == "9"
               and mapper_counts(g, "fault_m_ref").get("samples_in_gp") == "9", 60,
               "both mappers to hold all 9 samples", (restarted, ref))
        got = query(probe, probe.node.create_client(QueryPosterior, "/fault_m/query_posterior"))
        want = query(probe, probe.node.create_client(QueryPosterior,
                                                     "/fault_m_ref/query_posterior"))
        assert got.error == "" and want.error == ""
        np.testing.assert_allclose(got.mean, want.mean, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got.variance, want.variance, rtol=1e-9, atol=1e-12)
        X = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp)]  # noqa: N806
                      for m in g.samples])
        gp = SpatioTemporalGP(GPHyperparameters(spatial_lengthscale=30.0,
                                                temporal_lengthscale=20.0))
        gp.add_observations(X, np.array([m.value for m in g.samples]),
                            np.array([m.noise_variance for m in g.samples]))
        mean, var = gp.predict(QUERY)
        np.testing.assert_allclose(got.mean, mean, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got.variance, var, rtol=1e-9, atol=1e-12)
        assert "Traceback" not in restarted.output()
        print(f"\nmapper kill -9 after 5 of 9 samples: the restarted mapper recovered 5/5 from "
              f"the durable history, then held 9/9; max |mean diff| vs uninterrupted "
              f"{np.max(np.abs(np.subtract(got.mean, want.mean))):.1e}")
    finally:
        g.stop()
        probe.close()


def headless(t_max: float) -> np.ndarray:
    field = make_world(WorldSpec.from_parameters({**FIELD, "t_max": t_max}))
    keys = ("grid_nx", "grid_ny", "grid_nt", "max_iterations", "max_wall_time")
    config = PlannerConfig(t_max=t_max, **{k: PLANNER[k] for k in keys})
    planner = make_planner("IIG-ST", config, np.random.default_rng(0), bounds=field.bounds,
                           seed=SEED)  # reseeded per replanning, as the node does
    result = run_survey(planner, field, config, start=START, rng=np.random.default_rng(SEED),
                        sensor_noise_variance=0.01)
    return np.column_stack([result.samples_X, result.samples_y])


class Relay:
    """Passes the plans of ``/<ns>/relay`` stamped <= ``limit`` on to ``/<ns>/waypoints``.

    ``made`` holds the stamps of every plan seen (filled while the probe spins); raising
    ``limit`` with :meth:`release` passes on the held ones too.
    """

    def __init__(self, probe: Probe, ns: str, limit: float) -> None:
        self.limit, self.made, self.held = limit, [], []
        self.pub = probe.node.create_publisher(PathMsg, f"/{ns}/waypoints", QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        probe.node.create_subscription(PathMsg, f"/{ns}/relay", self._on_plan,
                                       ros_io.QOS_LATCHED)

    def _on_plan(self, msg: PathMsg) -> None:
        self.made.append(ros_io.stamp_to_seconds(msg.header.stamp))
        if self.made[-1] <= self.limit:
            self.pub.publish(msg)
        else:
            self.held.append(msg)

    def release(self) -> None:
        self.limit = math.inf
        for msg in self.held:
            self.pub.publish(msg)
        self.held = []


def test_planner_killed_mid_survey_restarts_and_resumes(tmp_path: Path) -> None:
    probe = Probe("faults_planner_probe")
    g = Graph(probe, tmp_path, "fault_p", 40.0)
    # The first planner's plans reach field_sim through the test, which passes on those of
    # t = 0 and 10 only: the vehicle then waits (lockstep) for the plan of t = 20, and the
    # planner is killed once it made that plan, i.e. at a known point, however fast it runs.
    made = Relay(probe, "fault_p", 10.0).made
    try:
        g.wait(lambda: len(g.samples) >= 1, 60, "the sample at t = 0", (g.field_sim,))
        first = g.start_planner(extra=["-r", "waypoints:=relay"])
        g.wait(lambda: 20.0 in made, 60, "the first planner's plan of t = 20",
               (g.field_sim, first))
        first.kill()
        assert max(g.sample_times()) == 20.0  # the vehicle is waiting at t = 20
        second = g.start_planner(tag="_restart")
        g.wait(lambda: not g.field_sim.alive(), 90, "the survey to complete", (second,))
        assert g.field_sim.popen.returncode == 0, g.field_sim.output()
        g.wait(lambda: len(g.samples) == 9, 60, "every sample", ())
        want = headless(40.0)
        got = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp), m.value]
                        for m in g.samples])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        out = second.output()
        assert "t_2 = 20 s:" in out and "t_3 = 30 s:" in out and "t_1 = 10 s:" not in out, out
        assert "Traceback" not in out
        counts = diagnostics_values(g.diag, "/fault_p/field_sim: waypoints")
        assert counts.get("lockstep_timeouts") == "0", counts
        print("\nplanner kill -9 while the vehicle waited for the plan of t = 20: the restarted "
              "planner planned t = 20 and 30; the survey's 9 samples equal the uninterrupted run")
    finally:
        g.stop()
        probe.close()


def test_field_sim_killed_planner_holds_its_last_plan(tmp_path: Path) -> None:
    probe = Probe("faults_field_sim_probe")
    g = Graph(probe, tmp_path, "fault_f", 40.0, planner={"stale_timeout": 3.0})
    made = Relay(probe, "fault_f", 10.0).made  # field_sim then waits at t = 20
    try:
        g.wait(lambda: len(g.samples) >= 1, 60, "the sample at t = 0", (g.field_sim,))
        planner = g.start_planner(extra=["-r", "waypoints:=relay"])
        g.wait(lambda: 20.0 in made, 60, "the plan of t = 20", (g.field_sim, planner))
        g.field_sim.kill()
        g.wait(lambda: any(s.message.startswith("holding last plan") for s in g.status), 30,
               "a 'holding last plan' status", (planner,))
        hold = next(s for s in g.status if s.message.startswith("holding last plan"))
        assert "made at t = 20 s" in hold.message, hold.message
        assert "field simulator or sensor down?" in hold.message
        assert "holding the last plan, made at t = 20 s" in planner.output()
        g.wait(lambda: diagnostics_values(g.diag, "/fault_f/planner: samples").get(
            "holding_last_plan") == "true", 60, "holding_last_plan on /diagnostics", (planner,))
        # A late subscriber (a restarted controller) still gets the last plan, latched.
        late: list[PathMsg] = []
        probe.node.create_subscription(PathMsg, "/fault_f/relay", late.append,
                                       ros_io.QOS_LATCHED)
        g.wait(lambda: bool(late), 60, "the latched plan", (planner,))
        assert ros_io.stamp_to_seconds(late[-1].header.stamp) == 20.0
        assert planner.alive() and "Traceback" not in planner.output()
    finally:
        g.stop()
        probe.close()
