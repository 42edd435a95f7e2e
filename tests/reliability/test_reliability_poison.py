"""Poison values and bad params files against the installed nodes, over DDS (issue 16).

* A poison sample (``DBL_MAX``, 1e300, fill sentinels) in the transient-local history of
  ``samples``: the mapper rejects it by reason; killed and restarted, it receives the same
  history and keeps running (was: a crash loop, ``ValueError`` from ``_publish_posterior``).
* A batch of 3 good samples and 1 at x = 1e300 with very wide bounds: 3 in the map, 1 counted,
  and the diagnostics add up (was: all 4 dropped while ``accepted: 4`` was reported).
* A query at 1e300: an error answer, the node alive (was: a ``ValueError`` out of the service).
* Params files without ``ros__parameters`` or with a list at the top: exit 2, one line (was: an
  ``RCLError`` traceback, exit 1); a section for ``/**/mappr``: a warning naming ``mapper``.
* Sizes inside their ranges that would exhaust memory: exit 2 with the estimate and the limit.
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "nodes"))
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from node_harness import Probe, diagnostics_values, start_node, write_params  # noqa: E402
from stipp_testing import Process, installed_executable  # noqa: E402

from stipp_contract import ros_io  # noqa: E402
from stipp_msgs.msg import FieldGrid  # noqa: E402
from stipp_msgs.msg import Sample as SampleMsg  # noqa: E402
from stipp_msgs.srv import QueryPosterior  # noqa: E402
from stipp_planner.nodes.common import SAMPLE_REJECT_REASONS  # noqa: E402

pytestmark = pytest.mark.ros

DBL_MAX = sys.float_info.max
NS = "poison"
FQN = f"/{NS}/mapper"


class Graph:
    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.probe = Probe("poison_probe")
        self.t0 = float(math.floor(self.probe.node.get_clock().now().nanoseconds * 1e-9)) - 60
        self.pub = self.probe.node.create_publisher(SampleMsg, f"/{NS}/samples",
                                                    ros_io.QOS_SAMPLES)
        self.diag = self.probe.record(DiagnosticArray, "/diagnostics", 50)
        self.posterior = self.probe.record(FieldGrid, f"/{NS}/posterior", ros_io.QOS_LATCHED)
        self.client = self.probe.node.create_client(QueryPosterior, f"/{NS}/query_posterior")

    def send(self, x: float, y: float, t: float, value: float, noise: float = 0.01) -> None:
        msg = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id="poison")
        msg.header.stamp = ros_io.seconds_to_stamp(self.t0 + t)
        msg.header.frame_id = "map"
        self.pub.publish(msg)

    def mapper(self, tag: str, **params: object) -> Process:
        path = write_params(self.tmp / f"mapper{tag}.yaml", "mapper", mission_start=self.t0,
                            posterior_period=0.2, training_set_period=0.2, grid_nx=10,
                            grid_ny=10, **params)
        self.diag.clear()
        proc = start_node("stipp_planner", "mapper", self.tmp, NS, path, tag=tag)
        self.probe.wait(lambda: self.pub.get_subscription_count() > 0, 30, "the mapper",
                        (proc,))
        return proc

    def counts(self) -> dict[str, str]:
        return diagnostics_values(self.diag, f"{FQN}: samples")

    def wait_counts(self, expected: dict[str, int], proc: Process) -> dict[str, str]:
        def match() -> bool:
            c = self.counts()
            return all(c.get(k) == str(v) for k, v in expected.items())
        self.probe.wait(match, 30, f"diagnostics {expected} (have {self.counts()})", (proc,))
        return self.counts()

    def query(self, points: np.ndarray) -> QueryPosterior.Response:
        return self.probe.call(self.client, QueryPosterior.Request(
            x=points[:, 0].tolist(), y=points[:, 1].tolist(), t=points[:, 2].tolist()))


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    g = Graph(tmp_path)
    try:
        yield g
    finally:
        g.probe.close()


def check_sums(c: dict[str, str]) -> None:
    """The counters add up: received, accepted, rejections, held, pending, in the GP."""
    rejected = sum(int(c[r]) for r in SAMPLE_REJECT_REASONS)
    assert int(c["received"]) == int(c["accepted"]) + rejected + int(c["held_for_clock"]), c
    assert int(c["samples_in_gp"]) + int(c["pending"]) == int(c["accepted"]), c


def test_poison_in_the_durable_history_never_crashes_a_restart(graph: Graph) -> None:
    """Was: DBL_MAX 5 units from a normal sample killed the mapper, and every restart."""
    graph.send(100.0, 100.0, 10.0, 0.5)
    graph.send(105.0, 100.0, 11.0, DBL_MAX)
    graph.send(110.0, 100.0, 12.0, 1e300)
    graph.send(115.0, 100.0, 13.0, -3.4e38)
    graph.send(120.0, 100.0, 14.0, 9.969209968386869e36)
    graph.send(125.0, 100.0, 15.0, 0.7)
    want = {"received": 6, "accepted": 2, "implausible_value": 4, "samples_in_gp": 2,
            "callback_errors": 0}
    for tag in ("_first", "_restarted"):
        proc = graph.mapper(tag)
        try:
            check_sums(graph.wait_counts(want, proc))
            graph.posterior.clear()
            graph.probe.wait(lambda: len(graph.posterior) >= 2, 20,
                             "two posterior messages", (proc,))
            grid = graph.posterior[-1]
            assert np.all(np.isfinite(grid.mean)) and np.all(np.isfinite(grid.variance))
            answer = graph.query(np.array([[100.0, 100.0, 10.0]]))
            assert answer.error == "" and abs(answer.mean[0] - 0.5) < 0.1
            log = proc.output()
            assert "rejected sample (implausible_value): value 1.79769e+308" in log
            assert "Traceback" not in log
        finally:
            proc.kill() if tag == "_first" else proc.interrupt()  # kill -9, then restart


def test_batch_with_one_poison_sample_keeps_the_three_good_ones(graph: Graph) -> None:
    """Was: the batch dropped whole ("could not add 4 samples") with accepted: 4 reported."""
    proc = graph.mapper("", bounds=[-1e300, 1e300, -1e300, 1e300])
    try:
        for x, t, v in ((100.0, 10.0, 0.5), (1e300, 10.5, 0.4), (130.0, 11.0, 0.6),
                        (160.0, 12.0, 0.7)):
            graph.send(x, 100.0, t, v)
        c = graph.wait_counts({"received": 4, "accepted": 3, "implausible_position": 1,
                               "samples_in_gp": 3}, proc)
        check_sums(c)
        answer = graph.query(np.array([[130.0, 100.0, 11.0]]))
        assert answer.error == "" and abs(answer.mean[0] - 0.6) < 0.1  # not the prior (0)
        bad = graph.query(np.array([[1e300, 100.0, 11.0]]))
        assert bad.error == "|x| and |y| must be <= max_abs_coordinate 1e+09"
        assert proc.alive() and graph.query(np.array([[130.0, 100.0, 11.0]])).error == ""
    finally:
        proc.interrupt()


def test_query_far_outside_is_answered_with_an_error(graph: Graph) -> None:
    """Was: a query at x = 1e300 overflowed the kernel: ValueError out of the service, exit 1."""
    proc = graph.mapper("")
    try:
        graph.send(100.0, 100.0, 10.0, 0.5)
        graph.wait_counts({"samples_in_gp": 1}, proc)
        answer = graph.query(np.array([[1e300, 1e300, 10.0]]))
        assert answer.error.startswith("|x| and |y| must be <= max_abs_coordinate")
        assert list(answer.mean) == []
        assert graph.query(np.array([[100.0, 100.0, 10.0]])).error == ""
        assert proc.alive()
    finally:
        proc.interrupt()


# Params files and resource bounds (processes that must not start) ----------------------------


def _run(argv: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("text,message", [
    ("- a\n- b\n", "expected a mapping of node names at the top level ('/**/mapper: "
     "{ros__parameters: ...}'), got a list"),
    ("/**/mapper:\n  grid_nx: 5\n", "section '/**/mapper' has no 'ros__parameters' key "
     "(found 'grid_nx' directly under it)"),
    ("/**/mapper:\n  ros__parameters: [1, 2]\n", "/**/mapper.ros__parameters holds a list"),
], ids=["list_at_top", "no_ros__parameters", "ros__parameters_list"])
def test_malformed_params_file_exits_2_with_one_line(tmp_path: Path, text: str,
                                                     message: str) -> None:
    """Was: an RCLError traceback and exit 1."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = _run([installed_executable("stipp_planner", "mapper"), "--ros-args",
                "--params-file", path])
    lines = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.strip()]
    assert out.returncode == 2, out.stderr
    assert len(lines) == 1 and "Traceback" not in out.stderr, lines
    assert f"cannot start: params file {path}: {message}" in lines[0]


