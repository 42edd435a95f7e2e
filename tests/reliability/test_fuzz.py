"""Property-based fuzzing (Hypothesis) of everything where outside data enters (issue 16).

* live ``mapper`` and ``planner`` processes receive thousands of random ``Sample`` messages
  (extreme and non-finite floats, fill sentinels, random stamps and frames): both stay alive,
  report no callback error, their posterior / status stay finite, and their ``/diagnostics``
  counters add up to what was sent (every rejection counted by reason);
* the NetCDF loader gets random shapes, axes and fill values: it loads a field with finite
  water values or raises a :class:`~stipp_contract.errors.StippError`, never anything else;
* params files of random structure: a node exits 2 with one line, warns, or starts.

``make test`` runs the short versions (seconds each, derandomized: the same examples every
run). The long run (>= 60 s of live fuzzing,
more NetCDF and params-file examples) is marked ``fuzz_long`` and run by

    tools/run.sh python -m pytest tests/reliability/test_fuzz.py -m fuzz_long -s
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "nodes"))
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from node_harness import Probe, diagnostics_values, start_node, write_params  # noqa: E402
from stipp_testing import installed_executable  # noqa: E402

from stipp_contract import ros_io  # noqa: E402
from stipp_contract.errors import StippError  # noqa: E402
from stipp_msgs.msg import FieldGrid, PlannerStatus, SampleArray  # noqa: E402
from stipp_msgs.msg import Sample as SampleMsg  # noqa: E402
from stipp_planner.nodes.common import SAMPLE_REJECT_REASONS  # noqa: E402

LONG_SECONDS = float(os.environ.get("STIPP_FUZZ_SECONDS", "60"))
NS = "fuzz"
POISON = [sys.float_info.max, -sys.float_info.max, 1e300, -1e300, -3.4028234663852886e38,
          9.969209968386869e36, 5e-324, -0.0, 0.0, math.nan, math.inf, -math.inf]


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Mostly plausible numbers in [lo, hi], sometimes poison, sometimes anything."""
    return st.one_of(st.floats(lo, hi), st.floats(lo, hi), st.floats(lo, hi),
                     st.sampled_from(POISON), st.floats(allow_nan=True, allow_infinity=True))


@st.composite
def sample_msgs(draw: st.DrawFn, t0: float) -> SampleMsg:
    msg = SampleMsg(x=draw(floats(0.0, 100.0)), y=draw(floats(0.0, 100.0)),
                    value=draw(floats(-5.0, 5.0)), noise_variance=draw(floats(1e-4, 1.0)),
                    sensor_id=draw(st.text(max_size=8)))
    stamp = draw(st.one_of(st.floats(t0, t0 + 30.0), st.floats(t0, t0 + 30.0),
                           st.floats(0.0, 2.0**31 - 1), st.just(0.0),
                           st.sampled_from([t0 + 3600.0, t0 - 3600.0])))
    msg.header.stamp = ros_io.seconds_to_stamp(stamp)
    if draw(st.integers(0, 19)) == 0:  # issue 25: nanosec outside [0, 1e9)
        msg.header.stamp.nanosec = draw(st.integers(1_000_000_000, 2**32 - 1))
    msg.header.frame_id = draw(st.one_of(st.just("map"), st.just("map"), st.text(max_size=6)))
    return msg


