"""The installed ``coverage`` node drives ``field_sim`` through a whole paper-budget survey.

Circle pattern with the paper's coverage budget (Booth & Carpin, Sec. "Experimental setting":
21 observations over 1,610 map units) in lockstep: the vehicle must sample exactly at the
pattern's waypoints (:func:`stipp_planner.planning.coverage.coverage_waypoints`, the oracle) and
drive exactly the budgeted length.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from node_harness import Probe, start_node, write_params

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.planning.coverage import coverage_waypoints

pytestmark = pytest.mark.ros

NS = "coverage_test"


def test_circle_survey_keeps_the_budget(tmp_path: Path) -> None:
    want = coverage_waypoints("circle", (0.0, 500.0, 0.0, 500.0), 21, 1610.0,
                              sampling_interval=5.0, max_step=100.0)
    fp = write_params(tmp_path / "field_sim.yaml", "field_sim", t_max=100.0, ad_resolution=64,
                      ad_output_resolution=32, use_cache=False, grid_nx=5, grid_ny=5, grid_nt=2,
                      start_x=float(want[0, 0]), start_y=float(want[0, 1]),
                      exit_when_done=True, lockstep_timeout=30.0, planner="circle")
    cp = write_params(tmp_path / "coverage.yaml", "coverage", pattern="circle",
                      use_sim_time=True)
    probe = Probe("coverage_test_probe")
    samples = probe.record(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
    status = probe.record(PlannerStatus, f"/{NS}/planner/status", ros_io.QOS_HISTORY)
    # field_sim first; coverage (which lets the survey run) once the test gets the samples.
    sim = start_node("stipp_field_sim", "field_sim", tmp_path, NS, fp)
    coverage = None
    try:
        probe.wait(lambda: len(samples) >= 1, 60, "the sample at t = 0", (sim,))
        coverage = start_node("stipp_planner", "coverage", tmp_path, NS, cp)
        probe.wait(lambda: not sim.alive(), 90, "the survey to complete", (coverage,))
        assert sim.popen.returncode == 0, sim.output()
        assert "survey complete at t = 100 s: 21 samples, path length 1610.0" in sim.output()
        # planner/status is latched with depth 1 (a late joiner gets the current status): the
        # probe, matched to the coverage node while it was already publishing, gets a
        # consecutive run of statuses ending with the last, t_9.
        probe.wait(lambda: len(samples) == 21 and bool(status)
                   and status[-1].replanning_index == 9, 60, "samples and the last status")
        got = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp)] for m in samples])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
        first = status[0].replanning_index
        assert [s.replanning_index for s in status] == list(range(first, 10))
        assert {s.planner for s in status} == {"circle"}
        assert "Traceback" not in coverage.output()
    finally:
        sim.interrupt()
        if coverage is not None:
            coverage.interrupt()
        probe.close()
