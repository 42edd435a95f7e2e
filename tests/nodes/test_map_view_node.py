"""The installed ``mapper``'s map_view/* topics against the core GP's posterior.

The oracle is :class:`stipp_planner.gp.posterior.SpatioTemporalGP` on the samples the test sent:
each view must hold its posterior at the view's own stamp (values, OccupancyGrid scale over the
recorded range, geometry, frame), and the range must be in ``survey/config``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from stipp_testing import Process

from stipp_contract import ros_io
from stipp_msgs.msg import FieldGrid, SurveyConfig
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes import map_view as mv

pytestmark = pytest.mark.ros

NS = "map_view_test"
BOUNDS = (0.0, 100.0, 0.0, 100.0)
NX, NY = 10, 8  # cells 10 x 12.5: the OccupancyGrids are resampled to 10 rows of 10
HYPER = GPHyperparameters(spatial_lengthscale=20.0, temporal_lengthscale=10.0,
                          outputscale=1.0, noise_variance=0.01)
SAMPLES = [(10.0 + 8 * i, 20.0 + 5 * i, 5.0 * i, math.sin(i / 2.0), 0.01 + 0.001 * i)
           for i in range(10)]
MEAN_RANGE, STD_RANGE = [-1.0, 1.0], [0.0, 0.5]


class Views:
    def __init__(self, probe: Probe, proc: Process, t0: float) -> None:
        self.probe, self.proc, self.t0 = probe, proc, t0
        self.pub = probe.node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
        self.got = {topic: probe.record(cls, f"/{NS}/{topic}", qos)
                    for topic, (cls, _, qos) in mv.VIEW_STREAMS.items()}
        self.posterior = probe.record(FieldGrid, f"/{NS}/posterior", ros_io.QOS_LATCHED)
        self.config = probe.record(SurveyConfig, f"/{NS}/survey/config", ros_io.QOS_LATCHED)
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 10)


@pytest.fixture(scope="module")
def views(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Views]:
    tmp = tmp_path_factory.mktemp("map_view_node")
    probe = Probe("map_view_test_probe")
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 100.0
    params = write_params(
        tmp / "mapper.yaml", "mapper", bounds=list(BOUNDS), mission_start=t0, grid_nx=NX,
        grid_ny=NY, posterior_period=0.2, map_view_period=0.2, spatial_lengthscale=20.0,
        temporal_lengthscale=10.0, stamp_tolerance=2.0, map_view_mean_range=MEAN_RANGE,
        map_view_std_range=STD_RANGE)
    proc = start_node("stipp_planner", "mapper", tmp, NS, params)
    try:
        v = Views(probe, proc, t0)
        probe.wait(lambda: v.pub.get_subscription_count() > 0, 60, "the mapper", (proc,))
        for x, y, t, value, noise in SAMPLES:
            msg = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id="test")
            msg.header.stamp = ros_io.seconds_to_stamp(t0 + t)
            msg.header.frame_id = "map"
            v.pub.publish(msg)
        probe.wait(lambda: any(c.width == len(SAMPLES) for c in v.got[mv.TOPIC_SAMPLES]), 60,
                   "a samples cloud of every sample", (proc,))
        yield v
    finally:
        proc.interrupt()
        probe.close()


def oracle_at(t: float) -> tuple[np.ndarray, np.ndarray]:
    gp = SpatioTemporalGP(HYPER)
    rows = np.array(SAMPLES)
    gp.add_observations(rows[:, :3], rows[:, 3], rows[:, 4])
    mean, var = gp.predict_grid(QueryGrid.regular(BOUNDS, (t, t), nx=NX, ny=NY, nt=1))
    return mean[0], var[0]


def stamp(msg: object) -> float:
    return ros_io.stamp_to_seconds(msg.header.stamp)


def test_views_hold_the_posterior_at_their_stamp(views: Views) -> None:
    cloud = next(c for c in reversed(views.got[mv.TOPIC_SAMPLES]) if c.width == len(SAMPLES))
    s = stamp(cloud)
    views.probe.wait(lambda: all(any(stamp(m) == s for m in views.got[t])
                                 for t in (mv.TOPIC_MEAN, mv.TOPIC_STD, mv.TOPIC_MEAN_IMAGE,
                                           mv.TOPIC_STD_IMAGE)), 60, "every view of one stamp")
    at = {t: next(m for m in views.got[t] if stamp(m) == s)
          for t in (mv.TOPIC_MEAN, mv.TOPIC_STD, mv.TOPIC_MEAN_IMAGE, mv.TOPIC_STD_IMAGE)}
    # The posterior of that instant has the same stamp and the same values.
    views.probe.wait(lambda: any(stamp(p) == s for p in views.posterior), 60, "its posterior")
    posterior = next(p for p in views.posterior if stamp(p) == s)
    t = s - views.t0
    assert posterior.field_time == pytest.approx(t, abs=1e-6)
    want_mean, want_var = oracle_at(t)
    want_std = np.sqrt(want_var)
    for msg in (cloud, *at.values()):
        assert msg.header.frame_id == "map"

    images = {}
    for topic, want in ((mv.TOPIC_MEAN_IMAGE, want_mean), (mv.TOPIC_STD_IMAGE, want_std)):
        img = at[topic]
        assert (img.height, img.width, img.encoding, img.step) == (NY, NX, "32FC1", 4 * NX)
        images[topic] = np.frombuffer(bytes(img.data), dtype="<f4").reshape(NY, NX)
        np.testing.assert_allclose(images[topic], want, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(images[mv.TOPIC_MEAN_IMAGE],
                                  np.asarray(posterior.mean, dtype=np.float32).reshape(NY, NX))

    for topic, want, (lo, hi) in ((mv.TOPIC_MEAN, want_mean, MEAN_RANGE),
                                  (mv.TOPIC_STD, want_std, STD_RANGE)):
        grid = at[topic]
        assert (grid.info.width, grid.info.height, grid.info.resolution) == (10, 10, 10.0)
        assert (grid.info.origin.position.x, grid.info.origin.position.y) == (0.0, 0.0)
        data = np.asarray(grid.data, dtype=np.int8).reshape(10, 10).astype(float)
        # Row j (centre 5 + 10 j) shows the posterior's row floor((5 + 10 j) / 12.5).
        rows = np.floor((5.0 + 10.0 * np.arange(10)) / 12.5).astype(int)
        expected = np.clip(100.0 * (want[rows] - lo) / (hi - lo), 0, 100)
        assert np.max(np.abs(data - expected)) <= 0.5 + 1e-6
        assert data.min() >= 0 and data.max() <= 100

    pts = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 4)
    assert [f.name for f in cloud.fields] == list(mv.CLOUD_FIELDS)
    np.testing.assert_allclose(pts, np.array(SAMPLES)[:, :4], rtol=1e-6, atol=1e-5)


def test_mean_variance_is_the_grids_mean_variance(views: Views) -> None:
    views.probe.wait(lambda: bool(views.got[mv.TOPIC_MEAN_VARIANCE]), 60, "mean_variance")
    cloud = next(c for c in reversed(views.got[mv.TOPIC_SAMPLES]) if c.width == len(SAMPLES))
    _, var = oracle_at(stamp(cloud) - views.t0)
    values = [m.data for m in views.got[mv.TOPIC_MEAN_VARIANCE]]
    # Published with each cloud, in order: the one of this cloud is at its index.
    index = views.got[mv.TOPIC_SAMPLES].index(cloud)
    assert values[index] == pytest.approx(float(var.mean()), rel=1e-6)
    assert all(0.0 < v <= HYPER.outputscale for v in values)


def test_ranges_are_recorded_in_survey_config(views: Views) -> None:
    views.probe.wait(lambda: bool(views.config), 60, "survey/config")
    params = yaml.safe_load(views.config[-1].parameters_yaml)["mapper"]["ros__parameters"]
    assert params["map_view_mean_range"] == MEAN_RANGE
    assert params["map_view_std_range"] == STD_RANGE
    assert params["map_view"] is True


def test_bad_range_is_refused(views: Views) -> None:
    result = views.probe.set_parameter(f"/{NS}/mapper", "map_view_mean_range", [1.0, 0.0])
    assert not result.successful
    assert "map_view_mean_range must be [low, high]" in result.reason


def test_a_grid_over_the_size_limit_is_skipped_and_counted(views: Views) -> None:
    assert views.probe.set_parameter(f"/{NS}/mapper", "map_view_max_cells", NX * NY - 1
                                     ).successful
    try:
        def skipped() -> bool:
            return int(diagnostics_values(views.diag, f"/{NS}/mapper: samples")
                       .get("map_view_skipped", "0")) > 0
        views.probe.wait(skipped, 60, "map_view_skipped > 0 on /diagnostics", (views.proc,))
        # The cloud and the curve are still published, the grids are not.
        n_grids, n_clouds = (len(views.got[t]) for t in (mv.TOPIC_MEAN, mv.TOPIC_SAMPLES))
        views.probe.wait(lambda: len(views.got[mv.TOPIC_SAMPLES]) > n_clouds + 1, 60,
                         "two more clouds", (views.proc,))
        assert len(views.got[mv.TOPIC_MEAN]) <= n_grids + 1  # one may have been in flight
        assert "grids not published" in views.proc.output()
    finally:
        views.probe.set_parameter(f"/{NS}/mapper", "map_view_max_cells", 250_000)


def test_map_view_false_stops_the_views(views: Views) -> None:
    assert views.probe.set_parameter(f"/{NS}/mapper", "map_view", False).successful
    try:
        n_posteriors = len(views.posterior)
        views.probe.wait(lambda: len(views.posterior) > n_posteriors + 5, 60,
                         "five more posteriors", (views.proc,))
        n_clouds = len(views.got[mv.TOPIC_SAMPLES])
        views.probe.wait(lambda: len(views.posterior) > n_posteriors + 10, 60,
                         "five more posteriors", (views.proc,))
        assert len(views.got[mv.TOPIC_SAMPLES]) == n_clouds  # none while off
    finally:
        views.probe.set_parameter(f"/{NS}/mapper", "map_view", True)