class Live:
    """A mapper and a planner in namespace ``fuzz`` with a probe that feeds them."""

    def __init__(self, tmp: Path) -> None:
        self.probe = Probe("fuzz_probe")
        now = self.probe.node.get_clock().now().nanoseconds * 1e-9
        self.t0 = float(math.floor(now)) - 5.0
        common = dict(bounds=[0.0, 100.0, 0.0, 100.0], mission_start=self.t0,
                      spatial_lengthscale=20.0, temporal_lengthscale=10.0)
        self.mapper = start_node("stipp_planner", "mapper", tmp, NS, write_params(
            tmp / "mapper.yaml", "mapper", posterior_period=0.5, grid_nx=10, grid_ny=10,
            **common))
        self.planner = start_node("stipp_planner", "planner", tmp, NS, write_params(
            tmp / "planner.yaml", "planner", max_iterations=10, max_wall_time=1.0, grid_nx=8,
            grid_ny=8, grid_nt=5, t_max=1e6, sample_wait_timeout=0.5, max_speed=20.0,
            **common))
        self.procs = (self.mapper, self.planner)
        self.pub = self.probe.node.create_publisher(SampleMsg, f"/{NS}/samples",
                                                    ros_io.QOS_SAMPLES)
        self.pose = self.probe.node.create_publisher(PoseStamped, f"/{NS}/vehicle/pose",
                                                     ros_io.QOS_POSE)
        self.batches = self.probe.node.create_publisher(SampleArray, f"/{NS}/sample_batches",
                                                        ros_io.QOS_SAMPLES)
        self.diag = self.probe.record(DiagnosticArray, "/diagnostics", 50)
        self.posterior = self.probe.record(FieldGrid, f"/{NS}/posterior", ros_io.QOS_LATCHED)
        self.status = self.probe.record(PlannerStatus, f"/{NS}/planner/status",
                                        ros_io.QOS_HISTORY)
        self.sent = 0
        self.probe.wait(lambda: self.pub.get_subscription_count() >= 2, 60,
                        "the mapper and the planner", self.procs)

    def send(self, msgs: list[SampleMsg]) -> None:
        for msg in msgs:
            self.pub.publish(msg)
        self.sent += len(msgs)
        now = self.probe.node.get_clock().now().nanoseconds * 1e-9
        self.pose.publish(ros_io.pose_msg(50.0, 50.0, now, "map"))
        self.probe.spin()
        for p in self.procs:
            assert p.alive(), f"{p.argv[0]} died:\n{p.output()[-3000:]}"

    def send_batch(self, msgs: list[SampleMsg]) -> None:
        self.batches.publish(SampleArray(samples=msgs))
        self.sent += len(msgs)
        self.probe.spin()

    def send_poses(self, offsets: list[float], nanosecs: list[int]) -> None:
        """Poses stamped ``now + offset`` (any order, far off the clock, invalid nanosec)."""
        now = self.probe.node.get_clock().now().nanoseconds * 1e-9
        for off, ns in zip(offsets, nanosecs, strict=True):
            msg = ros_io.pose_msg(50.0, 50.0, max(now + off, 0.0), "map")
            if ns:
                msg.header.stamp.nanosec = ns
            self.pose.publish(msg)
        self.probe.spin()

    def counts(self, node: str) -> dict[str, str]:
        return diagnostics_values(self.diag, f"/{NS}/{node}: samples")

    def check(self) -> None:
        """Everything sent was received and counted; no callback failed; outputs finite."""
        def settled() -> bool:
            return all(self.counts(n).get("received") == str(self.sent)
                       and self.counts(n).get("pending", "0") == "0"
                       and self.counts(n).get("inbox", "0") == "0"
                       for n in ("mapper", "planner"))
        self.probe.wait(settled, 120, f"both nodes to count {self.sent} samples", self.procs)
        for node in ("mapper", "planner"):
            c = self.counts(node)
            rejected = sum(int(c[r]) for r in SAMPLE_REJECT_REASONS)
            assert int(c["received"]) == int(c["accepted"]) + rejected + \
                int(c["held_for_clock"]), (node, c)
            assert c["callback_errors"] == "0", (node, c)
        m = self.counts("mapper")
        assert int(m["samples_in_gp"]) == int(m["accepted"]), m
        self.posterior.clear()
        self.probe.wait(lambda: bool(self.posterior), 30, "a posterior", self.procs)
        grid = self.posterior[-1]
        assert np.all(np.isfinite(grid.mean)) and np.all(np.isfinite(grid.variance))
        for status in self.status:
            assert math.isfinite(status.planning_wall_time)
        for p in self.procs:
            assert "Traceback" not in p.output(), p.output()[-3000:]

    def close(self) -> None:
        for p in self.procs:
            p.interrupt()
        self.probe.close()


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    graph = Live(tmp_path_factory.mktemp("fuzz"))
    try:
        yield graph
    finally:
        graph.close()


