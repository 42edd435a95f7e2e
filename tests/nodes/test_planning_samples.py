"""The planner node's sample store (nodes.planning_samples): order, trimming, recovery."""

from __future__ import annotations

import numpy as np
from stipp_testing import LogLines

from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.nodes.common import SampleGate
from stipp_planner.nodes.planning_samples import PlanningSamples, admit_sample, sample_key
from stipp_planner.planning.sample_window import planning_samples


def add(store: PlanningSamples, x: float, stamp: float, vehicle: int = 0, cap: int = 100,
        unknown_rank: int = 9) -> int:
    return store.add((int(stamp * 1e9), x, 0.0, ""), x, 0.0, stamp, 10.0 * x, vehicle, cap,
                     unknown_rank)


def test_samples_are_kept_in_time_then_vehicle_order_whatever_order_they_arrive_in() -> None:
    store = PlanningSamples()
    for x, stamp, vehicle in [(1.0, 5.0, 1), (2.0, 0.0, 0), (3.0, 5.0, 0), (4.0, 10.0, 0),
                              (5.0, 0.0, 1), (6.0, 5.0, 1)]:
        assert add(store, x, stamp, vehicle) == 0
    X, y = store.arrays(mission_start=2.0)
    # (0, v0) (0, v1) (5, v0) (5, v1) (5, v1, later) (10, v0)
    assert X[:, 0].tolist() == [2.0, 5.0, 3.0, 1.0, 6.0, 4.0]
    assert X[:, 2].tolist() == [-2.0, -2.0, 3.0, 3.0, 3.0, 8.0]
    assert y.tolist() == [20.0, 50.0, 30.0, 10.0, 60.0, 40.0]
    assert len(store) == 6 and store.trimmed == 0


def test_an_empty_store_gives_n_x_3_and_n_arrays() -> None:
    X, y = PlanningSamples().arrays(0.0)
    assert X.shape == (0, 3) and y.shape == (0,)


def test_at_twice_the_cap_it_keeps_the_planning_window_and_their_order() -> None:
    store = PlanningSamples()
    rows = [(float(i), float(i // 2), i % 2) for i in range(7)]
    dropped = [add(store, x, stamp, vehicle, cap=4) for x, stamp, vehicle in rows]
    assert dropped == [0] * 7
    assert add(store, 7.0, 3.0, 1, cap=4) == 4  # the 8th: 2 x cap
    assert len(store) == 4 and store.trimmed == 4
    X, y = store.arrays(0.0)
    all_X = np.array([(x, 0.0, s) for x, s, _ in [*rows, (7.0, 3.0, 1)]])
    want_X, want_y = planning_samples(all_X, 10.0 * all_X[:, 0], 4)
    np.testing.assert_array_equal(X, want_X)
    np.testing.assert_array_equal(y, want_y)
    # The kept samples keep their vehicle ranks: a later vehicle-0 sample of t = 3 goes first.
    add(store, 8.0, 3.0, 0, cap=4)
    assert store.arrays(0.0)[0][:, 0].tolist()[-3:] == [6.0, 8.0, 7.0]


def test_recovered_samples_are_counted_and_forgotten_once_they_arrive() -> None:
    store = PlanningSamples()
    msg = SampleMsg(x=1.5, y=2.5, value=0.0, noise_variance=0.1, sensor_id="ctd")
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 250
    key = sample_key(msg)
    assert key == (3_000_000_250, 1.5, 2.5, "ctd")
    assert not store.knows(key)
    add_key = store.add(key, 1.5, 2.5, 3.0, 0.0, 0, 100, 1)
    assert add_key == 0 and store.knows(key)
    store.note_recovered(key)
    assert store.recovered == 1
    assert store.take_recovered(key)
    assert not store.take_recovered(key)


def test_an_admitted_sample_is_stored_and_a_rejected_one_is_counted_and_logged() -> None:
    gate = SampleGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map")
    store, log = PlanningSamples(), LogLines()
    msg = SampleMsg(x=10.0, y=20.0, value=1.5, noise_variance=0.1, sensor_id="ctd")
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = "map", 5, 250_000_000
    assert admit_sample(gate, store, msg, sample_key(msg), 0, 5.25, 100, 1, log) == 5.25
    assert len(store) == 1 and store.knows(sample_key(msg)) and log.lines == []
    assert admit_sample(gate, store, msg, sample_key(msg), 0, 5.25, 100, 1, log) is None
    assert gate.counts["duplicate"] == 1 and len(store) == 1
    assert log.lines[0][0] == "warn" and log.lines[0][1].startswith("rejected sample (duplicate)")


def test_a_trim_is_logged_with_the_cap() -> None:
    gate = SampleGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map")
    store, log = PlanningSamples(), LogLines()
    for i in range(4):
        msg = SampleMsg(x=float(i), y=0.0, value=0.0, noise_variance=0.1)
        msg.header.frame_id, msg.header.stamp.sec = "map", i
        admit_sample(gate, store, msg, sample_key(msg), 0, 10.0, 2, 1, log)
    assert len(store) == 2 and store.trimmed == 2
    assert log.lines == [("info", "kept the newest 2 samples for planning (2 older ones "
                                  "dropped so far; max_planning_samples)")]
