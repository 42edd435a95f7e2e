"""The mapper's GP feed (nodes.gp_feed) on a real GP, gate and store, without DDS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from stipp_testing import LogLines

from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.gp.bounded import BoundedPolicy, BoundedSpatioTemporalGP
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes.accepted_samples import AcceptedSamples
from stipp_planner.nodes.common import SampleGate
from stipp_planner.nodes.gp_feed import GPFeed, sample_arrays

HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
START = 100.0  # mission start [s, ROS time]


def msg(x: float, t: float, value: float = 1.0, noise: float = 0.1) -> SampleMsg:
    m = SampleMsg(x=x, y=50.0, value=value, noise_variance=noise, sensor_id="s")
    m.header.stamp.sec, m.header.stamp.nanosec = int(START + t), 0
    m.header.frame_id = "map"
    return m


def gate(accepted: int) -> SampleGate:
    g = SampleGate(bounds=(0.0, 500.0, 0.0, 500.0), frame_id="map", mission_start=START)
    g.counts["accepted"] = accepted  # the gate admitted them before they were queued
    return g


def test_sample_arrays_are_survey_time_inputs_with_or_without_their_noise() -> None:
    X, y, noise = sample_arrays([msg(1.0, 2.0, 3.0, 0.5), msg(4.0, 5.0)], START, True)  # noqa: N806
    np.testing.assert_array_equal(X, [[1.0, 50.0, 2.0], [4.0, 50.0, 5.0]])
    np.testing.assert_array_equal(y, [3.0, 1.0])
    np.testing.assert_array_equal(noise, [0.5, 0.1])
    assert sample_arrays([msg(1.0, 2.0)], START, False)[2] is None
    X, y, noise = sample_arrays([], START, True)  # noqa: N806
    assert X.shape == (0, 3) and y.shape == (0,) and noise.shape == (0,)


def test_a_piece_goes_into_the_gp_the_store_and_the_statistics() -> None:
    feed, gp, store = GPFeed(512.0, 625), SpatioTemporalGP(HYPER), AcceptedSamples()
    log = LogLines()
    g = gate(3)
    for i in range(3):
        feed.pending.append((msg(10.0 * i, float(i)), 0.0))
    assert feed.feed(gp, g, store, True, 512.0, 625, log)
    assert gp.n_observations == 3 and len(store) == 3 and not feed.pending
    assert feed.pieces == 1 and len(feed.latency) == 3 and len(feed.compute) == 3
    assert feed.newest_stamp == pytest.approx(START + 2.0)
    assert log.lines == [("info", "first samples in the GP (3)")]
    assert not feed.feed(gp, g, store, True, 512.0, 625, log)  # nothing pending: no change
    X, _, _ = store.arrays(START)  # noqa: N806
    np.testing.assert_array_equal(X[:, 2], [0.0, 1.0, 2.0])


def test_samples_the_gp_refuses_are_counted_and_only_they_are_dropped() -> None:
    feed, gp, store = GPFeed(512.0, 625), SpatioTemporalGP(HYPER), AcceptedSamples()
    log = LogLines()
    g = gate(3)
    feed.pending = [(msg(1.0, 1.0), 0.0), (msg(2.0, 1.0, value=math.nan), 0.0),
                    (msg(3.0, 1.0), 0.0)]
    assert feed.feed(gp, g, store, True, 512.0, 625, log)
    assert gp.n_observations == 2 and len(store) == 2
    assert g.counts["gp_refused"] == 1 and g.counts["accepted"] == 2
    assert log.lines[0][0] == "error" and "the GP refused 1 of 3 samples" in log.lines[0][1]


def test_an_exact_gp_at_the_memory_bound_refuses_the_rest_and_says_how_to_fix_it() -> None:
    feed, gp, store = GPFeed(1e-3, 625), SpatioTemporalGP(HYPER), AcceptedSamples()
    log = LogLines()
    g = gate(5)
    feed.pending = [(msg(float(i), 1.0), 0.0) for i in range(5)]
    assert not feed.feed(gp, g, store, True, 1e-3, 625, log)
    assert gp.n_observations == 0 and not feed.pending and len(store) == 0
    assert g.counts["over_memory_bound"] == 5 and g.counts["accepted"] == 0
    assert log.lines[0][0] == "error" and "bounded:=true" in log.lines[0][1]


def test_a_bounded_gp_cut_also_cuts_the_store_and_the_duplicate_memory() -> None:
    policy = BoundedPolicy(epsilon=1e-3, merge_fraction=0.0, max_observations=1500)
    gp = BoundedSpatioTemporalGP(HYPER, policy)
    feed, store, log = GPFeed(512.0, 625), AcceptedSamples(), LogLines()
    g = gate(0)
    for t in (0.0, 1000.0):  # far apart in time: the first falls out of the window
        m = msg(10.0, t)
        assert g.admit(m.x, m.y, START + t, m.value, m.noise_variance, "map",
                       START + t) is None
        feed.pending.append((m, 0.0))
        assert feed.feed(gp, g, store, True, 512.0, 625, log)
    assert gp.t_cut > 0.0
    assert len(store) == 1 and store.arrays(START)[0][0, 2] == 1000.0
    # The first sample's key was forgotten: it is admitted again (and expires in the GP).
    assert g.check(10.0, 50.0, START, 1.0, 0.1, "map", START + 1000.0) is None