def _fuzz_live(live: Live, examples: int, batch: int, short: bool = True) -> None:
    @settings(max_examples=examples, deadline=None, database=None, derandomize=short,
              suppress_health_check=list(HealthCheck))
    @given(st.lists(sample_msgs(live.t0), min_size=batch // 2, max_size=batch))
    def run(msgs: list[SampleMsg]) -> None:
        live.send(msgs)

    run()


@pytest.mark.ros
def test_fuzz_live_mapper_and_planner_short(live: Live) -> None:
    _fuzz_live(live, examples=40, batch=50)
    assert live.sent >= 1000  # thousands of samples in a few seconds
    live.check()


@pytest.mark.ros
def test_fuzz_live_clocks_and_batch_sizes_short(live: Live) -> None:
    """Issue 25: clocks (pose stamps off the clock, out of order, bad nanosec), batch sizes.

    Afterwards sane poses and samples still yield plans.
    """
    @settings(max_examples=25, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(offsets=st.lists(st.one_of(st.floats(-2.0, 2.0), st.sampled_from(
               [3600.0, -3600.0, -1e9, 1e6])), min_size=1, max_size=10),
           nanosec=st.lists(st.sampled_from([0, 0, 0, 1_000_000_000, 2**32 - 1]),
                            min_size=10, max_size=10),
           batch=st.lists(sample_msgs(live.t0), min_size=0, max_size=400))
    def run(offsets: list[float], nanosec: list[int], batch: list[SampleMsg]) -> None:
        live.send_poses(offsets, nanosec[:len(offsets)])
        live.send_batch(batch)

    run()
    live.send_batch([_good(live.t0, i) for i in range(3000)])  # one big batch
    live.check()
    before = len(live.status)

    def planned_again() -> bool:
        now = live.probe.node.get_clock().now().nanoseconds * 1e-9
        live.send([_good(live.t0, 0, now)])
        return any("waypoints" in s.message for s in live.status[before:])
    live.probe.wait(planned_again, 120, "a plan after the clock fuzzing", live.procs)


def _good(t0: float, i: int, stamp: float | None = None) -> SampleMsg:
    rng = np.random.default_rng(i)
    msg = SampleMsg(x=float(rng.uniform(1.0, 99.0)), y=float(rng.uniform(1.0, 99.0)),
                    value=0.5, noise_variance=0.01, sensor_id="good")
    msg.header.stamp = ros_io.seconds_to_stamp(t0 + 1.0 + i * 1e-3 if stamp is None else stamp)
    msg.header.frame_id = "map"
    return msg


@pytest.mark.ros
@pytest.mark.fuzz_long
def test_fuzz_live_mapper_and_planner_long(live: Live) -> None:
    end = time.monotonic() + LONG_SECONDS
    rounds = 0
    while time.monotonic() < end:
        _fuzz_live(live, examples=50, batch=100, short=False)  # fresh random examples
        rounds += 1
    print(f"\nfuzzed {live.sent} samples in {rounds} rounds over {LONG_SECONDS:g} s")
    live.check()
    assert live.status, "the planner never planned"


# NetCDF loader ---------------------------------------------------------------------------


@st.composite
def rasters(draw: st.DrawFn) -> dict[str, object]:
    nt, ny, nx = (draw(st.integers(1, 5)) for _ in range(3))
    def axis(n: int, lo: float, hi: float) -> list[float]:
        kind = draw(st.sampled_from(["regular", "reversed", "random", "poison"]))
        if kind == "random":
            return draw(st.lists(st.floats(lo, hi), min_size=n, max_size=n))
        if kind == "poison":
            return draw(st.lists(st.sampled_from(POISON + [lo, hi]), min_size=n, max_size=n))
        ax = np.linspace(lo, hi, n).tolist() if n > 1 else [lo]
        return ax[::-1] if kind == "reversed" else ax
    fill = draw(st.sampled_from([-3.4028234663852886e38, 9.969209968386869e36, -999.0, None]))
    values = draw(st.lists(st.one_of(st.floats(-5, 5), st.sampled_from(POISON)),
                           min_size=nt * ny * nx, max_size=nt * ny * nx))
    return dict(nt=nt, lat=axis(ny, -5.0, 5.0), lon=axis(nx, -94.0, -80.0), fill=fill,
                values=np.array(values, dtype=float).reshape(nt, ny, nx),
                dims=draw(st.sampled_from([("time", "lat", "lon"), ("time", "lon", "lat"),
                                           ("time", "y", "x"), ("t", "lat", "lon")])),
                time_step=draw(st.sampled_from([None, 1.0, 0.0, math.nan])))


def _netcdf_property(tmp: Path, r: dict[str, object]) -> None:
    import xarray as xr

    from stipp_field_sim.ocean import OceanField

    values = r["values"]
    nt = r["nt"]
    dims = r["dims"]
    coords = {dims[0]: np.datetime64("2020-01-01") + np.arange(nt) * np.timedelta64(7, "D"),
              dims[1]: r["lat"] if dims[1] in ("lat", "y") else r["lon"],
              dims[2]: r["lon"] if dims[2] in ("lon", "x") else r["lat"]}
    shape = (nt, len(coords[dims[1]]), len(coords[dims[2]]))
    data = values.reshape(-1)[: int(np.prod(shape))].reshape(shape) \
        if values.size >= np.prod(shape) else np.resize(values, shape)
    da = xr.DataArray(data, dims=dims, coords=coords, name="sst")
    enc = {} if r["fill"] is None else {"sst": {"_FillValue": r["fill"]}}
    path = tmp / "fuzz.nc"
    da.to_dataset().to_netcdf(path, encoding=enc)
    try:
        field = OceanField.from_netcdf(path, "sst", time_step=r["time_step"])
    except StippError:
        return
    b = field.bounds
    xs = np.linspace(b[0], b[1], 7)
    ys = np.linspace(b[2], b[3], 7)
    xx, yy = np.meshgrid(xs, ys)
    ok = np.array([field.is_valid(float(x), float(y)) for x, y in zip(xx.ravel(), yy.ravel(),
                                                                      strict=True)])
    t = np.full(ok.sum(), field.t_range[0])
    v = field.value(xx.ravel()[ok], yy.ravel()[ok], t)
    assert np.all(np.isfinite(v)), v


def _fuzz_netcdf(tmp: Path, examples: int, short: bool = True) -> None:
    @settings(max_examples=examples, deadline=None, database=None, derandomize=short,
              suppress_health_check=list(HealthCheck))
    @given(rasters())
    def run(r: dict[str, object]) -> None:
        _netcdf_property(tmp, r)

    run()


def test_fuzz_netcdf_loader_short(tmp_path: Path) -> None:
    _fuzz_netcdf(tmp_path, 40)


@pytest.mark.fuzz_long
def test_fuzz_netcdf_loader_long(tmp_path: Path) -> None:
    _fuzz_netcdf(tmp_path, 1000, short=False)


# Params files ----------------------------------------------------------------------------

_YAML = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-5, 5),
                               st.floats(allow_nan=False), st.text(max_size=5)),
                     lambda kids: st.one_of(st.lists(kids, max_size=3),
                                            st.dictionaries(st.sampled_from(
                                                ["ros__parameters", "/**/mapper", "mapper",
                                                 "/**/mappr", "grid_nx", "/**", "x"]), kids,
                                                max_size=3)), max_leaves=8)


