"""The navigation-goal policy (planning.goal_policy), without DDS: replace, retry, cancel."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.goal_policy import GoalPolicy, Send


def arrivals(t0: float, n: int = 3, dt: float = 5.0) -> np.ndarray:
    return t0 + dt * np.arange(1, n + 1)


def sent(policy: GoalPolicy, now: float) -> Send:
    send = policy.poll(now, server_ready=True)
    assert send is not None
    return send


def test_each_plan_is_one_goal_and_a_replan_replaces_it() -> None:
    p = GoalPolicy(retry_period=2.0, max_retries=3)
    assert p.poll(0.0, True) is None  # no plan, nothing to send
    p.new_plan(0, arrivals(0.0), 0.0)
    first = sent(p, 0.0)
    assert first == Send(1, 0, 0, False)
    assert p.poll(0.1, True) is None  # one goal per plan
    p.accepted(1)
    assert p.state == "active"
    p.new_plan(1, arrivals(10.0), 10.0)
    second = sent(p, 10.0)
    assert (second.serial, second.plan_id, second.first_pose) == (2, 1, 0)
    assert p.counts["replaced"] == 1
    # The replaced goal's late end (Nav2 aborts a preempted goal) is no failure.
    p.finished(1, "aborted", 10.2)
    assert p.counts["aborted"] == 0 and p.state == "sending"
    p.accepted(2)
    p.finished(2, "succeeded", 25.0)
    assert p.state == "succeeded" and p.counts["succeeded"] == 1
    assert p.poll(26.0, True) is None


def test_a_held_plan_leaves_the_running_goal_alone() -> None:
    p = GoalPolicy()
    p.new_plan(0, arrivals(0.0), 0.0)
    sent(p, 0.0)
    p.accepted(1)
    for now in np.linspace(0.2, 30.0, 50):  # no new plan: polls send nothing
        assert p.poll(float(now), True) is None
    assert p.counts["sent"] == 1 and p.state == "active"


def test_rejected_and_aborted_goals_are_retried_with_the_poses_ahead() -> None:
    p = GoalPolicy(retry_period=2.0, max_retries=2)
    p.new_plan(0, arrivals(0.0, n=4), 0.0)  # poses at 5, 10, 15, 20
    sent(p, 0.0)
    p.rejected(1, 0.5)
    assert p.counts["rejected"] == 1 and p.state == "retry_pending"
    assert p.poll(2.0, True) is None  # retry_period not over
    retry = sent(p, 6.0)  # the pose at 5 s is past
    assert retry == Send(2, 0, 1, True) and p.counts["retries"] == 1
    p.accepted(2)
    p.finished(2, "aborted", 7.0)
    assert p.counts["aborted"] == 1 and p.state == "retry_pending"
    retry = sent(p, 11.0)
    assert retry.first_pose == 2 and p.counts["retries"] == 2
    p.accepted(3)
    p.finished(3, "canceled", 12.0)  # canceled by someone else: a failure too
    assert p.counts["canceled"] == 1 and p.state == "failed"  # 2 retries used
    assert p.poll(20.0, True) is None
    # A new plan resets the retries.
    p.new_plan(1, arrivals(20.0), 20.0)
    assert sent(p, 20.0).plan_id == 1


def test_absent_server_counts_once_per_plan_and_the_plan_waits() -> None:
    p = GoalPolicy(retry_period=1.0)
    p.new_plan(0, arrivals(0.0, n=4), 0.0)
    for now in (0.0, 0.5, 1.0, 2.0, 3.0):
        assert p.poll(now, server_ready=False) is None
    assert p.counts["server_absent"] == 1 and p.state == "waiting_for_server"
    late = sent(p, 6.0)  # the server came: only the poses ahead
    assert late.first_pose == 1 and late.retry and p.counts["retries"] == 0
    # A plan whose poses are all past is dropped.
    p.new_plan(1, arrivals(10.0, n=2), 10.0)
    assert p.poll(10.0, False) is None
    assert p.poll(25.0, False) is None
    assert p.counts["expired"] == 1 and p.state == "expired"
    assert p.counts["server_absent"] == 2


def test_a_vanishing_server_is_counted_and_the_plan_resent() -> None:
    p = GoalPolicy(retry_period=1.0)
    p.new_plan(0, arrivals(0.0, n=4), 0.0)
    sent(p, 0.0)
    p.accepted(1)
    assert p.poll(3.0, server_ready=False) is None
    assert p.counts["server_lost"] == 1 and p.state == "retry_pending"
    assert p.poll(3.5, False) is None
    assert p.counts["server_absent"] == 0  # lost, not absent
    assert sent(p, 6.0).first_pose == 1


def test_mission_end_cancels_the_running_goal_and_sends_no_more() -> None:
    p = GoalPolicy()
    p.new_plan(0, arrivals(0.0), 0.0)
    sent(p, 0.0)
    p.accepted(1)
    assert p.end_mission() == 1
    assert p.counts["canceled_at_mission_end"] == 1 and p.state == "canceled"
    p.finished(1, "canceled", 1.0)
    assert p.counts["canceled"] == 0  # our own cancel is no failure
    p.new_plan(1, arrivals(10.0), 10.0)
    assert p.poll(10.0, True) is None
    assert GoalPolicy().end_mission() is None  # nothing running


def test_feedback_of_the_current_goal_only() -> None:
    p = GoalPolicy()
    p.new_plan(0, arrivals(0.0), 0.0)
    sent(p, 0.0)
    p.accepted(1)
    assert p.on_feedback(1, {"poses_remaining": 2.0, "distance_remaining": 40.0})
    p.new_plan(1, arrivals(10.0), 10.0)
    sent(p, 10.0)
    assert not p.on_feedback(1, {"poses_remaining": 1.0})
    assert p.feedback == {}
    d = p.diagnostics()
    assert d["goals_sent"] == 2 and d["goal_state"] == "sending" and d["goal_plan"] == 1


def test_bad_settings_and_inputs_say_what_was_expected() -> None:
    with pytest.raises(InvalidInputError, match="retry_period must be positive"):
        GoalPolicy(retry_period=0.0)
    with pytest.raises(InvalidInputError, match="max_retries must be >= 0"):
        GoalPolicy(max_retries=-1)
    p = GoalPolicy()
    with pytest.raises(InvalidInputError, match="at least one pose"):
        p.new_plan(0, np.zeros(0), 0.0)
    with pytest.raises(InvalidInputError, match="outcome must be"):
        p.finished(1, "exploded", 0.0)
