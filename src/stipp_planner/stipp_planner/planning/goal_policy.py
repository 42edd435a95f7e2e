"""What the planner does with a vehicle's navigation goal: send, replace, retry, cancel.

Receding-horizon replanning (Booth & Carpin, Algorithm 1: every replanning interval a new plan
from the vehicle's current position) meets a vehicle that follows a plan through a navigation
action (Nav2's ``NavigateThroughPoses`` or ``FollowWaypoints``). This pure object holds the
decisions; :mod:`stipp_planner.nodes.nav2_goal_sender` only wires it to an rclpy
``ActionClient``. Times are ROS times [s] of the node's clock.

The policy (``docs/nav2.md``):

* Each plan is one goal. A new plan replaces the running goal (sent as a new goal: Nav2's
  navigators preempt the running one; its late result is counted as ``replaced``, not as a
  failure). A held plan (no new plan) leaves the running goal alone.
* A goal that the server rejects, aborts or cancels (not stipp), and a running goal whose
  server goes away (``server_lost``), is retried after ``retry_period`` with the poses of its
  plan still ahead in time, at most ``max_retries`` times per plan; a new plan resets the count.
* No server when a plan is ready (``server_absent``, counted once per plan): the plan waits,
  checked every ``retry_period``, until a server appears (then it is sent with its poses still
  ahead), a newer plan replaces it, or all its poses lie in the past (``expired``).
* The end of the mission cancels the running goal and sends nothing more.

Planning never waits on any of this: the node plans on its own schedule and hands each plan
over with :meth:`GoalPolicy.new_plan`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = ["GOAL_COUNTERS", "GoalPolicy", "Send"]

#: Counters the policy keeps (all start at 0), reported on ``/diagnostics``.
GOAL_COUNTERS = ("sent", "accepted", "rejected", "aborted", "canceled", "succeeded",
                 "replaced", "retries", "server_absent", "server_lost", "expired",
                 "canceled_at_mission_end")


@dataclasses.dataclass(frozen=True)
class Send:
    """Send a goal now.

    Attributes:
        serial: The goal's number (1, 2, ...), to match its responses with.
        plan_id: The plan it carries (the replanning index ``k``).
        first_pose: Index of the plan's first pose to send (0 for a new plan; later on a
            retry, whose past poses are dropped).
        retry: Whether this is a retry of a plan already sent or waiting.
    """

    serial: int
    plan_id: int
    first_pose: int
    retry: bool


@dataclasses.dataclass
class _Plan:
    plan_id: int
    arrivals: np.ndarray  # (n,) planned arrival time of each pose, ROS time [s]
    attempts: int = 0     # goals sent for this plan
    failures: int = 0     # of them that failed (rejected / aborted / canceled / lost)


class GoalPolicy:
    """The goal decisions of one planner and one vehicle (see the module docstring).

    Args:
        retry_period: Wait before a retry, and between checks for an absent server [s].
        max_retries: Retries of one plan after failures (0: never retry).

    Raises:
        InvalidInputError: If ``retry_period`` is not positive and finite or ``max_retries``
            is negative.
    """

    def __init__(self, retry_period: float = 2.0, max_retries: int = 3) -> None:
        if not (math.isfinite(retry_period) and retry_period > 0.0):
            raise InvalidInputError(
                f"retry_period must be positive and finite [s], got {retry_period!r}")
        if max_retries < 0:
            raise InvalidInputError(f"max_retries must be >= 0, got {max_retries!r}")
        self.retry_period = float(retry_period)
        self.max_retries = int(max_retries)
        self.counts: dict[str, int] = dict.fromkeys(GOAL_COUNTERS, 0)
        #: none | waiting_for_server | sending | active | retry_pending | succeeded | failed |
        #: expired | canceled (mission end)
        self.state = "none"
        self.last_outcome = ""
        self.current: int | None = None  # serial of the goal that counts
        self.current_plan: int | None = None
        self.feedback: dict[str, float] = {}
        self._plan: _Plan | None = None
        self._pending = False      # the plan waits to be sent
        self._next_try = -math.inf
        self._serial = 0
        self._absent_counted = False
        self._ended = False

    # Plans ---------------------------------------------------------------------------

    def new_plan(self, plan_id: int, arrivals: np.ndarray, now: float) -> None:
        """A new plan replaces whatever was running or waiting; it is sent at the next poll.

        Args:
            plan_id: The replanning index ``k``.
            arrivals: ``(n,)`` planned arrival time of each pose [s], n >= 1.
            now: Current time [s].

        Raises:
            InvalidInputError: If ``arrivals`` is empty.
        """
        a = np.asarray(arrivals, dtype=float).reshape(-1)
        if a.shape[0] == 0:
            raise InvalidInputError("a goal needs at least one pose, got an empty plan")
        if self._ended:
            return
        self._plan = _Plan(plan_id, a)
        self._pending, self._next_try, self._absent_counted = True, now, False

    def poll(self, now: float, server_ready: bool) -> Send | None:
        """What to do now: a goal to send, or None.

        Args:
            now: Current time [s].
            server_ready: Whether the action server is there.
        """
        if self._ended or self._plan is None:
            return None
        if not self._pending:
            if self.state in ("sending", "active") and not server_ready:
                self.counts["server_lost"] += 1
                self.last_outcome = "server_lost"
                self._failed(now)
            return None
        if now < self._next_try:
            return None
        plan = self._plan
        first = 0
        if plan.attempts or self._absent_counted or not server_ready:
            # A retry or a late send: only the poses still ahead.
            ahead = np.nonzero(plan.arrivals > now)[0]
            if ahead.shape[0] == 0:
                self.counts["expired"] += 1
                self.state, self._pending = "expired", False
                return None
            first = int(ahead[0])
        if not server_ready:
            if not self._absent_counted:
                self.counts["server_absent"] += 1
                self._absent_counted = True
            self.state = "waiting_for_server"
            self._next_try = now + self.retry_period
            return None
        retry = plan.attempts > 0 or self._absent_counted
        if plan.attempts > 0:
            self.counts["retries"] += 1
        if self.current is not None and self.state in ("sending", "active"):
            self.counts["replaced"] += 1
        self._serial += 1
        plan.attempts += 1
        self.counts["sent"] += 1
        self.current, self.current_plan = self._serial, plan.plan_id
        self.state, self._pending, self.feedback = "sending", False, {}
        return Send(self._serial, plan.plan_id, first, retry)

    def end_mission(self) -> int | None:
        """The mission is over: nothing more is sent.

        Returns:
            The serial of the goal to cancel (sent and not finished), or None.
        """
        self._ended, self._pending = True, False
        if self.current is not None and self.state in ("sending", "active"):
            self.counts["canceled_at_mission_end"] += 1
            self.state = "canceled"
            return self.current
        return None

    # Responses -------------------------------------------------------------------------

    def accepted(self, serial: int) -> None:
        """The server accepted goal ``serial``."""
        self.counts["accepted"] += 1
        if serial == self.current and self.state == "sending":
            self.state = "active"

    def rejected(self, serial: int, now: float) -> None:
        """The server rejected goal ``serial`` (or the request failed)."""
        self.counts["rejected"] += 1
        if serial == self.current and self.state == "sending":
            self.last_outcome = "rejected"
            self._failed(now)

    def finished(self, serial: int, outcome: str, now: float) -> None:
        """Goal ``serial`` ended with ``outcome``: succeeded | aborted | canceled.

        The late end of a goal that a newer one replaced counts as ``replaced`` only (counted
        when the newer one was sent); the end of the goal canceled at mission end is expected.

        Raises:
            InvalidInputError: If ``outcome`` is not one of the three.
        """
        if outcome not in ("succeeded", "aborted", "canceled"):
            raise InvalidInputError(
                f"outcome must be succeeded | aborted | canceled, got {outcome!r}")
        if serial != self.current or self.state not in ("sending", "active"):
            return
        self.counts[outcome] += 1
        self.last_outcome = outcome
        if outcome == "succeeded":
            self.state = "succeeded"
        else:
            self._failed(now)

    def on_feedback(self, serial: int, values: dict[str, float]) -> bool:
        """Feedback of goal ``serial``; kept if it is the current goal. Returns whether kept."""
        if serial != self.current or self.state not in ("sending", "active"):
            return False
        self.feedback = dict(values)
        return True

    # Internals ------------------------------------------------------------------------

    def _failed(self, now: float) -> None:
        plan = self._plan
        assert plan is not None  # noqa: S101 - a goal implies a plan
        plan.failures += 1
        if plan.failures <= self.max_retries:
            self.state, self._pending = "retry_pending", True
            self._next_try = now + self.retry_period
        else:
            self.state = "failed"

    def diagnostics(self) -> dict[str, str | int | float]:
        """Counters and state for ``/diagnostics`` (keys prefixed ``goal_``)."""
        out: dict[str, str | int | float] = {f"goals_{k}": v for k, v in self.counts.items()}
        out["goal_state"] = self.state
        out["goal_plan"] = -1 if self.current_plan is None else self.current_plan
        out["goal_last_failure"] = self.last_outcome
        for k, v in self.feedback.items():
            out[f"goal_{k}"] = v
        return out
