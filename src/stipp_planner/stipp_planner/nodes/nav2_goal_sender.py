"""The planner's navigation-action output: each plan as a Nav2 goal (``output`` parameter).

With ``output: navigate_through_poses`` (or ``follow_waypoints``) the planner sends each plan
as one ``nav2_msgs/action/NavigateThroughPoses`` (``FollowWaypoints``) goal to the action server
``action_name`` (default Nav2's own ``navigate_through_poses`` / ``follow_waypoints``); the
poses are the ``waypoints`` Path's, each stamped with its planned arrival time. ``waypoints``
and ``goal_pose`` are published as always. The decisions (replace, retry, cancel, counters)
are :class:`~stipp_planner.planning.goal_policy.GoalPolicy`'s; this module wires it to an
rclpy ``ActionClient``, adds the goal's state and feedback to ``planner/status`` (republished
with fresh feedback at most once a second) and gives the counters to ``/diagnostics``
(``docs/nav2.md``).
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any

from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from stipp_contract import ros_io
from stipp_planner.errors import ConfigError
from stipp_planner.planning.goal_policy import GoalPolicy, Send

__all__ = ["DEFAULT_ACTION_NAMES", "OUTPUTS", "Nav2GoalSender", "declare_goal_parameters"]

#: ``output`` values -> Nav2's default action server name.
DEFAULT_ACTION_NAMES = {"navigate_through_poses": "navigate_through_poses",
                        "follow_waypoints": "follow_waypoints"}
OUTPUTS = ("topics", *DEFAULT_ACTION_NAMES)
_STATUS_SUCCEEDED, _STATUS_CANCELED, _STATUS_ABORTED = 4, 5, 6  # action_msgs/GoalStatus


def declare_goal_parameters(node: Node) -> None:
    """Declare ``output``, ``action_name``, ``goal_retry_period`` and ``goal_max_retries``."""
    d = ros_io.declare
    d(node, "output", "topics", "where plans go besides the waypoints / goal_pose topics "
      "(always published): topics | navigate_through_poses | follow_waypoints (one Nav2 "
      "action goal per plan)", read_only=True)
    d(node, "action_name", "", "the action server of output; '': Nav2's "
      "navigate_through_poses / follow_waypoints", read_only=True)
    d(node, "goal_retry_period", 2.0, "wait before resending a rejected / aborted / canceled "
      "goal, and between checks for an absent action server [s wall]", 0.01, 1e6)
    d(node, "goal_max_retries", 3, "resends of one plan after its goal failed [-]", 0, 1000)


def _action_type(output: str) -> Any:
    try:
        from nav2_msgs.action import FollowWaypoints, NavigateThroughPoses
    except ImportError as exc:
        raise ConfigError(f"output {output!r} needs the nav2_msgs package (Nav2's, or the "
                          "workspace's src/nav2_msgs): tools/setup.sh builds it") from exc
    return NavigateThroughPoses if output == "navigate_through_poses" else FollowWaypoints


def _seconds(duration: Any) -> float:
    return float(duration.sec) + 1e-9 * float(duration.nanosec)


class Nav2GoalSender:
    """Send the planner's plans as navigation goals (inert with ``output: topics``).

    Args:
        node: The planner node (its parameters are declared by
            :func:`declare_goal_parameters`).
        status_publisher: The ``planner/status`` publisher, for feedback updates.

    Raises:
        ConfigError: If ``output`` is unknown or its action type cannot be imported.
    """

    def __init__(self, node: Node, status_publisher: Any) -> None:
        self._node = node
        self._pub_status = status_publisher
        self.output = node.get_parameter("output").value
        if self.output not in OUTPUTS:
            raise ConfigError(f"output must be one of {list(OUTPUTS)}, got {self.output!r}")
        self.enabled = self.output != "topics"
        self.policy = GoalPolicy(node.get_parameter("goal_retry_period").value,
                                 node.get_parameter("goal_max_retries").value)
        self._handles: dict[int, Any] = {}
        self._plans: dict[int, list[Any]] = {}  # plan id -> its PoseStamped list (latest only)
        self._last_status: Any = None
        self._status_wall = -math.inf
        self._dirty = False
        if not self.enabled:
            self.action_name = ""
            return
        from rclpy.action import ActionClient

        self._type = _action_type(self.output)
        self.action_name = node.get_parameter("action_name").value or \
            DEFAULT_ACTION_NAMES[self.output]
        self._client = ActionClient(node, self._type, self.action_name)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(0.2, self._poll, clock=self._wall)
        node.get_logger().info(
            f"output {self.output}: each plan is a goal to the action server "
            f"{self.action_name} (retry after {self.policy.retry_period:g} s, at most "
            f"{self.policy.max_retries} retries per plan)")

    # The planner's calls ------------------------------------------------------------

    def send_plan(self, k: int, path: Path) -> None:
        """Plan ``k`` (the published ``waypoints``) replaces the running goal."""
        if not self.enabled or not path.poses:
            return
        self.policy.retry_period = self._node.get_parameter("goal_retry_period").value
        self.policy.max_retries = self._node.get_parameter("goal_max_retries").value
        self._plans = {k: list(path.poses)}
        arrivals = [ros_io.stamp_to_seconds(p.header.stamp) for p in path.poses]
        self.policy.new_plan(k, arrivals, self._now())
        self._poll()

    def end_mission(self) -> None:
        """The mission is over: cancel the running goal, send no more."""
        if not self.enabled:
            return
        serial = self.policy.end_mission()
        handle = self._handles.get(serial) if serial is not None else None
        if handle is not None:
            self._node.get_logger().info(f"mission over: canceling goal {serial} on "
                                         f"{self.action_name}")
            handle.cancel_goal_async()
        self._touch()

    def fill(self, status: Any) -> None:
        """Append the goal's state and feedback to a ``PlannerStatus`` about to be published.

        In the message text (``... | vehicle goal active, 3 poses remaining, 84.2 m, 42.1 s
        remaining (goals: ...)``), not in new fields: bags recorded with today's PlannerStatus
        stay readable. The numbers are on ``/diagnostics`` too.
        """
        self._last_status = status
        if self.enabled:
            base = status.message.split(" | vehicle goal ")[0]
            status.message = f"{base} | {self._note()}"

    def _note(self) -> str:
        fb = self.policy.feedback
        note = f"vehicle goal {self.policy.state}"
        if self.policy.current_plan is not None:
            note += f" (plan {self.policy.current_plan})"
        if "poses_remaining" in fb:
            note += f", {fb['poses_remaining']:.0f} poses remaining"
        if "distance_remaining" in fb:
            note += (f", {fb['distance_remaining']:.1f} map units, {fb['time_remaining']:.1f} s "
                     "remaining")
        c = self.policy.counts
        return note + (f"; goals: {c['sent']} sent, {c['rejected']} rejected, {c['aborted']} "
                       f"aborted, {c['canceled']} canceled, {c['server_absent']} waited for the "
                       f"server, {c['server_lost']} lost with it")

    def diagnostics(self) -> dict[str, Any]:
        """Counters and state for ``/diagnostics`` (empty with ``output: topics``)."""
        if not self.enabled:
            return {}
        out: dict[str, Any] = {"goal_output": self.output, "goal_action": self.action_name,
                               "goal_server_ready": str(self._client.server_is_ready()).lower()}
        out.update(self.policy.diagnostics())
        return out

    # Internals ------------------------------------------------------------------------

    def _now(self) -> float:
        return self._node.get_clock().now().nanoseconds * 1e-9

    def _poll(self) -> None:
        before = (self.policy.state, dict(self.policy.counts))
        send = self.policy.poll(self._now(), self._client.server_is_ready())
        if send is not None:
            self._send(send)
        elif self.policy.counts["server_lost"] > before[1]["server_lost"]:
            self._node.get_logger().error(
                f"action server {self.action_name} went away with goal {self.policy.current} "
                f"running; {self._retry_note()}")
        elif self.policy.counts["server_absent"] > before[1]["server_absent"]:
            self._node.get_logger().warn(
                f"no action server {self.action_name}: the plan waits for it"
                f" (checked every {self.policy.retry_period:g} s); planning goes on")
        elif self.policy.counts["expired"] > before[1]["expired"]:
            self._node.get_logger().warn("the waiting plan's poses are all in the past; "
                                         "dropped (the next plan will be sent)")
        if (self.policy.state, self.policy.counts) != before:
            self._touch()
        self._republish()

    def _retry_note(self) -> str:
        if self.policy.state == "retry_pending":
            return f"resending its plan in {self.policy.retry_period:g} s"
        return "no retries left for this plan; waiting for the next plan"

    def _send(self, send: Send) -> None:
        poses = self._plans.get(send.plan_id, [])[send.first_pose:]
        goal = self._type.Goal()
        goal.poses = poses
        serial, n = send.serial, len(poses)
        future = self._client.send_goal_async(
            goal, feedback_callback=lambda fb, s=serial, n=n: self._on_feedback(s, n, fb))
        future.add_done_callback(lambda f, s=serial: self._on_response(s, f))
        self._node.get_logger().info(
            f"goal {serial}: plan {send.plan_id}, {len(poses)} poses to {self.action_name}"
            + (" (retry)" if send.retry else ""))

    def _on_response(self, serial: int, future: Any) -> None:
        now = self._now()
        exc = future.exception()
        handle = None if exc is not None else future.result()
        if handle is None or not handle.accepted:
            self.policy.rejected(serial, now)
            self._node.get_logger().warn(
                f"goal {serial} rejected by {self.action_name}"
                + (f" ({exc})" if exc is not None else "")
                + (f"; {self._retry_note()}" if serial == self.policy.current else ""))
            self._touch()
            return
        self._handles = {s: h for s, h in self._handles.items() if s >= serial - 1}
        self._handles[serial] = handle
        self.policy.accepted(serial)
        handle.get_result_async().add_done_callback(
            lambda f, s=serial: self._on_result(s, f))
        self._touch()

    def _on_result(self, serial: int, future: Any) -> None:
        result = future.result()
        status = getattr(result, "status", None)
        outcome = {_STATUS_SUCCEEDED: "succeeded", _STATUS_CANCELED: "canceled",
                   _STATUS_ABORTED: "aborted"}.get(status, "aborted")
        current = serial == self.policy.current and self.policy.state == "active"
        self.policy.finished(serial, outcome, self._now())
        if current and outcome != "succeeded":
            err = getattr(getattr(result, "result", None), "error_msg", "")
            self._node.get_logger().warn(
                f"goal {serial} {outcome} by {self.action_name}"
                + (f" ({err})" if err else "") + f"; {self._retry_note()}")
        elif current:
            missed = getattr(getattr(result, "result", None), "missed_waypoints", [])
            self._node.get_logger().info(
                f"goal {serial} succeeded" + (f", {len(missed)} waypoints missed"
                                              if missed else ""))
        self._touch()

    def _on_feedback(self, serial: int, n_poses: int, msg: Any) -> None:
        fb = msg.feedback
        if hasattr(fb, "number_of_poses_remaining"):
            values = {"poses_remaining": float(fb.number_of_poses_remaining),
                      "distance_remaining": float(fb.distance_remaining),
                      "time_remaining": _seconds(fb.estimated_time_remaining)}
        else:  # FollowWaypoints: only the current waypoint
            values = {"poses_remaining": float(max(n_poses - int(fb.current_waypoint), 0)),
                      "current_waypoint": float(fb.current_waypoint)}
        if self.policy.on_feedback(serial, values):
            self._touch()

    def _touch(self) -> None:
        self._dirty = True

    def _republish(self) -> None:
        """The last planner/status again with fresh goal fields (at most once a second)."""
        wall = time.monotonic()
        if not self._dirty or self._last_status is None or wall - self._status_wall < 1.0:
            return
        self._dirty, self._status_wall = False, wall
        status = copy.deepcopy(self._last_status)
        self.fill(status)
        ros_io.publish_latest(self._pub_status, status)
