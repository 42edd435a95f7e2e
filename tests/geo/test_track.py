"""Interpolation of the track at a reading's time; no pairing with a stale position."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.geo.track import PendingReadings, Track


def straight_track(max_gap: float = 1.0) -> Track:
    tr = Track(max_gap=max_gap)
    for t in np.arange(0.0, 10.01, 0.5):  # x = 2 t, y = 10 - t
        tr.add(100.0 + t, 2.0 * t, 10.0 - t)
    return tr


@pytest.mark.parametrize("t", [0.0, 0.25, 3.3, 7.77, 10.0])
def test_interpolation_on_a_straight_track(t: float) -> None:
    x, y = straight_track().position_at(100.0 + t)
    assert x == pytest.approx(2.0 * t, abs=1e-9) and y == pytest.approx(10.0 - t, abs=1e-9)


def test_interpolation_between_turning_positions_is_linear_in_time() -> None:
    tr = Track(max_gap=5.0)
    tr.add(0.0, 0.0, 0.0)
    tr.add(4.0, 4.0, 0.0)
    tr.add(6.0, 4.0, 6.0)
    assert tr.position_at(1.0) == pytest.approx((1.0, 0.0))
    assert tr.position_at(5.5) == pytest.approx((4.0, 4.5))


def test_a_reading_after_the_newest_position_waits_then_has_none() -> None:
    tr = straight_track(max_gap=1.0)
    assert tr.position_at(110.5) == "wait"
    assert tr.position_at(111.5) == "no_position"


def test_no_position_across_a_gap_or_before_the_track() -> None:
    tr = Track(max_gap=1.0)
    tr.add(0.0, 0.0, 0.0)
    tr.add(5.0, 5.0, 0.0)  # a 5 s outage
    assert tr.position_at(2.5) == "no_position"
    assert tr.position_at(0.5) == "no_position"  # the next position is 4.5 s away
    assert tr.position_at(-0.5) == "no_position"
    assert Track(max_gap=1.0).position_at(0.0) == "no_position"


def test_older_or_non_finite_positions_are_refused() -> None:
    tr = Track(max_gap=1.0)
    assert tr.add(1.0, 0.0, 0.0)
    assert not tr.add(0.5, 0.0, 0.0)
    assert not tr.add(2.0, float("nan"), 0.0)
    assert tr.newest == 1.0


def test_pending_readings_are_paired_when_the_next_position_arrives() -> None:
    tr = Track(max_gap=1.0)
    tr.add(0.0, 0.0, 0.0)
    pend = PendingReadings()
    pend.offer(0.4, "a")
    paired, rejected = pend.release(tr, now=0.5)
    assert paired == [] and rejected == [] and len(pend) == 1
    tr.add(0.8, 8.0, 0.0)
    paired, rejected = pend.release(tr, now=0.9)
    assert paired == [("a", pytest.approx((4.0, 0.0)))] and rejected == []


def test_pending_readings_time_out_when_positions_stop() -> None:
    tr = Track(max_gap=1.0)
    tr.add(0.0, 0.0, 0.0)
    pend = PendingReadings()
    pend.offer(0.5, "late")
    paired, rejected = pend.release(tr, now=2.4)  # within max_gap + in_flight: still waits
    assert paired == [] and rejected == [] and len(pend) == 1
    paired, rejected = pend.release(tr, now=2.6)
    assert paired == [] and rejected == [("late", "no_position")]


def test_a_late_position_still_pairs_a_waiting_reading() -> None:
    tr = Track(max_gap=1.0)
    tr.add(0.0, 0.0, 0.0)
    pend = PendingReadings()
    pend.offer(0.5, "r")
    assert pend.release(tr, now=1.8) == ([], [])  # the position of t = 1.0 is in flight
    tr.add(1.0, 10.0, 0.0)
    paired, rejected = pend.release(tr, now=1.9)
    assert paired == [("r", pytest.approx((5.0, 0.0)))] and rejected == []
