"""Bad input the node tests do not cover yet, fed to installed nodes and tools (issue 8, item 1).

Covered elsewhere (see docs/reliability.md): single bad samples of every kind
(tests/nodes/test_mapper_node.py), bad poses including jumps (tests/nodes/test_planner_node.py),
bad Paths (empty, NaN, out of domain, across land; tests/nodes/test_field_sim_node.py), bad bags
(tests/nodes/test_evaluate_cli.py, tests/bag/test_bag_io.py), bad NetCDF and planner YAML at the
core level (tests/field_sim/test_ocean.py, tests/planning/test_planner_config.py).

Here: a burst of 10,000 samples into the exact mapper (mostly bad: counted, rate-limited log,
map unchanged) and into the bounded mapper (all good: all absorbed, the map equals the core
bounded GP, cost capped); query and parameter cases not tried yet; params files with unknown or
mistyped keys; and the installed ``quicklook`` / ``survey`` tools on bad NetCDF and bad YAML.
"""

from __future__ import annotations

import math
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params
from stipp_testing import installed_executable

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.srv import QueryPosterior
from stipp_planner.gp.bounded import BoundedPolicy, BoundedSpatioTemporalGP
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 500.0, 0.0, 500.0)
HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
QUERY = np.array([[120.0, 80.0, 55.0], [250.0, 250.0, 58.0], [400.0, 100.0, 60.0]])


class Mapper:
    """One installed mapper in its own namespace, and the test's publisher and recorders."""

    def __init__(self, probe: Probe, tmp: Path, ns: str, t0: float, **params: object) -> None:
        self.probe, self.ns, self.t0 = probe, ns, t0
        path = write_params(tmp / f"{ns}.yaml", "mapper", bounds=list(BOUNDS), mission_start=t0,
                            grid_nx=5, grid_ny=5, stamp_tolerance=2.0, **params)
        self.proc = start_node("stipp_planner", "mapper", tmp, ns, path)
        self.pub = probe.node.create_publisher(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES)
        self.diag = probe.record(DiagnosticArray, "/diagnostics", 50, key=f"{ns}_diag")
        self.client = probe.node.create_client(QueryPosterior, f"/{ns}/query_posterior")
        self.fqn = f"/{ns}/mapper"

    def msg(self, x: float, y: float, t: float, value: float, noise: float = 0.01) -> SampleMsg:
        m = SampleMsg(x=float(x), y=float(y), value=float(value), noise_variance=float(noise),
                      sensor_id="burst")
        m.header.stamp = ros_io.seconds_to_stamp(self.t0 + t)
        m.header.frame_id = "map"
        return m

    def counts(self) -> dict[str, str]:
        return diagnostics_values(self.diag, f"{self.fqn}: samples")

    def wait_counts(self, expected: dict[str, int], timeout: float = 60.0) -> None:
        def match() -> bool:
            c = self.counts()
            return all(c.get(k) == str(v) for k, v in expected.items())
        self.probe.wait(match, timeout, f"{self.ns}: diagnostics {expected}", (self.proc,))

    def query(self, points: np.ndarray) -> QueryPosterior.Response:
        return self.probe.call(self.client, QueryPosterior.Request(
            x=points[:, 0].tolist(), y=points[:, 1].tolist(), t=points[:, 2].tolist()))


@pytest.fixture(scope="module")
def mappers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Mapper]]:
    tmp = tmp_path_factory.mktemp("reliability_bad_input")
    probe = Probe("reliability_bad_input_probe")
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 100.0
    m = {"exact": Mapper(probe, tmp, "rel_exact", t0, max_query_points=100),
         "bounded": Mapper(probe, tmp, "rel_bounded", t0, bounded=True)}
    try:
        for mapper in m.values():
            probe.wait(lambda mp=mapper: mp.pub.get_subscription_count() > 0, 60, mapper.ns,
                       (mapper.proc,))
        yield m
    finally:
        for mapper in m.values():
            mapper.proc.interrupt()
        probe.close()


GOOD = [(40.0 * i + 20.0, 30.0 * i + 10.0, 5.0 * i, math.sin(i), 0.01) for i in range(10)]


