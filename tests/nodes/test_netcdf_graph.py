"""The node graph on a user's own raster: ``field_sim scenario:=netcdf`` + ``planner``.

``survey --netcdf`` on the real OC-CCI chlorophyll file around Oahu (``data/``) derives the
settings (length scales fitted to the file; the mission shortened to four sampling intervals of 31
days, two replannings, to keep the graph run short) and writes the params file of every node
(``--write-params``); the installed ``field_sim`` and ``planner`` then run the survey in lockstep
over DDS from that file alone. The oracle is the headless survey of the same command: the graph
must repeat its samples, and its final map must beat the all-prior map.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from node_harness import Probe, start_node, write_params
from stipp_testing import data_file, installed_executable

from stipp_contract import ros_io
from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.planning.config import planner_config_from_mapping
from stipp_planner.simulation.raster_survey import map_metrics

pytestmark = pytest.mark.ros


def test_the_graph_surveys_a_users_raster_from_the_written_params(tmp_path: Path) -> None:
    data = data_file("oc-cci-chlor_a-oahu-monthly.nc")
    cfg = tmp_path / "planner.yaml"
    cfg.write_text(yaml.safe_dump({"max_iterations": 20, "max_wall_time": 60.0, "grid_nx": 10,
                                   "grid_ny": 10, "grid_nt": 6}))
    params, headless = tmp_path / "oahu.yaml", tmp_path / "headless.json"
    proc = subprocess.run(
        [str(installed_executable("stipp_planner", "survey")), "--netcdf", str(data),
         "--variable", "chlor_a", "--t-max", "124", "--sampling-interval", "31", "--config",
         str(cfg), "--seed", "3", "--write-params", str(params), "--json", str(headless),
         "--quiet"], capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    want = json.loads(headless.read_text())
    assert want["n_samples"] == 5 and want["stop"] == "t_max"

    overrides = tmp_path / "test.yaml"
    write_params(overrides, "field_sim", exit_when_done=True, lockstep_timeout=60.0,
                 planner_wait_timeout=60.0)
    planner_overrides = write_params(tmp_path / "test_planner.yaml", "planner",
                                     use_sim_time=True)
    probe = Probe("netcdf_graph_probe")
    samples = probe.record(SampleMsg, "/oahu/samples", ros_io.QOS_SAMPLES, "s")
    field_sim = start_node("stipp_field_sim", "field_sim", tmp_path, "oahu", params,
                           ["--params-file", str(overrides)])
    planner = None
    try:
        probe.wait(lambda: len(samples) >= 1, 90, "the sample at t = 0", (field_sim,))
        planner = start_node("stipp_planner", "planner", tmp_path, "oahu", params,
                             ["--params-file", str(planner_overrides)])

        def done() -> bool:
            assert planner.alive(), planner.output()
            return not field_sim.alive()
        probe.wait(done, 180, "the survey to complete")
        assert field_sim.popen.returncode == 0, field_sim.output()
        assert "survey complete at t = 124 s: 5 samples" in field_sim.output()
        probe.wait(lambda: len(samples) >= 5, 60, "every sample")
    finally:
        field_sim.interrupt()
        if planner is not None:
            planner.interrupt()
        probe.close()

    got = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp), m.value]
                    for m in samples])
    np.testing.assert_allclose(got[:, :3], np.asarray(want["samples"]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got[:, 3], np.asarray(want["values"]), rtol=1e-9, atol=1e-9)
    # The graph's own samples give a final map better than the all-prior map.
    fs = yaml.safe_load(params.read_text())["/**/field_sim"]["ros__parameters"]
    field = make_world(WorldSpec.from_parameters(fs))
    config = planner_config_from_mapping(
        {k: v for k, v in want["settings"].items() if k != "start"})
    result = SimpleNamespace(samples_X=got[:, :3], samples_y=got[:, 3],
                             noise_variance=fs["noise_variance"])
    m = map_metrics(result, field, config)
    assert m["rmse_all"] < m["prior_rmse_all"] and m["rmse_t_max"] < m["prior_rmse_t_max"]
    assert m["rmse_all"] == pytest.approx(want["rmse_all"], rel=1e-9)
