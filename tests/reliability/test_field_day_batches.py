"""Batches of any size into the installed mapper over DDS, small ``max_memory_mb`` (issue 25).

Before: a 100,000-sample ``SampleArray`` into the exact mapper was lost while counted as
accepted (a 74.5 GiB ``MemoryError`` caught outside the per-sample path; the GP held 0 and a
resend was a ``duplicate``); the bounded mapper given 20,000 in one batch kept 16,367
observations against its cap of 1,500 and stopped answering for 75 s. Now the intake
(``stipp_planner.gp.intake``) splits a batch into pieces that fit the memory bound and a time
budget, across callbacks: after every diagnostics message ``accepted = samples_in_gp +
pending``; the exact GP stops at what ``max_memory_mb`` allows and refuses the rest, counted
(``over_memory_bound``); the bounded GP's cap holds throughout.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, start_node, write_params

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.msg import SampleArray

pytestmark = pytest.mark.ros

BOUNDS = (0.0, 500.0, 0.0, 500.0)


def batch(t0: float, n: int, stamp_step: float) -> SampleArray:
    rng = np.random.default_rng(n)
    xy = rng.uniform(1.0, 499.0, (n, 2))
    out = SampleArray()
    out.header.frame_id = "map"
    for i in range(n):
        m = SampleMsg(x=float(xy[i, 0]), y=float(xy[i, 1]), value=float(np.sin(xy[i, 0] / 60.0)),
                      noise_variance=0.01, sensor_id="burst")
        m.header.stamp = ros_io.seconds_to_stamp(t0 + stamp_step * i)
        m.header.frame_id = "map"
        out.samples.append(m)
    return out


def all_statuses(diag: list, fqn: str) -> list[dict[str, str]]:
    return [{kv.key: kv.value for kv in st.values} for a in diag for st in a.status
            if st.name == f"{fqn}: samples"]


@pytest.mark.parametrize("case", ["exact", "bounded"])
def test_one_huge_batch_is_admitted_in_pieces(tmp_path: Path, case: str,
                                              record_property: object) -> None:
    ns = f"field_day_batch_{case}"
    probe = Probe(f"field_day_batches_{case}")
    t0 = probe.node.get_clock().now().nanoseconds * 1e-9 - 30.0
    n = 100_000 if case == "exact" else 20_000
    extra = dict(max_memory_mb=4.0) if case == "exact" else dict(
        bounded=True, bounded_max_observations=1500, bounded_merge_fraction=0.0,
        bounded_epsilon=1e-12, max_memory_mb=64.0)
    params = write_params(tmp_path / f"{ns}.yaml", "mapper", bounds=list(BOUNDS),
                          mission_start=t0, grid_nx=5, grid_ny=5, stamp_tolerance=2.0, **extra)
    proc = start_node("stipp_planner", "mapper", tmp_path, ns, params)
    fqn = f"/{ns}/mapper"
    try:
        diag = probe.record(DiagnosticArray, "/diagnostics", 1000)
        pub = probe.node.create_publisher(SampleArray, f"/{ns}/sample_batches",
                                          ros_io.QOS_SAMPLES)
        probe.wait(lambda: pub.get_subscription_count() > 0, 60, "the mapper", (proc,))
        pub.publish(batch(t0, n, 25.0 / n))

        def settled() -> bool:
            c = diagnostics_values(diag, f"{fqn}: samples")
            return c.get("received") == str(n) and c.get("inbox") == "0" \
                and c.get("pending") == "0"
        probe.wait(settled, 300, f"{fqn} to take in the batch of {n}", (proc,))
        seen = all_statuses(diag, fqn)
        for c in seen:  # the invariant after every callback that published
            assert int(c["accepted"]) == int(c["samples_in_gp"]) + int(c["pending"]), c
            if case == "bounded":
                assert int(c["gp_observations"]) <= 1500, c
        c = seen[-1]
        for key in ("callback_longest_ms", "gp_pieces", "samples_in_gp", "gp_observations"):
            record_property(key, c[key])  # type: ignore[operator] - figures for the report
        assert c["callback_errors"] == "0", c
        if case == "bounded":  # the mapper's own figure: no callback held the executor 1 s
            assert float(c["callback_longest_ms"]) < 1000.0, c
        assert int(c["gp_pieces"]) >= 2, c  # the batch went in across callbacks
        if case == "exact":
            kept, over = int(c["samples_in_gp"]), int(c["over_memory_bound"])
            assert kept + over == n and over > 0 and kept >= 100, c
            assert 8.0 * kept * kept <= 4.0 * 2**20, c   # its Cholesky factor fits
        else:
            assert int(c["samples_in_gp"]) == n and int(c["accepted"]) == n, c
        assert "Traceback" not in proc.output()
    finally:
        proc.interrupt()
        probe.close()
