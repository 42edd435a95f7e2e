"""A fleet through the node graph: field_sim with two vehicles, one planner each, one mapper.

Reduced settings as ``test_survey_graph.py`` (a small field and grid, 20 tree iterations). The
oracle is the headless fleet survey (:func:`stipp_planner.simulation.fleet_survey.run_fleet`,
``survey --robots 2``) on the same field with the same seeds: in lockstep, with sequential
coordination over ``fleet/plan`` (and with independent planners, the baseline), the graph must
reproduce its samples and plans vehicle by vehicle. Then a vehicle whose planner is killed: the
other one goes on after the per-turn timeout, field_sim after its lockstep timeout, and the survey
completes.
"""

from __future__ import annotations

import colorsys
import re
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, path_rows, start_node, write_params
from stipp_testing import Process
from visualization_msgs.msg import MarkerArray

from stipp_contract import ros_io
from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_msgs.msg import PlannerStatus, SampleArray
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.bag import BagReader, load_survey
from stipp_planner.nodes.fleet_layout import (
    fleet_mapper_parameters,
    fleet_planner_parameters,
    robot_namespaces,
)
from stipp_planner.nodes.plan_markers import vehicle_hue
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.simulation.fleet import FleetResult
from stipp_planner.simulation.fleet_survey import run_fleet

pytestmark = pytest.mark.ros

FIELD = dict(ad_resolution=64, ad_output_resolution=32, ad_substeps=5, ad_dt=1.0,
             field_seed=0, use_cache=False, grid_nx=10, grid_ny=10, grid_nt=5,
             exit_when_done=True, lockstep_timeout=60.0, planner_wait_timeout=60.0,
             scenario="advection_diffusion", ad_domain_size=500.0, noise_variance=0.01,
             robots=2)
PLANNER = dict(grid_nx=8, grid_ny=8, grid_nt=6, max_iterations=20, max_wall_time=60.0,
               use_sim_time=True, fleet_turn_timeout=60.0)


def headless(seed: int, t_max: float, coordination: str = "sequential") -> FleetResult:
    field = make_world(WorldSpec.from_parameters({**FIELD, "t_max": t_max}))
    keys = ("grid_nx", "grid_ny", "grid_nt", "max_iterations", "max_wall_time")
    config = PlannerConfig(t_max=t_max, **{k: PLANNER[k] for k in keys})
    result, _ = run_fleet("IIG-ST", config, seed, 2, field_=field, coordination=coordination)
    return result


def qos_arguments(values: dict[str, Any]) -> list[str]:
    return [a for k, v in values.items() if k.startswith("qos_overrides.")
            for a in ("-p", f"{k}:={v}")]


class Fleet:
    """field_sim (2 vehicles) and a mapper in ``outer``, a planner per vehicle namespace."""

    def __init__(self, probe: Probe, tmp: Path, outer: str, seed: int, t_max: float,
                 mapper: bool = False, field: dict[str, Any] | None = None,
                 coordination: str = "sequential", **planner: Any) -> None:
        self.outer, self.tmp, self.seed, self.coordination = outer, tmp, seed, coordination
        self.names = robot_namespaces(outer, 2)
        self.samples = [probe.record(SampleMsg, f"{ns}/samples", ros_io.QOS_SAMPLES, f"{ns}s")
                        for ns in self.names]
        self.paths = [probe.record(PathMsg, f"{ns}/waypoints", ros_io.QOS_LATCHED, f"{ns}w")
                      for ns in self.names]
        self.plans = [probe.record(PathMsg, f"{ns}/fleet/plan", ros_io.QOS_LATCHED, f"{ns}f")
                      for ns in self.names]
        self.status = [probe.record(PlannerStatus, f"{ns}/planner/status", ros_io.QOS_HISTORY,
                                    f"{ns}p") for ns in self.names]
        self.trees = [probe.record(MarkerArray, f"{ns}/planner/tree", ros_io.QOS_LATCHED,
                                   f"{ns}tree") for ns in self.names]
        self.training = probe.record(SampleArray, f"/{outer}/training_set", ros_io.QOS_LATCHED,
                                     f"{outer}t")
        fp = write_params(tmp / f"{outer}_field_sim.yaml", "field_sim", seed=seed, t_max=t_max,
                          planner="IIG-ST", **{**FIELD, **(field or {})})
        self.field_sim = start_node("stipp_field_sim", "field_sim", tmp, outer, fp)
        self.mapper: Process | None = None
        self.recorder: Process | None = None
        if mapper:
            rp = write_params(tmp / f"{outer}_recorder.yaml", "recorder", use_sim_time=True,
                              bag_dir=str(tmp / "bags"), bag_name="fleet",
                              fleet=" ".join(self.names))
            self.recorder = start_node("stipp_planner", "recorder", tmp, outer, rp)
            values = fleet_mapper_parameters(outer, 2)
            mp = write_params(tmp / f"{outer}_mapper.yaml", "mapper", use_sim_time=True,
                              fleet=values["fleet"], grid_nx=10, grid_ny=10)
            self.mapper = start_node("stipp_planner", "mapper", tmp, outer, mp,
                                     qos_arguments(values))
        self.planners: list[Process | None] = [None, None]
        self._planner = {"t_max": t_max, **PLANNER, **planner}

    def start_planners(self, probe: Probe, which: tuple[int, ...] = (0, 1)) -> None:
        # Only once the test has every t = 0 sample: field_sim exits at the end and takes its
        # durable history with it.
        probe.wait(lambda: all(len(s) >= 1 for s in self.samples), 60,
                   "both samples at t = 0", (self.field_sim,))
        (self.tmp / self.outer).mkdir(exist_ok=True)  # the planners' logs: <outer>/robot_i_...
        for i in which:
            ns = self.names[i]
            values = fleet_planner_parameters(self.outer, 2, i, self.seed, self.coordination)
            pp = write_params(self.tmp / f"{ns.strip('/').replace('/', '_')}_planner.yaml",
                              "planner", fleet=values["fleet"], seed=values["seed"],
                              fleet_coordination=self.coordination, **self._planner)
            self.planners[i] = start_node("stipp_planner", "planner", self.tmp, ns.strip("/"),
                                          pp, qos_arguments(values))

    def stop(self) -> None:
        for p in (self.field_sim, self.mapper, self.recorder, *self.planners):
            if p is not None:
                p.interrupt()


