"""Lockstep surveys through installed ``field_sim`` + ``planner`` processes over DDS.

Reduced settings (t_max 20, a small field and grid, 20 tree iterations). The oracle is the
headless executor :func:`stipp_planner.simulation.simulated_survey.run_survey` on the same field,
sensor seed and planner seed (replanning ``k`` draws from ``np.random.default_rng([seed, k])``,
see :class:`~stipp_planner.planning.planners.TreePlanner`): the graph must reproduce its samples
and plans. Two graphs in two namespaces of one domain (``/clock`` remapped per graph) must not see
each other.
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, path_rows, start_node, write_params
from stipp_testing import Process

from stipp_contract import ros_io
from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_msgs.msg import FieldGrid, PlannerStatus, SurveyConfig
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyResult
from stipp_planner.simulation.simulated_survey import run_survey

pytestmark = pytest.mark.ros

T_MAX = 20.0
FIELD = dict(t_max=T_MAX, ad_resolution=64, ad_output_resolution=32, ad_substeps=5, ad_dt=1.0,
             field_seed=0, use_cache=False, grid_nx=10, grid_ny=10, grid_nt=5,
             exit_when_done=True, lockstep_timeout=60.0, planner_wait_timeout=60.0,
             scenario="advection_diffusion", ad_domain_size=500.0, noise_variance=0.01)
PLANNER = dict(t_max=T_MAX, grid_nx=8, grid_ny=8, grid_nt=6, max_iterations=20,
               max_wall_time=60.0, use_sim_time=True)


def headless(seed: int, start: tuple[float, float]) -> SurveyResult:
    field = make_world(WorldSpec.from_parameters(FIELD))
    keys = ("t_max", "grid_nx", "grid_ny", "grid_nt", "max_iterations", "max_wall_time")
    config = PlannerConfig(**{k: PLANNER[k] for k in keys})
    planner = make_planner("IIG-ST", config, np.random.default_rng(0), bounds=field.bounds,
                           seed=seed)
    return run_survey(planner, field, config, start=start, rng=np.random.default_rng(seed),
                      sensor_noise_variance=0.01)


class Graph:
    """field_sim + planner in one namespace, and what the test recorded of them."""

    def __init__(self, probe: Probe, tmp: Path, ns: str, seed: int,
                 start: tuple[float, float], remap_clock: bool, **field: Any) -> None:
        self.ns, self.seed, self.start = ns, seed, start
        remap = ["-r", f"/clock:=/{ns}/clock"] if remap_clock else []
        self.samples = probe.record(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES, f"{ns}s")
        self.arrivals: list[float] = []
        probe.node.create_subscription(SampleMsg, f"/{ns}/samples",
                                       lambda _: self.arrivals.append(time.monotonic()),
                                       ros_io.QOS_SAMPLES)
        self.paths = probe.record(PathMsg, f"/{ns}/waypoints", ros_io.QOS_LATCHED, f"{ns}w")
        self.truth = probe.record(FieldGrid, f"/{ns}/ground_truth", ros_io.QOS_HISTORY,
                                  f"{ns}g")
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", ros_io.QOS_HISTORY,
                                   f"{ns}p")
        self.config = probe.record(SurveyConfig, f"/{ns}/survey/config", ros_io.QOS_LATCHED,
                                   f"{ns}c")
        pp = write_params(tmp / f"{ns}_planner.yaml", "planner", seed=seed, **PLANNER)
        fp = write_params(tmp / f"{ns}_field_sim.yaml", "field_sim", seed=seed,
                          start_x=start[0], start_y=start[1], planner="IIG-ST",
                          **{**FIELD, **field})
        # field_sim first, the planner (which lets the fast survey run) only once the test gets
        # the samples: field_sim exits at the end and takes its durable history with it.
        self.field_sim = start_node("stipp_field_sim", "field_sim", tmp, ns, fp, remap)
        self.planner: Process | None = None
        self._planner_argv = (tmp, ns, pp, remap)

    def start_planner(self, probe: Probe) -> None:
        probe.wait(lambda: len(self.samples) >= 1, 60, f"{self.ns}: the sample at t = 0",
                   (self.field_sim,))
        tmp, ns, pp, remap = self._planner_argv
        self.planner = start_node("stipp_planner", "planner", tmp, ns, pp, remap)

    def stop(self) -> None:
        self.field_sim.interrupt()
        if self.planner is not None:
            self.planner.interrupt()


def run_graphs(probe: Probe, graphs: list[Graph], timeout: float = 90.0) -> None:
    """Wait until every field_sim exited; it must exit 0 after 'survey complete'."""
    for g in graphs:
        g.start_planner(probe)

    def done() -> bool:
        for g in graphs:
            assert g.planner.alive(), g.planner.output()
        return all(not g.field_sim.alive() for g in graphs)
    probe.wait(done, timeout, "the surveys to complete")
    for g in graphs:
        assert g.field_sim.popen.returncode == 0, g.field_sim.output()
        assert "survey complete at t = 20 s: 5 samples" in g.field_sim.output()
    # Late messages (the last samples) may still be on the wire.
    probe.wait(lambda: all(len(g.samples) >= 5 for g in graphs), 10, "every sample")


def received_plans(graph: Graph) -> list[int]:
    """The newest replanning index on ``planner/status`` (empty list: none yet).

    ``planner/status`` is latched with depth 1 (a late joiner gets the current status), so a
    probe that discovered the planner only after its first plan gets a consecutive run ending
    with the last one. The survey's t_max = 20 s with replanning every 10 s plans at t_0 and t_1.
    """
    got = [s.replanning_index for s in graph.status]
    if got:
        assert got == list(range(got[0], got[0] + len(got))), got
    return got[-1:]


def assert_planned_every_instant(graph: Graph) -> None:
    """The planner logged both plans, t_0 = 0 s and t_1 = 10 s, each once."""
    assert graph.planner is not None
    log = graph.planner.output()
    for k, t_k in ((0, 0), (1, 10)):
        assert log.count(f"t_{k} = {t_k} s: ") == 1, log


def sample_rows(graph: Graph) -> np.ndarray:
    return np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp), m.value]
                     for m in graph.samples])


def test_lockstep_survey_repeats_the_headless_runner(tmp_path: Path) -> None:
    seed, start = 7, (250.0, 250.0)
    probe = Probe("survey_graph_probe")
    graph = Graph(probe, tmp_path, "survey_lockstep", seed, start, remap_clock=False)
    try:
        run_graphs(probe, [graph])
        want = headless(seed, start)
        got = sample_rows(graph)
        assert got.shape == (5, 4) and want.n_observations == 5
        np.testing.assert_allclose(got[:, :3], want.samples_X, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got[:, 3], want.samples_y, rtol=1e-9, atol=1e-9)
        probe.wait(lambda: len(graph.paths) >= 1 and received_plans(graph) == [1], 10,
                   "the plans")
        assert_planned_every_instant(graph)
        # The latched waypoints are the last plan (t_1 = 10): the headless one.
        last = np.array(path_rows(graph.paths[-1]))
        assert ros_io.stamp_to_seconds(graph.paths[-1].header.stamp) == 10.0
        np.testing.assert_allclose(last, want.replans[1].waypoints, rtol=1e-9, atol=1e-9)
        for s in graph.status:
            r = want.replans[s.replanning_index]
            assert s.tree_size == r.report.tree_size and s.stop_reason == r.report.stop_reason
        # Ground truth: one snapshot per evaluation time, equal to the field's.
        probe.wait(lambda: len(graph.truth) == 5, 60, "5 ground-truth snapshots")
        field = make_world(WorldSpec.from_parameters(FIELD))
        for msg, te in zip(graph.truth, np.linspace(0.0, T_MAX, 5), strict=True):
            assert msg.field_time == te and list(msg.variance) == []
            mean, _, _ = ros_io.field_grid_arrays(msg)
            np.testing.assert_allclose(mean, field.snapshot(te, 10, 10), rtol=1e-6, atol=1e-6)
        # survey/config: field_sim's message names the survey; the planner latches its own
        # parameters on the same topic.
        probe.wait(lambda: any(c.scenario for c in graph.config)
                   and any(c.planner and not c.scenario for c in graph.config), 10,
                   "survey/config from field_sim and from the planner")
        config = next(c for c in graph.config if c.scenario)
        assert (config.scenario, config.planner, config.seed) == ("advection_diffusion",
                                                                 "IIG-ST", seed)
        recorded = yaml.safe_load(config.parameters_yaml)["field_sim"]["ros__parameters"]
        assert recorded["t_max"] == T_MAX and recorded["start_x"] == start[0]
        own = next(c for c in graph.config if not c.scenario)
        assert (own.planner, own.seed) == ("IIG-ST", seed)
        planner_params = yaml.safe_load(own.parameters_yaml)["planner"]["ros__parameters"]
        assert planner_params["max_iterations"] == PLANNER["max_iterations"]
        assert planner_params["seed"] == seed
    finally:
        graph.stop()
        probe.close()


def test_two_namespaces_do_not_cross_talk(tmp_path: Path) -> None:
    probe = Probe("namespace_probe")
    diag = probe.record(DiagnosticArray, "/diagnostics", 100)
    graphs = [Graph(probe, tmp_path, "robot_a", 1, (100.0, 100.0), remap_clock=True),
              Graph(probe, tmp_path, "robot_b", 2, (400.0, 400.0), remap_clock=True)]
    try:
        run_graphs(probe, graphs)
        for g in graphs:
            rows = sample_rows(g)
            assert rows.shape == (5, 4), f"{g.ns} received {rows.shape[0]} samples"
            assert tuple(rows[0, :2]) == g.start
            np.testing.assert_array_equal(rows[:, 2], [0.0, 5.0, 10.0, 15.0, 20.0])
            # Each planner planned from its own vehicle, on its own five samples.
            probe.wait(lambda g=g: received_plans(g) == [1], 10, f"{g.ns}: the last status")
            assert_planned_every_instant(g)
            for s in g.status:
                assert f"from {(1, 3)[s.replanning_index]} samples" in s.message, s.message

            def counted(g: Graph = g) -> bool:
                return diagnostics_values(diag, f"/{g.ns}/planner: samples").get(
                    "accepted") == "5"
            probe.wait(counted, 10, f"{g.ns} planner diagnostics")
        a, b = (sample_rows(g) for g in graphs)
        assert np.all(np.hypot(a[:, 0] - 100.0, a[:, 1] - 100.0) <= 20.0 * a[:, 2] + 1e-9)
        assert np.all(np.hypot(b[:, 0] - 400.0, b[:, 1] - 400.0) <= 20.0 * b[:, 2] + 1e-9)
    finally:
        for g in graphs:
            g.stop()
        probe.close()


def test_realtime_mode_paces_the_clock(tmp_path: Path) -> None:
    probe = Probe("realtime_probe")
    graph = Graph(probe, tmp_path, "survey_realtime", 4, (250.0, 250.0), remap_clock=False,
                  clock_mode="realtime", realtime_factor=2.0)
    try:
        run_graphs(probe, [graph])
        rows = sample_rows(graph)
        np.testing.assert_array_equal(rows[:, 2], [0.0, 5.0, 10.0, 15.0, 20.0])
        # 20 s of sim time at 2x: about 10 s of wall time between the first and last sample.
        # (At 10x a loaded machine plans slower than the 0.5 s wall before the first waypoint.)
        span = graph.arrivals[-1] - graph.arrivals[0]
        assert 7.5 < span < 30.0, span
        # In realtime mode a plan that arrives after its start time (a loaded machine) is
        # rejected as stale, by design; any other rejection is a bug.
        reasons = re.findall(r"rejected waypoints \((\w+)\)", graph.field_sim.output())
        assert set(reasons) <= {"stale"}, reasons
        probe.wait(lambda: len(graph.paths) >= 1, 60, "a plan")
        # The vehicle followed the plans: it left the start.
        assert np.hypot(rows[-1, 0] - 250.0, rows[-1, 1] - 250.0) > 1.0
    finally:
        graph.stop()
        probe.close()
