"""A fleet planner's rank, plans heard and turns (nodes.fleet_link), without DDS."""

from __future__ import annotations

import numpy as np
import pytest
from stipp_testing import LogLines

from stipp_planner.errors import ConfigError
from stipp_planner.nodes.fleet_link import FleetLink

FLEET = ["/robot_0", "/robot_1", "/robot_2"]


def test_a_single_vehicle_has_rank_0_no_turns_and_always_its_turn() -> None:
    link = FleetLink([], "/", "sequential", 30.0, 10.0)
    assert (link.rank, link.turns, link.others()) == (0, None, [])
    assert link.arrivals.arrived(0, 5.0) == 5.0
    log = LogLines()
    assert link.my_turn(3, 30.0, 0.0, log) and log.lines == []
    assert link.plan_heard(1, 10.0, np.zeros((1, 3)), 0.0, log)


def test_a_fleet_that_does_not_name_this_planner_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"fleet \['/robot_0', '/robot_1', '/robot_2'\] does "
                                          r"not name this planner's namespace '/robot_7'"):
        FleetLink(FLEET, "/robot_7", "sequential", 30.0, 10.0)


def test_independent_coordination_has_no_turns() -> None:
    link = FleetLink(FLEET, "/robot_1", "independent", 30.0, 10.0)
    assert link.rank == 1 and link.turns is None
    assert link.others() == [(0, "/robot_0"), (2, "/robot_2")]
    assert link.describe("independent") == ("vehicle 1 of a fleet of 3 (/robot_0 /robot_1 "
                                            "/robot_2), independent coordination")


def test_sequential_turns_wait_for_the_earlier_plans_and_skip_a_silent_vehicle() -> None:
    link = FleetLink(FLEET, "/robot_2", "sequential", 5.0, 10.0)
    assert link.turns is not None and (link.turns.index, link.turns.n) == (2, 3)
    log = LogLines()
    assert not link.my_turn(1, 5.0, 100.0, log)
    assert log.lines == [("info", "t_1: waiting for the plans of /robot_0")]
    assert not link.my_turn(1, 5.0, 101.0, log) and len(log.lines) == 1  # logged once
    assert link.plan_heard(0, 10.0, np.array([[1.0, 2.0, 15.0]]), 102.0, log)
    assert not link.my_turn(1, 5.0, 103.0, log)
    assert log.lines[-1] == ("info", "t_1: waiting for the plans of /robot_1")
    assert link.my_turn(1, 5.0, 108.0, log)  # /robot_1 silent for fleet_turn_timeout
    assert log.lines[-1][0] == "warn" and "no plan of t_1 from /robot_1" in log.lines[-1][1]
    assert link.turns.skipped_total == 1


def test_a_malformed_plan_is_rejected_and_logged() -> None:
    link = FleetLink(FLEET, "/robot_2", "sequential", 5.0, 10.0)
    log = LogLines()
    assert not link.plan_heard(0, 10.0, np.array([[np.nan, 0.0, 15.0]]), 0.0, log)
    assert log.lines == [("warn", "rejected a fleet plan: FleetTurns: the plan of vehicle 0 "
                                  "is not finite")]
