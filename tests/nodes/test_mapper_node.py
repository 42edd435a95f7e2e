"""The installed ``mapper``: posterior against the core GP, bad samples, malformed queries, params.

The oracle is :class:`stipp_planner.gp.posterior.SpatioTemporalGP` run in the test on the
samples the mapper accepted: the ``query_posterior`` answers and the ``posterior`` grid must
equal it, and must not move at all when bad samples arrive (each is counted by reason on
``/diagnostics`` and logged, rate-limited).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from stipp_testing import Process

from stipp_contract import ros_io
from stipp_msgs.msg import FieldGrid, SampleArray
from stipp_msgs.msg import GPHyperparameters as HyperMsg
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.srv import QueryPosterior
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP

pytestmark = pytest.mark.ros

NS = "mapper_test"
FQN = f"/{NS}/mapper"
BOUNDS = (0.0, 100.0, 0.0, 100.0)
HYPER = GPHyperparameters(spatial_lengthscale=20.0, temporal_lengthscale=10.0,
                          outputscale=1.0, noise_variance=0.01)
GOOD = [(10.0 + 8 * i, 20.0 + 5 * i, 5.0 * i, math.sin(i / 2.0), 0.01 + 0.001 * i)
        for i in range(10)]
QUERY = np.array([[15.0, 30.0, 12.0], [50.0, 50.0, 40.0], [90.0, 80.0, 45.0], [0.0, 0.0, 0.0]])


class Mapper:
    def __init__(self, probe: Probe, proc: Process, t0: float) -> None:
        self.probe, self.proc, self.t0 = probe, proc, t0
        self.pub = probe.node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 10)
        self.posterior = probe.record(FieldGrid, f"/{NS}/posterior", ros_io.QOS_LATCHED)
        self.training = probe.record(SampleArray, f"/{NS}/training_set", ros_io.QOS_LATCHED)
        self.client = probe.node.create_client(QueryPosterior, f"/{NS}/query_posterior")

    def send(self, x: float, y: float, stamp: float, value: float, noise: float,
             frame: str = "map") -> None:
        msg = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id="test")
        msg.header.stamp = ros_io.seconds_to_stamp(stamp)
        msg.header.frame_id = frame
        self.pub.publish(msg)

    def counts(self) -> dict[str, str]:
        return diagnostics_values(self.diag, f"{FQN}: samples")

    def wait_counts(self, expected: dict[str, int]) -> None:
        def match() -> bool:
            c = self.counts()
            return all(c.get(k) == str(v) for k, v in expected.items())
        self.probe.wait(match, 20, f"diagnostics {expected}", (self.proc,))

    def query(self, points: np.ndarray) -> QueryPosterior.Response:
        request = QueryPosterior.Request(x=points[:, 0].tolist(), y=points[:, 1].tolist(),
                                         t=points[:, 2].tolist())
        return self.probe.call(self.client, request)


@pytest.fixture(scope="module")
def mapper(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Mapper]:
    tmp = tmp_path_factory.mktemp("mapper_node")
    probe = Probe("mapper_test_probe")
    # The mission started 100 s ago (an integral ROS time keeps stamps exact).
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 100.0
    params = write_params(
        tmp / "mapper.yaml", "mapper", bounds=list(BOUNDS), mission_start=t0, grid_nx=10,
        grid_ny=8, posterior_period=0.2, training_set_period=0.2, spatial_lengthscale=20.0,
        temporal_lengthscale=10.0, stamp_tolerance=2.0,
    )
    proc = start_node("stipp_planner", "mapper", tmp, NS, params)
    try:
        m = Mapper(probe, proc, t0)
        probe.wait(lambda: m.pub.get_subscription_count() > 0, 30, "the mapper", (proc,))
        for x, y, t, v, n in GOOD:
            m.send(x, y, t0 + t, v, n)
        m.wait_counts({"accepted": len(GOOD), "samples_in_gp": len(GOOD)})
        yield m
    finally:
        proc.interrupt()
        probe.close()


def oracle(hyper: GPHyperparameters = HYPER) -> SpatioTemporalGP:
    gp = SpatioTemporalGP(hyper)
    gp.add_observations(np.array([g[:3] for g in GOOD]), np.array([g[3] for g in GOOD]),
                        np.array([g[4] for g in GOOD]))
    return gp


def test_query_matches_the_core_gp(mapper: Mapper) -> None:
    answer = mapper.query(QUERY)
    assert answer.error == ""
    mean, var = oracle().predict(QUERY)
    np.testing.assert_allclose(answer.mean, mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(answer.variance, var, rtol=1e-9, atol=1e-12)


def test_query_flags_points_outside_the_domain(mapper: Mapper) -> None:
    outside = np.array([[150.0, 50.0, 10.0], [50.0, -0.5, 10.0], [50.0, 50.0, -5.0]])
    answer = mapper.query(np.vstack([QUERY, outside]))
    assert answer.error == ""
    assert list(answer.out_of_domain) == [False] * len(QUERY) + [True] * 3
    # Their values are the prior's (the GP answers anyway): the flag is what tells them apart.
    assert answer.variance[len(QUERY)] == pytest.approx(HYPER.outputscale, rel=1e-3)
    assert "3 of 7 points outside the domain" in mapper.proc.output()


def test_posterior_grid_matches_the_core_gp(mapper: Mapper) -> None:
    mapper.probe.wait(lambda: any(len(m.mean) == 80 and m.field_time > 90 for m in
                                  mapper.posterior), 10, "a posterior grid")
    msg = mapper.posterior[-1]
    mean, var, bounds = ros_io.field_grid_arrays(msg)
    assert (msg.width, msg.height) == (10, 8) and bounds == pytest.approx(BOUNDS)
    t = msg.field_time
    assert ros_io.stamp_to_seconds(msg.header.stamp) == pytest.approx(mapper.t0 + t, abs=1e-6)
    grid = QueryGrid.regular(BOUNDS, (t, t), nx=10, ny=8, nt=1)
    want_mean, want_var = oracle().predict_grid(grid)
    np.testing.assert_allclose(mean, want_mean[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(var, want_var[0], rtol=1e-5, atol=1e-6)
    mapper.probe.wait(lambda: bool(mapper.training), 60, "training_set")
    assert [(s.x, s.y) for s in mapper.training[-1].samples] == [g[:2] for g in GOOD]


def test_bad_samples_rejected_and_map_unchanged(mapper: Mapper) -> None:
    before = mapper.query(QUERY)
    t0, now = mapper.t0, mapper.t0 + 100.0
    x, y, t, _, n = GOOD[3]
    bad = [
        (dict(x=math.nan, y=50.0, stamp=t0 + 1, value=0.3, noise=0.01), "non_finite"),
        (dict(x=50.0, y=math.inf, stamp=t0 + 1, value=0.3, noise=0.01), "non_finite"),
        (dict(x=50.0, y=50.0, stamp=t0 + 1, value=math.nan, noise=0.01), "non_finite"),
        (dict(x=150.0, y=50.0, stamp=t0 + 1, value=0.3, noise=0.01), "out_of_domain"),
        (dict(x=50.0, y=-5.0, stamp=t0 + 1, value=0.3, noise=0.01), "out_of_domain"),
        (dict(x=50.0, y=50.0, stamp=t0 + 1, value=0.3, noise=0.0), "bad_noise_variance"),
        (dict(x=50.0, y=50.0, stamp=t0 + 1, value=0.3, noise=-0.1), "bad_noise_variance"),
        (dict(x=50.0, y=50.0, stamp=t0 + 1, value=0.3, noise=0.01, frame="odom"),
         "wrong_frame_id"),
        (dict(x=x, y=y, stamp=t0 + t, value=5.0, noise=n), "duplicate"),
        (dict(x=50.0, y=50.0, stamp=now + 3600.0, value=0.3, noise=0.01), "stamp_in_future"),
        (dict(x=50.0, y=50.0, stamp=t0 - 3600.0, value=0.3, noise=0.01),
         "stamp_before_mission"),
    ]
    for kwargs, _ in bad:
        mapper.send(**kwargs)
    expected: dict[str, int] = {"accepted": len(GOOD), "samples_in_gp": len(GOOD)}
    for _, reason in bad:
        expected[reason] = expected.get(reason, 0) + 1
    mapper.wait_counts(expected)
    after = mapper.query(QUERY)
    assert after.error == ""
    assert list(after.mean) == list(before.mean)
    assert list(after.variance) == list(before.variance)
    assert mapper.proc.alive()
    log = mapper.proc.output()
    assert "rejected sample (non_finite): x=nan" in log
    # Rate-limited: fewer log lines than rejections.
    assert 1 <= log.count("rejected sample (") < len(bad)
    mapper.probe.wait(lambda: bool(mapper.training), 60, "training_set")
    assert len(mapper.training[-1].samples) == len(GOOD)


@pytest.mark.parametrize("points,error", [
    ({"x": [1.0, 2.0], "y": [1.0], "t": [1.0]},
     "x, y and t must have the same length, got 2, 1 and 1"),
    ({"x": [], "y": [], "t": []}, "empty query: give at least one point"),
    ({"x": [math.nan], "y": [1.0], "t": [1.0]}, "x, y and t must be finite (no NaN or inf)"),
    ({"x": [1.0], "y": [1.0], "t": [math.inf]}, "x, y and t must be finite (no NaN or inf)"),
], ids=["lengths", "empty", "nan", "inf"])
def test_malformed_query_gets_an_error(mapper: Mapper, points: dict[str, list[float]],
                                       error: str) -> None:
    answer = mapper.probe.call(mapper.client, QueryPosterior.Request(**points))
    assert answer.error == error
    assert list(answer.mean) == [] and list(answer.variance) == []
    assert mapper.proc.alive()
    assert mapper.query(QUERY[:1]).error == ""


@pytest.mark.parametrize("name,value,reason", [
    ("temporal_kernel", "cubic",
     "GPHyperparameters.temporal_kernel: expected one of ['rbf', 'matern', 'none'], received "
     "'cubic'"),
    ("spatial_nu", 1.0, "GPHyperparameters.spatial_nu: expected one of (0.5, 1.5, 2.5)"),
    ("spatial_lengthscale", 0.0, "Parameter spatial_lengthscale out of range"),
    ("bounds", [0.0, 100.0, 50.0, 50.0], "bounds must be [xmin, xmax, ymin, ymax] with min < max"),
], ids=["kernel", "nu", "lengthscale", "bounds"])
def test_bad_parameter_rejected(mapper: Mapper, name: str, value: object, reason: str) -> None:
    result = mapper.probe.set_parameter(FQN, name, value)
    assert not result.successful and reason in result.reason, result.reason
    assert mapper.proc.alive()


def test_parameter_change_rebuilds_the_posterior(mapper: Mapper) -> None:
    result = mapper.probe.set_parameter(FQN, "spatial_lengthscale", 35.0)
    assert result.successful, result.reason
    mean, var = oracle(HYPER.replace(spatial_lengthscale=35.0)).predict(QUERY)

    def rebuilt() -> bool:
        answer = mapper.query(QUERY)
        return bool(np.allclose(answer.mean, mean, rtol=1e-9, atol=1e-12))
    mapper.probe.wait(rebuilt, 60, "the posterior with l_s = 35")
    np.testing.assert_allclose(mapper.query(QUERY).variance, var, rtol=1e-9, atol=1e-12)
    assert "Traceback" not in mapper.proc.output()


def test_online_refit_republishes_and_rebuilds(mapper: Mapper) -> None:
    hyper_msgs = mapper.probe.record(HyperMsg, f"/{NS}/gp/hyperparameters", ros_io.QOS_LATCHED)
    assert mapper.probe.set_parameter(FQN, "refit_period", 1.0).successful
    mapper.probe.wait(lambda: "refit on 10 samples" in mapper.proc.output(), 60, "a refit",
                      (mapper.proc,))
    # Stop refitting; once the answer is back no refit is running (one executor thread).
    assert mapper.probe.set_parameter(FQN, "refit_period", 0.0).successful

    def consistent() -> bool:
        if not hyper_msgs or hyper_msgs[-1].spatial_lengthscale == 35.0:
            return False
        h = hyper_msgs[-1]
        hyper = GPHyperparameters(
            spatial_lengthscale=h.spatial_lengthscale,
            temporal_lengthscale=h.temporal_lengthscale, outputscale=h.outputscale,
            noise_variance=h.noise_variance, spatial_kernel=h.spatial_kernel,
            spatial_nu=h.spatial_nu, temporal_kernel=h.temporal_kernel, temporal_nu=h.temporal_nu)
        mean, var = oracle(hyper).predict(QUERY)
        answer = mapper.query(QUERY)
        return bool(np.allclose(answer.mean, mean, rtol=1e-9, atol=1e-12)
                    and np.allclose(answer.variance, var, rtol=1e-9, atol=1e-12))
    mapper.probe.wait(consistent, 20, "the posterior of the refitted hyperparameters")
    assert mapper.counts().get("refit_failures") == "0"


def test_sample_on_land_rejected(mapper: Mapper, tmp_path_factory: pytest.TempPathFactory) -> None:
    from stipp_field_sim.ocean import default_ocean_field

    field = default_ocean_field()
    b = field.bounds
    xs, ys = np.meshgrid(np.linspace(b[0], b[1], 60), np.linspace(b[2], b[3], 60))
    valid = field.is_valid(xs, ys)
    land = (float(xs[~valid][0]), float(ys[~valid][0]))
    water = (float(xs[valid][0]), float(ys[valid][0]))
    tmp = tmp_path_factory.mktemp("mapper_land")
    probe = mapper.probe  # one rclpy context per process
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 10.0
    params = write_params(tmp / "mapper.yaml", "mapper", bounds=list(b), land_mask="ocean",
                          mission_start=t0, grid_nx=5, grid_ny=5)
    proc = start_node("stipp_planner", "mapper", tmp, "mapper_land", params)
    try:
        m = Mapper(probe, proc, t0)
        m.pub = probe.node.create_publisher(SampleMsg, "/mapper_land/samples", ros_io.QOS_SAMPLES)
        probe.wait(lambda: m.pub.get_subscription_count() > 0, 30, "the mapper", (proc,))
        m.send(*land, t0 + 1.0, 0.5, 0.01)
        m.send(*water, t0 + 1.0, 0.5, 0.01)

        def counted() -> bool:
            c = diagnostics_values(m.diag, "/mapper_land/mapper: samples")
            return c.get("on_land") == "1" and c.get("samples_in_gp") == "1"
        probe.wait(counted, 20, "one sample on land rejected, one in water kept", (proc,))
        assert "rejected sample (on_land)" in proc.output()
    finally:
        proc.interrupt()


def test_samples_on_blocked_map_cells_rejected(mapper: Mapper,
                                               tmp_path_factory: pytest.TempPathFactory) -> None:
    """A latched nav_msgs/OccupancyGrid on ``map`` blocks samples, as a land mask does."""
    from nav_msgs.msg import OccupancyGrid

    tmp = tmp_path_factory.mktemp("mapper_map")
    probe = mapper.probe
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 10.0
    params = write_params(tmp / "mapper.yaml", "mapper", bounds=list(BOUNDS),
                          mission_start=t0, grid_nx=5, grid_ny=5)
    # 2 x 2 cells of 50: occupied (90) lower right, unknown (-1) upper left, free elsewhere.
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info.resolution, grid.info.width, grid.info.height = 50.0, 2, 2
    grid.info.origin.orientation.w = 1.0
    grid.data = [0, 90, -1, 0]
    pub_map = probe.node.create_publisher(OccupancyGrid, "/mapper_map/map", ros_io.QOS_MAP)
    pub_map.publish(grid)
    proc = start_node("stipp_planner", "mapper", tmp, "mapper_map", params)
    try:
        m = Mapper(probe, proc, t0)
        m.pub = probe.node.create_publisher(SampleMsg, "/mapper_map/samples", ros_io.QOS_SAMPLES)
        probe.wait(lambda: m.pub.get_subscription_count() > 0 and "map 2 x 2 cells" in
                   proc.output(), 30, "the mapper and its map", (proc,))
        m.send(75.0, 25.0, t0 + 1.0, 0.5, 0.01)   # occupied
        m.send(25.0, 75.0, t0 + 1.0, 0.5, 0.01)   # unknown: blocked by default
        m.send(25.0, 25.0, t0 + 1.0, 0.5, 0.01)   # free
        m.send(75.0, 75.0, t0 + 1.0, 0.5, 0.01)   # free

        def counted() -> bool:
            c = diagnostics_values(m.diag, "/mapper_map/mapper: samples")
            return c.get("on_land") == "2" and c.get("samples_in_gp") == "2"
        probe.wait(counted, 20, "two samples on blocked cells rejected, two kept", (proc,))
        # Unknown cells count as free once the parameter says so.
        assert probe.set_parameter("/mapper_map/mapper", "map_unknown_is_free", True).successful
        m.send(25.0, 80.0, t0 + 2.0, 0.5, 0.01)

        def admitted() -> bool:
            c = diagnostics_values(m.diag, "/mapper_map/mapper: samples")
            return c.get("samples_in_gp") == "3"
        probe.wait(admitted, 20, "the sample on an unknown cell admitted", (proc,))
    finally:
        proc.interrupt()