def _params_property(tmp: Path, doc: object) -> None:
    import yaml

    from stipp_contract.errors import ConfigError
    from stipp_contract.ros_io import check_params_files

    path = tmp / "fuzz.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        warnings = check_params_files(["mapper", "--ros-args", "--params-file", str(path)],
                                      "mapper")
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        return
    assert all(isinstance(w, str) and "\n" not in w for w in warnings)


def _fuzz_params(tmp: Path, examples: int, short: bool = True) -> None:
    @settings(max_examples=examples, deadline=None, database=None, derandomize=short,
              suppress_health_check=list(HealthCheck))
    @given(_YAML)
    def run(doc: object) -> None:
        _params_property(tmp, doc)

    run()


def test_fuzz_params_files_short(tmp_path: Path) -> None:
    _fuzz_params(tmp_path, 200)


@pytest.mark.fuzz_long
def test_fuzz_params_files_long(tmp_path: Path) -> None:
    _fuzz_params(tmp_path, 5000, short=False)


@pytest.mark.ros
def test_params_file_the_checker_accepts_starts_the_node(tmp_path: Path) -> None:
    """The checker and rcl agree on a well-formed nested-namespace file: the node starts."""
    path = tmp_path / "nested.yaml"
    path.write_text("fuzzns:\n  mapper:\n    ros__parameters:\n      grid_nx: 7\n")
    out = subprocess.run([str(installed_executable("stipp_planner", "mapper")), "--ros-args",
                          "-r", "__ns:=/fuzzns", "--params-file", str(path), "-p",
                          "bounds:=[0.0, 1.0]"], capture_output=True, text=True, timeout=60)
    # bounds of 2 numbers: the node parsed the file and reached its own validation (exit 2)
    assert out.returncode == 2 and "bounds must be" in out.stderr, out.stderr