def test_burst_of_10000_mostly_bad_samples(mappers: dict[str, Mapper]) -> None:
    m = mappers["exact"]
    good = [m.msg(*g) for g in GOOD]
    bad: list[SampleMsg] = []
    for i in range(9990):
        x, y, t, v, n = GOOD[i % 10]
        kind = i % 4
        if kind == 0:
            bad.append(m.msg(x, y, t, v + 1.0, n))                 # duplicate
        elif kind == 1:
            bad.append(m.msg(x + 1.0, y, t + 0.001 * i, math.nan))  # NaN value
        elif kind == 2:
            bad.append(m.msg(600.0 + i, y, t, v))                  # out of the domain
        else:
            bad.append(m.msg(x, y, 100.0 + 3600.0 + i, v))         # far in the future
    tic = time.monotonic()
    for msg in good + bad:
        m.pub.publish(msg)
    n_kind = [len(range(k, 9990, 4)) for k in range(4)]
    m.wait_counts({"accepted": 10, "samples_in_gp": 10, "duplicate": n_kind[0],
                   "non_finite": n_kind[1], "out_of_domain": n_kind[2],
                   "stamp_in_future": n_kind[3]}, timeout=300.0)  # 8 s when quiet
    elapsed = time.monotonic() - tic
    assert m.proc.alive()
    oracle = SpatioTemporalGP(HYPER)
    oracle.add_observations(np.array([g[:3] for g in GOOD]), np.array([g[3] for g in GOOD]),
                            np.array([g[4] for g in GOOD]))
    answer = m.query(QUERY)
    assert answer.error == ""
    mean, var = oracle.predict(QUERY)
    np.testing.assert_allclose(answer.mean, mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(answer.variance, var, rtol=1e-9, atol=1e-12)
    log = m.proc.output()
    # Rate-limited: 9,990 rejections, a handful of lines (one per 5 s throttle period).
    assert 1 <= log.count("rejected sample (") <= 2 + elapsed / 5.0, log
    assert "Traceback" not in log
    print(f"\nburst of 10,000 (9,990 bad) into the exact mapper: counted in {elapsed:.1f} s, "
          f"{log.count('rejected sample (')} log lines")


def test_burst_of_10000_good_samples_into_the_bounded_mapper(mappers: dict[str, Mapper]) -> None:
    m = mappers["bounded"]
    # A 1 kHz sensor on a vehicle at 20 units/s for 10 s, delivered at once.
    t = 50.0 + np.arange(10_000) * 1e-3
    x = 100.0 + 16.0 * (t - 50.0)
    y = 200.0 + 12.0 * (t - 50.0)
    rng = np.random.default_rng(8)
    v = np.sin(x / 60.0) * np.cos(y / 80.0) + rng.normal(0.0, 0.1, t.size)
    tic = time.monotonic()
    for row in zip(x, y, t, v, strict=True):
        m.pub.publish(m.msg(*row))
    # 8 s on a quiet machine; the timeout is for a loaded one (the test is about the answer).
    m.wait_counts({"accepted": 10_000, "samples_in_gp": 10_000, "pending": 0}, timeout=300.0)
    elapsed = time.monotonic() - tic
    answer = m.query(QUERY)
    assert answer.error == "" and m.proc.alive()
    oracle = BoundedSpatioTemporalGP(HYPER, BoundedPolicy())
    oracle.add_observations(np.column_stack([x, y, t]), v, 0.01)
    mean, var = oracle.predict(QUERY)
    np.testing.assert_allclose(answer.mean, mean, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(answer.variance, var, rtol=1e-6, atol=1e-9)
    c = m.counts()
    kept = int(c["gp_observations"])
    assert kept == oracle.n_observations and kept <= 1500
    assert float(c["update_latency_ms_p99"]) > 0.0
    print(f"\nburst of 10,000 good samples into the bounded mapper: in the GP after "
          f"{elapsed:.1f} s as {kept} observations; update latency p50 "
          f"{c['update_latency_ms_p50']} ms, p99 {c['update_latency_ms_p99']} ms")


def test_query_with_too_many_points(mappers: dict[str, Mapper]) -> None:
    m = mappers["exact"]
    points = np.tile(QUERY[:1], (101, 1))
    answer = m.query(points)
    assert answer.error == "too many points: 101 > max_query_points 100"
    assert list(answer.mean) == [] and m.proc.alive()
    assert m.query(points[:100]).error == ""


@pytest.mark.parametrize("name,value,reason", [
    ("spatial_lengthscale", -5.0, "Parameter spatial_lengthscale out of range"),
    ("temporal_lengthscale", 0.0, "Parameter temporal_lengthscale out of range"),
    ("outputscale", 0.0, "Parameter outputscale out of range"),
    ("noise_variance", -1.0, "Parameter noise_variance out of range"),
    ("spatial_kernel", "cubic",
     "GPHyperparameters.spatial_kernel: expected one of ['matern', 'rbf'], received 'cubic'"),
    ("temporal_nu", 2.0, "GPHyperparameters.temporal_nu: expected one of (0.5, 1.5, 2.5)"),
    ("bounded_epsilon", 0.9, "Parameter bounded_epsilon out of range"),
    ("bounded_merge_fraction", 1.5, "Parameter bounded_merge_fraction out of range"),
    ("spatial_lengthscale", "thirty",
     "Wrong parameter type, expected 'Type.DOUBLE' got 'Type.STRING'"),
], ids=lambda v: str(v)[:20])
def test_bad_mapper_parameter_update(mappers: dict[str, Mapper], name: str, value: object,
                                     reason: str) -> None:
    m = mappers["bounded"]
    before = m.probe.get_parameter(m.fqn, name)
    result = m.probe.set_parameter(m.fqn, name, value)
    assert not result.successful and reason in result.reason, result.reason
    assert m.probe.get_parameter(m.fqn, name) == before
    assert m.proc.alive() and m.query(QUERY).error == ""


@pytest.mark.parametrize("node,package,values,want", [
    ("mapper", "stipp_planner", {"spatial_lenghtscale": 30.0},
     "cannot start: unknown parameter 'spatial_lenghtscale' (did you mean "
     "'spatial_lengthscale'?) for node 'mapper'"),
    ("mapper", "stipp_planner", {"spatial_lengthscale": "thirty"},
     "cannot start: Trying to set parameter 'spatial_lengthscale' to 'thirty' of type 'STRING', "
     "expecting type 'DOUBLE'"),
    ("mapper", "stipp_planner", {"spatial_lengthscale": -1.0},
     "cannot start: Invalid parameter value (-1.0) for parameter. Reason: Parameter "
     "spatial_lengthscale out of range Min: 1e-09"),
    ("planner", "stipp_planner", {"varianse_threshold": 0.2},
     "cannot start: unknown parameter 'varianse_threshold' (did you mean "
     "'variance_threshold'?) for node 'planner'"),
    ("field_sim", "stipp_field_sim", {"sampling_intervall": 5.0},
     "cannot start: unknown parameter 'sampling_intervall' (did you mean "
     "'sampling_interval'?) for node 'field_sim'"),
], ids=["mapper-unknown", "mapper-mistyped", "mapper-range", "planner-unknown",
        "field_sim-unknown"])
def test_params_file_with_bad_keys_exits_2(tmp_path: Path, node: str, package: str,
                                           values: dict, want: str) -> None:
    params = write_params(tmp_path / f"{node}.yaml", node, **values)
    proc = start_node(package, node, tmp_path, "rel_params", params)
    try:
        proc.popen.wait(60)
    finally:
        out = proc.output()
        proc.interrupt()
    assert proc.popen.returncode == 2, out
    assert want in out, out
    assert "Traceback" not in out


def _run_tool(package: str, exe: str, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(installed_executable(package, exe)), *argv], capture_output=True,
                          text=True, timeout=120)


def _netcdf(path: Path, variable: str, dims: tuple[str, ...]) -> Path:
    with netCDF4.Dataset(path, "w") as ds:
        for name, n in (("time", 2), ("lat", 3), ("lon", 4), ("depth", 2)):
            ds.createDimension(name, n)
        t = ds.createVariable("time", "f8", ("time",))
        t.units = "days since 2020-01-01"
        t[:] = [0.0, 7.0]
        for name, vals, units in (("lat", [0, 1, 2], "degrees_north"),
                                  ("lon", [0, 1, 2, 3], "degrees_east")):
            c = ds.createVariable(name, "f8", (name,))
            c.units = units
            c[:] = vals
        shape = tuple(len(ds.dimensions[d]) for d in dims)
        ds.createVariable(variable, "f4", dims)[:] = np.ones(shape)
    return path


@pytest.mark.parametrize("case,want", [
    ("no_variable", "quicklook: error: variable 'sst' not found in"),
    ("wrong_dims", "quicklook: error: variable 'sst' in"),
    ("not_netcdf", "quicklook: error: cannot read"),
])
def test_quicklook_bad_netcdf_exits_2(tmp_path: Path, case: str, want: str) -> None:
    path = tmp_path / "f.nc"
    if case == "no_variable":
        _netcdf(path, "chlor_a", ("time", "lat", "lon"))
    elif case == "wrong_dims":
        _netcdf(path, "sst", ("time", "depth", "lat", "lon"))
    else:
        path.write_bytes(b"this is not a NetCDF file\n" * 20)
    out = _run_tool("stipp_field_sim", "quicklook", "ocean", "--netcdf", str(path),
                    "--variable", "sst", "--out", str(tmp_path / "q.png"))
    assert out.returncode == 2, out.stderr
    assert want in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and out.stderr.startswith(want[:17]), out.stderr
    if case != "not_netcdf":  # xarray's "no engine" message itself spans three lines
        assert out.stderr.count("\n") == 1, out.stderr
    assert not (tmp_path / "q.png").exists()


@pytest.mark.parametrize("text,want", [
    ("t_mx: 50.0\n", "unknown planner config key 't_mx'; did you mean 't_max'?"),
    ("max_speed: fast\n", "max_speed must be a number, got 'fast' (str)"),
    ("max_iterations: 1.5\n", "max_iterations must be an integer, got 1.5 (float)"),
    ("max_speed: [1,\n", "is not valid YAML"),
], ids=["unknown", "mistyped", "float-for-int", "broken"])
def test_survey_bad_config_yaml_exits_2(tmp_path: Path, text: str, want: str) -> None:
    path = tmp_path / "planner.yaml"
    path.write_text(text)
    out = _run_tool("stipp_planner", "survey", "--config", str(path), "--quiet")
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("survey: error: ") and want in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""
