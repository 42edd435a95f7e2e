"""FleetTurns: the sequential plan exchange's turn rule, per-turn timeout and pending points."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.fleet_turns import FleetTurns


def plan(t_k: float, n: int = 3, x: float = 0.0) -> np.ndarray:
    return np.array([[x + i, 0.0, t_k + 5.0 * (i + 1)] for i in range(n)])


def test_the_first_vehicle_plans_t0_at_once_and_later_ones_wait_in_order() -> None:
    first = FleetTurns(3, 0, timeout=10.0, interval=10.0)
    assert first.ready(0, wall=0.0).ready
    last = FleetTurns(3, 2, timeout=10.0, interval=10.0)
    v = last.ready(0, wall=0.0)
    assert not v.ready and v.waiting_for == (0,)
    last.received(0, 0.0, plan(0.0), wall=1.0)
    assert last.ready(0, wall=1.5).waiting_for == (1,)
    last.received(1, 0.0, plan(0.0, x=100.0), wall=2.0)
    assert last.ready(0, wall=2.5).ready


def test_later_vehicles_previous_plans_are_waited_for_after_t0() -> None:
    first = FleetTurns(2, 0, timeout=10.0, interval=10.0)
    assert first.ready(0, wall=0.0).ready
    v = first.ready(1, wall=5.0)  # t_1: vehicle 1's plan of t_0 has not arrived yet
    assert not v.ready and v.waiting_for == (1,)
    first.received(1, 0.0, plan(0.0), wall=6.0)
    assert first.ready(1, wall=6.0).ready


def test_per_turn_timeout_counts_from_the_end_of_the_previous_turn() -> None:
    turns = FleetTurns(3, 2, timeout=10.0, interval=10.0)
    assert not turns.ready(0, wall=0.0).ready
    # Vehicle 0 is silent: skipped at 10 s; vehicle 1's turn starts then, so at 15 s it is
    # still waited for although 15 s have passed since the wait began.
    v = turns.ready(0, wall=10.0)
    assert v.skipped == (0,) and v.waiting_for == (1,)
    assert turns.ready(0, wall=15.0).waiting_for == (1,)
    turns.received(1, 0.0, plan(0.0), wall=17.0)
    assert turns.ready(0, wall=17.0).ready
    assert turns.skipped_total == 1 and turns.silent == {0}
    # Silent: not waited for at the next instant; a plan of it makes it a turn again.
    turns.received(1, 10.0, plan(10.0), wall=30.0)
    assert turns.ready(1, wall=30.0).ready
    assert turns.received(0, 10.0, plan(10.0), wall=31.0) is True
    assert turns.silent == set()


def test_pending_points_are_the_headless_others_after_t() -> None:
    turns = FleetTurns(3, 1, timeout=1.0, interval=10.0)
    plans = [plan(10.0, x=0.0), np.zeros((0, 3)), plan(0.0, x=200.0)]
    turns.received(0, 10.0, plans[0], wall=0.0)
    turns.received(2, 0.0, plans[2], wall=0.0)
    # Vehicle 0's three points, then vehicle 2's one after t = 10 (t = 15): vehicle order.
    np.testing.assert_array_equal(turns.pending(10.0), np.vstack([plans[0], plans[2][2:]]))
    assert turns.pending(100.0).shape == (0, 3)


def test_an_older_plan_does_not_replace_a_newer_one() -> None:
    turns = FleetTurns(2, 1, timeout=1.0, interval=10.0)
    turns.received(0, 10.0, plan(10.0), wall=0.0)
    turns.received(0, 0.0, plan(0.0, x=50.0), wall=1.0)
    assert turns.plans[0].t_k == 10.0


def test_bad_input_is_refused_with_the_values() -> None:
    with pytest.raises(InvalidInputError, match="index 2, n 2"):
        FleetTurns(2, 2, timeout=1.0, interval=10.0)
    with pytest.raises(InvalidInputError, match="timeout >= 0"):
        FleetTurns(2, 0, timeout=-1.0, interval=10.0)
    with pytest.raises(InvalidInputError, match="interval > 0"):
        FleetTurns(2, 0, timeout=1.0, interval=0.0)
    turns = FleetTurns(2, 0, timeout=1.0, interval=10.0)
    with pytest.raises(InvalidInputError, match="another of 0 .. 1 than 0"):
        turns.received(0, 0.0, plan(0.0), wall=0.0)
    with pytest.raises(InvalidInputError, match="not finite"):
        turns.received(1, 0.0, np.array([[np.nan, 0.0, 5.0]]), wall=0.0)
