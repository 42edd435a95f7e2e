"""Continuous sensing through the node graph: field_sim reads along legs, the planner counts it.

Installed ``field_sim`` (``sample_interval: 1``: one reading per second of sim time on the legs),
``planner`` (``sensing: along_legs``) and a bounded ``mapper`` processes over DDS, lockstep,
reduced settings as in ``test_survey_graph.py``. The oracle is the headless runner
(:func:`~stipp_planner.simulation.simulated_survey.run_survey`) with the same configuration and
seeds: the graph must reproduce its 21 readings and its plans, and the mapper must have every
reading in its GP with nothing left pending.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, path_rows, start_node, write_params

from stipp_contract import ros_io
from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.simulation.simulated_survey import run_survey

pytestmark = pytest.mark.ros

T_MAX = 20.0
FIELD = dict(t_max=T_MAX, ad_resolution=64, ad_output_resolution=32, ad_substeps=5, ad_dt=1.0,
             field_seed=0, use_cache=False, grid_nx=10, grid_ny=10, grid_nt=5,
             exit_when_done=True, lockstep_timeout=60.0, planner_wait_timeout=60.0,
             scenario="advection_diffusion", ad_domain_size=500.0, noise_variance=0.01,
             sample_interval=1.0)
PLANNER = dict(t_max=T_MAX, grid_nx=8, grid_ny=8, grid_nt=6, max_iterations=20,
               max_wall_time=60.0, sensing="along_legs", sample_interval=1.0)


def test_graph_senses_along_legs_as_the_headless_survey(tmp_path: Path) -> None:
    seed, start, ns = 5, (250.0, 250.0), "legs_graph"
    probe = Probe("leg_sensing_graph_probe")
    samples = probe.record(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES, "samples")
    paths = probe.record(PathMsg, f"/{ns}/waypoints", ros_io.QOS_LATCHED, "paths")
    diag = probe.record(DiagnosticArray, "/diagnostics", 100)
    fp = write_params(tmp_path / "field_sim.yaml", "field_sim", seed=seed, start_x=start[0],
                      start_y=start[1], planner="IIG-ST", **FIELD)
    pp = write_params(tmp_path / "planner.yaml", "planner", seed=seed, use_sim_time=True,
                      **PLANNER)
    mp = write_params(tmp_path / "mapper.yaml", "mapper", use_sim_time=True, bounded=True)
    field_sim = start_node("stipp_field_sim", "field_sim", tmp_path, ns, fp)
    planner = mapper = None
    try:
        probe.wait(lambda: len(samples) >= 1, 60, "the reading at t = 0", (field_sim,))
        mapper = start_node("stipp_planner", "mapper", tmp_path, ns, mp)
        planner = start_node("stipp_planner", "planner", tmp_path, ns, pp)

        def done() -> bool:
            assert planner.alive(), planner.output()
            return not field_sim.alive()
        probe.wait(done, 120, "the survey to complete")
        assert field_sim.popen.returncode == 0, field_sim.output()
        assert "survey complete at t = 20 s: 21 samples" in field_sim.output()
        probe.wait(lambda: len(samples) >= 21, 10, "every reading")
        got = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp), m.value]
                        for m in samples])
        config = PlannerConfig(**{k: v for k, v in PLANNER.items()})
        field = make_world(WorldSpec.from_parameters(FIELD))
        headless = make_planner("IIG-ST", config, np.random.default_rng(0),
                                bounds=field.bounds, seed=seed)
        want = run_survey(headless, field, config, start=start,
                          rng=np.random.default_rng(seed), sensor_noise_variance=0.01)
        assert got.shape == (21, 4) and want.n_observations == 21
        np.testing.assert_array_equal(got[:, 2], np.arange(21.0))
        np.testing.assert_allclose(got[:, :3], want.samples_X, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got[:, 3], want.samples_y, rtol=1e-9, atol=1e-9)
        # The last plan (t_1 = 10 s) is the headless one, planned from 11 readings.
        probe.wait(lambda: any(ros_io.stamp_to_seconds(p.header.stamp) == 10.0
                               for p in paths), 10, "the plan of t_1")
        assert want.replans[1].n_samples == 11
        last = next(p for p in paths if ros_io.stamp_to_seconds(p.header.stamp) == 10.0)
        np.testing.assert_allclose(np.array(path_rows(last)), want.replans[1].waypoints,
                                   rtol=1e-9, atol=1e-9)

        def mapped() -> bool:
            c = diagnostics_values(diag, f"/{ns}/mapper: samples")
            return (c.get("accepted"), c.get("samples_in_gp"), c.get("pending")) == (
                "21", "21", "0")
        try:
            probe.wait(mapped, 60, "the bounded mapper to hold all 21 readings", (mapper,))
        except TimeoutError as exc:
            counts = diagnostics_values(diag, f"/{ns}/mapper: samples")
            raise AssertionError(f"{exc}; its newest counts: {counts}") from exc
    finally:
        field_sim.interrupt()
        for proc in (planner, mapper):
            if proc is not None:
                proc.interrupt()
        probe.close()