def rows(msgs: list[Any]) -> np.ndarray:
    return np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp), m.value]
                     for m in msgs]).reshape(-1, 4)


def planned_instants(log: str) -> list[int]:
    return [int(k) for k in re.findall(r"t_(\d+) = [\d.]+ s: \d+ waypoints", log)]


@pytest.mark.parametrize("coordination", ["sequential", "independent"])
def test_two_vehicle_lockstep_graph_repeats_the_headless_fleet(tmp_path: Path,
                                                               coordination: str) -> None:
    # Seed 1: coordination changes vehicle 1's samples (checked below), so the equality also
    # checks which plans were pending.
    seed, t_max = 1, 20.0
    probe = Probe("fleet_graph_probe")
    fleet = Fleet(probe, tmp_path, "fleet_eq", seed, t_max, mapper=coordination == "sequential",
                  coordination=coordination)
    try:
        fleet.start_planners(probe)

        def done() -> bool:
            for p in fleet.planners:
                assert p is not None and p.alive(), p.output() if p else ""
            return not fleet.field_sim.alive()
        probe.wait(done, 180, "the fleet survey to complete")
        assert fleet.field_sim.popen.returncode == 0, fleet.field_sim.output()
        assert "survey complete at t = 20 s: 10 samples" in fleet.field_sim.output()
        probe.wait(lambda: all(len(s) >= 5 for s in fleet.samples), 10, "every sample")
        want = headless(seed, t_max, coordination)
        other = headless(seed, t_max, {"sequential": "independent",
                                       "independent": "sequential"}[coordination])
        assert not np.allclose(want.vehicles[1].samples_X, other.vehicles[1].samples_X)
        for i, v in enumerate(want.vehicles):
            got = rows(fleet.samples[i])
            assert got.shape == (5, 4), (i, got)
            np.testing.assert_allclose(got[:, :3], v.samples_X, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(got[:, 3], v.samples_y, rtol=1e-9, atol=1e-9)
        # Distinct starts, by the headless rule; no turn timed out anywhere.
        assert np.hypot(*(rows(fleet.samples[0])[0, :2] - rows(fleet.samples[1])[0, :2])) > 100
        for p in fleet.planners:
            assert p is not None
            log = p.output()
            assert planned_instants(log) == [0, 1], log
            assert "skipping its turn" not in log, log
            assert "rejected sample" not in log, log
        assert "no plan stamped" not in fleet.field_sim.output()
        # Each vehicle's last plan (t_1), on waypoints and on fleet/plan, is the headless one.
        for i, v in enumerate(want.vehicles):
            probe.wait(lambda i=i: len(fleet.paths[i]) >= 1 and len(fleet.plans[i]) >= 1
                       and ros_io.stamp_to_seconds(fleet.plans[i][-1].header.stamp) == 10.0,
                       20, f"vehicle {i}'s last plans")
            np.testing.assert_allclose(np.array(path_rows(fleet.paths[i][-1])),
                                       v.replans[1].waypoints, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(np.array(path_rows(fleet.plans[i][-1])),
                                       v.replans[1].waypoints, rtol=1e-9, atol=1e-9)
        # Coordination happened: vehicle 1 planned both instants with vehicle 0's plan pending,
        # vehicle 0 its second one with vehicle 1's plan of t_0.
        log0, log1 = (p.output() for p in fleet.planners)  # type: ignore[union-attr]
        pending = [] if coordination == "independent" else [["1"], ["0", "1"]]
        assert re.findall(r"t_(\d) = [\d.]+ s: .*pending points", log0) == \
            (pending[0] if pending else []), log0
        assert re.findall(r"t_(\d) = [\d.]+ s: .*pending points", log1) == \
            (pending[1] if pending else []), log1
        # planner/tree: each vehicle's markers in its own hue, darkest at the root (t_k).
        for i in range(2):
            probe.wait(lambda i=i: bool(fleet.trees[i]), 20, f"vehicle {i}'s planner/tree")
            root = fleet.trees[i][-1].markers[1].colors[0]
            hue, _, value = colorsys.rgb_to_hsv(root.r, root.g, root.b)
            assert hue == pytest.approx(vehicle_hue(i, 2), abs=1e-3)
            assert value == pytest.approx(0.45, abs=1e-3)
        if coordination == "independent":
            assert "waiting for the plans" not in log1, log1
            return  # the mapper and recorder run in the sequential case only
        # One map for the fleet: the mapper's training set holds both vehicles' samples.
        probe.wait(lambda: bool(fleet.training) and len(fleet.training[-1].samples) == 10, 30,
                   "the mapper's training set of 10 samples", (fleet.mapper,))
        ids = {s.sensor_id for s in fleet.training[-1].samples}
        assert ids == {"field_sim/robot_0", "field_sim/robot_1"}, ids
        # The recorder has every vehicle's streams; the bag reads back as one survey.
        recorder = fleet.recorder
        assert recorder is not None
        wanted = [f"first message on {ns}/{t}" for ns in fleet.names
                  for t in ("samples", "vehicle/pose", "waypoints", "planner/status")]
        probe.wait(lambda: all(w in recorder.output() for w in wanted), 30,
                   "the recorder's first message of every vehicle stream", (recorder,))
        assert recorder.interrupt() == 0, recorder.output()
        rec = load_survey(BagReader(tmp_path / "bags" / "fleet"))
        assert "a fleet of 2 vehicles (/fleet_eq/robot_0/, /fleet_eq/robot_1/): their " \
            "samples merged into one map" in rec.notes
        pooled = np.vstack([np.column_stack([v.samples_X, v.samples_y]) for v in want.vehicles])
        np.testing.assert_allclose(np.sort(rec.samples, axis=0), np.sort(pooled, axis=0),
                                   rtol=1e-9, atol=1e-9)
        assert rec.truth is not None
    finally:
        fleet.stop()
        probe.close()


def test_a_vehicle_whose_planner_dies_leaves_the_other_surveying(tmp_path: Path) -> None:
    seed, t_max = 5, 40.0
    probe = Probe("fleet_dead_probe")
    diag = probe.record(DiagnosticArray, "/diagnostics", 100)
    # field_sim gives up on the dead vehicle's plan after lockstep_timeout, then no longer
    # waits for it; vehicle 1's planner skips its turn after fleet_turn_timeout.
    fleet = Fleet(probe, tmp_path, "fleet_dead", seed, t_max, field={"lockstep_timeout": 25.0},
                  fleet_turn_timeout=8.0)
    try:
        # Vehicle 0's planner plans t_0 (it waits for no one) and is killed (SIGKILL: no goodbye
        # on DDS); field_sim follows that plan. Vehicle 1's planner starts after, so it never
        # gets vehicle 0's plan (latched data dies with its writer): a deterministic story.
        fleet.start_planners(probe, (0,))
        p0 = fleet.planners[0]
        assert p0 is not None
        probe.wait(lambda: len(fleet.plans[0]) >= 1 and len(fleet.paths[0]) >= 1, 120,
                   "vehicle 0's first plan", (p0,))
        p0.popen.send_signal(signal.SIGKILL)
        p0.popen.wait(10)
        fleet.start_planners(probe, (1,))
        p1 = fleet.planners[1]
        assert p1 is not None

        def done() -> bool:
            assert p1.alive(), p1.output()
            return not fleet.field_sim.alive()
        probe.wait(done, 240, "the survey to complete without vehicle 0's planner")
        out = fleet.field_sim.output()
        assert fleet.field_sim.popen.returncode == 0, out
        # Both vehicles sampled to t_max: vehicle 0 kept its last plan, then held position.
        assert "survey complete at t = 40 s: 18 samples" in out, out
        # field_sim waited for vehicle 0's plan of t_1 once, then no longer.
        assert re.findall(r"robot_0: no plan stamped t_(\d)", out) == ["1"], out
        assert "robot_1: no plan stamped" not in out, out
        log1 = p1.output()
        # Vehicle 1 planned every instant; it waited one turn for the dead planner, then not.
        assert planned_instants(log1) == [0, 1, 2, 3], log1
        skips = re.findall(r"no plan of t_(\d+) from /fleet_dead/robot_0 within", log1)
        assert skips == ["0"], log1
        probe.wait(lambda: len(fleet.samples[1]) >= 9, 60, "vehicle 1's samples")
        assert rows(fleet.samples[1])[-1, 2] == 40.0

        def counted() -> bool:
            v = diagnostics_values(diag, "/fleet_dead/robot_1/planner: samples")
            return v.get("fleet_turns_skipped") == "1" and v.get("fleet_silent") == "1"
        probe.wait(counted, 20, "vehicle 1's planner counting the skipped turn", (p1,))
    finally:
        fleet.stop()
        probe.close()
