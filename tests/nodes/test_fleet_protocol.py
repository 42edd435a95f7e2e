"""The planner's protocol with other planners (nodes.fleet_protocol), without DDS."""

from __future__ import annotations

import math

import pytest
from stipp_testing import LogLines

from stipp_planner.nodes.fleet_protocol import FleetArrivals, PlannerClaims, fleet_separation

TOPIC = "/robot_0/waypoints"


def test_the_separation_is_the_parameter_or_five_percent_of_the_shorter_side() -> None:
    assert fleet_separation(12.5, (0.0, 500.0, 0.0, 200.0)) == 12.5
    assert fleet_separation(0.0, (0.0, 500.0, 0.0, 200.0)) == 0.0
    assert fleet_separation(-1.0, (0.0, 500.0, 0.0, 200.0)) == pytest.approx(10.0)


def test_one_publisher_is_no_rival() -> None:
    claims = PlannerClaims((100, "me"))
    claims.heard(claims.message)
    assert claims.message == "100 me"
    assert claims.verdict(TOPIC, ["/robot_0/planner"]) == ("", False)


def test_the_planner_that_started_later_stands_by() -> None:
    late, early = PlannerClaims((200, "late")), PlannerClaims((100, "early"))
    for c in (late, early):
        c.heard("200 late")
        c.heard("100 early")
    publishers = ["/robot_0/planner_b", "/robot_0/planner"]
    rivals, standby = late.verdict(TOPIC, publishers)
    assert standby
    assert rivals == ("2 publishers on /robot_0/waypoints (/robot_0/planner, "
                      "/robot_0/planner_b): one planner per vehicle; this planner stands by "
                      "(another planner started first)")
    rivals, standby = early.verdict(TOPIC, publishers)
    assert not standby and rivals.endswith("; this planner keeps publishing (it started first)")


def test_a_rival_without_a_claim_is_reported_and_nobody_stands_by() -> None:
    claims = PlannerClaims((100, "me"))
    rivals, standby = claims.verdict(TOPIC, ["/a/nav", "/robot_0/planner"])
    assert not standby and rivals.endswith("one planner per vehicle")


def test_claims_of_gone_rivals_are_forgotten_when_the_topic_has_one_publisher_again() -> None:
    claims = PlannerClaims((200, "me"))
    claims.heard("100 gone")
    assert claims.verdict(TOPIC, ["/x/a", "/x/b"])[1]
    assert claims.verdict(TOPIC, ["/x/a"]) == ("", False)
    assert not claims.verdict(TOPIC, ["/x/a", "/x/b"])[1]  # the old claim is no more


@pytest.mark.parametrize("data", ["", "100", "x me", "1 2 3"])
def test_a_malformed_claim_raises_value_error(data: str) -> None:
    with pytest.raises(ValueError):
        PlannerClaims((1, "me")).heard(data)


def test_a_single_vehicle_completes_every_instant_a_fleet_when_all_sampled_it() -> None:
    assert FleetArrivals(0).arrived(0, 7.0) == 7.0
    fleet = FleetArrivals(2)
    assert fleet.arrived(0, 5.0) == -math.inf
    assert fleet.arrived(1, 3.0) == 3.0
    assert fleet.arrived(1, 10.0) == 5.0
    assert fleet.arrived(0, 4.0) == 5.0  # an older sample moves nothing back
    assert fleet.arrived(2, 99.0) == 5.0  # an unknown vehicle completes nothing
    assert fleet.arrived(0, 12.0) == 10.0


def test_a_check_logs_rivals_once_and_their_end_and_keeps_the_standby() -> None:
    claims, log = PlannerClaims((200, "me")), LogLines()
    assert not claims.check("/waypoints", ["/a/planner"], log) and log.lines == []
    claims.heard("100 older")  # heard after: one publisher forgets the others' claims
    assert claims.check("/waypoints", ["/a/planner", "/b/planner"], log)
    assert claims.standby and claims.rivals.startswith("2 publishers on /waypoints")
    assert log.lines == [("error", claims.rivals)]
    assert not claims.check("/waypoints", ["/a/planner", "/b/planner"], log)  # no news
    assert len(log.lines) == 1
    assert claims.check("/waypoints", ["/a/planner"], log)
    assert (claims.rivals, claims.standby) == ("", False)
    assert log.lines[-1] == ("info", "/waypoints has one publisher again (this planner)")