def test_section_for_a_misspelled_node_warns_with_the_closest_name(tmp_path: Path) -> None:
    """Was: ignored silently, the defaults used."""
    path = tmp_path / "typo.yaml"
    path.write_text("/**/mappr:\n  ros__parameters:\n    grid_nx: 5\n"
                    "/**/planner:\n  ros__parameters:\n    seed: 3\n")
    proc = Process([installed_executable("stipp_planner", "mapper"), "--ros-args",
                    "--params-file", path], tmp_path / "mapper.log")
    try:
        from stipp_testing import wait_for

        wait_for(lambda: "mapper ready" in proc.output() or not proc.alive(), 60, "the mapper")
        log = proc.output()
        assert f"params file {path}: section '/**/mappr' matches no stipp node" in log
        assert "did you mean 'mapper'?" in log
        assert "'/**/planner'" not in log  # a section for another stipp node is fine
        assert proc.alive()
    finally:
        proc.interrupt()


@pytest.mark.parametrize("exe,args,text", [
    (("stipp_field_sim", "field_sim"), ["-p", "ad_resolution:=100000"],
     "ad_resolution 100000, t_max 100 / ad_dt 1 frames of 125^2 cells) would need about 894 GiB"),
    (("stipp_field_sim", "field_sim"), ["-p", "t_max:=1e12"], "t_max 1e+12 / ad_dt 1 frames"),
    (("stipp_planner", "mapper"), ["-p", "grid_nx:=10000", "-p", "grid_ny:=10000"],
     "the 10000 x 10000 posterior grid would need about"),
    (("stipp_planner", "planner"), ["-p", "grid_nx:=10000", "-p", "grid_ny:=10000"],
     "planning on a 10000 x 10000 x 50 query grid with up to 120 tree iterations would need"),
], ids=["field_sim_ad_resolution", "field_sim_t_max", "mapper_grid", "planner_grid"])
def test_sizes_that_exhaust_memory_are_refused_before_allocation(exe, args, text) -> None:
    """Was: MemoryError tracebacks (74.5 GiB, 7.3 TiB asked)."""
    out = _run([installed_executable(*exe), "--ros-args", *args])
    assert out.returncode == 2, out.stderr
    assert text in out.stderr and "more than max_memory_mb = 4096 (4 GiB)" in out.stderr
    assert "Traceback" not in out.stderr and "MemoryError" not in out.stderr


def test_survey_cli_refuses_a_100000_cell_grid(tmp_path: Path) -> None:
    config = tmp_path / "big.yaml"
    config.write_text("grid_nx: 100000\n")
    out = _run([installed_executable("stipp_planner", "survey"), "--planner", "IIG-ST",
                "--config", config])
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().count("\n") == 0
    assert "would need about 13.1 GiB, more than max_memory_mb = 4096" in out.stderr
