"""The simulated vehicle behind Nav2's actions: ``NavigateThroughPoses`` / ``FollowWaypoints``.

With ``vehicle_input: navigate_through_poses`` (or ``follow_waypoints``) ``field_sim`` serves the
action a Nav2 vehicle would (name ``navigate_through_poses`` / ``follow_waypoints`` in the
vehicle's namespace) instead of following the ``waypoints`` topic, so a simulated survey
exercises what a robot's stack sees (``docs/nav2.md``). An accepted goal's poses go through the
same checks and into the same :class:`~stipp_field_sim.vehicle.Vehicle` as a ``waypoints`` Path
(the vehicle follows them at its speed, arriving at each pose's stamp), so a lockstep survey
gives the same samples either way. The goal counts as the plan of the current sim time.

Like Nav2's navigators: a new goal preempts the running one (aborted), a canceled goal stops
the vehicle where it is, a goal whose poses the simulator rejects is aborted with the reason, and
a goal succeeds once the vehicle has reached its last pose. Feedback is published every
simulator tick: NavigateThroughPoses' current pose, navigation time, estimated time remaining
(to the last pose's stamp), distance and poses remaining; FollowWaypoints' current waypoint.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from nav_msgs.msg import Path
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.task import Future

from stipp_contract import ros_io

__all__ = ["VEHICLE_INPUTS", "VehicleActionServer", "topic_handler", "vehicle_action_servers"]

#: ``vehicle_input`` values: the waypoints topic, or the action served under its Nav2 name.
VEHICLE_INPUTS = ("waypoints", "navigate_through_poses", "follow_waypoints")


@dataclasses.dataclass
class _Goal:
    handle: Any
    n_poses: int
    accepted_t: float
    done: Future
    error: str = ""


class VehicleActionServer:
    """One simulated vehicle's ``NavigateThroughPoses`` or ``FollowWaypoints`` server.

    Args:
        node: The ``field_sim`` node.
        kind: ``navigate_through_poses`` or ``follow_waypoints``.
        name: The action name (relative: in the vehicle's namespace).
        robot: The simulator's vehicle record (``.vehicle``, ``.plan_stamp``).
        follow: The simulator's ``waypoints`` handler, ``follow(robot, path)``.
        sim_time: The simulator's current time [s].
    """

    def __init__(self, node: Node, kind: str, name: str, robot: Any,
                 follow: Callable[[Any, Path], None], sim_time: Callable[[], float]) -> None:
        from nav2_msgs.action import FollowWaypoints, NavigateThroughPoses

        self._node, self._robot, self._follow, self._sim_time = node, robot, follow, sim_time
        self._type = NavigateThroughPoses if kind == "navigate_through_poses" else FollowWaypoints
        self.kind, self.name = kind, name
        self.counts = {"goals_received": 0, "goals_preempted": 0, "goals_aborted": 0,
                       "goals_canceled": 0, "goals_succeeded": 0}
        self._active: _Goal | None = None
        self._goals: dict[bytes, _Goal] = {}
        self._server = ActionServer(
            node, self._type, name, execute_callback=self._execute,
            goal_callback=self._on_goal, handle_accepted_callback=self._on_accepted,
            cancel_callback=lambda _h: CancelResponse.ACCEPT)

    def _on_goal(self, request: Any) -> GoalResponse:
        self.counts["goals_received"] += 1
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle: Any) -> None:
        poses = list(handle.request.poses)
        goal = _Goal(handle, len(poses), self._sim_time(), Future())
        self._goals[bytes(handle.goal_id.uuid)] = goal
        old, self._active = self._active, None
        if old is not None and not old.done.done():
            self.counts["goals_preempted"] += 1
            old.done.set_result(("aborted", "preempted by a newer goal"))
        path = Path()
        path.header.stamp = ros_io.seconds_to_stamp(self._sim_time())
        path.header.frame_id = poses[0].header.frame_id if poses else ""
        path.poses = poses
        before = (self._robot.plan_stamp, self._robot.vehicle.waypoints.tolist()
                  if self._robot.vehicle is not None else None)
        self._follow(self._robot, path)
        after = (self._robot.plan_stamp, self._robot.vehicle.waypoints.tolist()
                 if self._robot.vehicle is not None else None)
        if not poses or after == before:
            goal.done.set_result(("aborted", "the simulator rejected the poses (see its log)"))
        else:
            self._active = goal
        handle.execute()

    async def _execute(self, handle: Any) -> Any:
        goal = self._goals[bytes(handle.goal_id.uuid)]
        outcome, error = await goal.done
        del self._goals[bytes(handle.goal_id.uuid)]
        result = self._type.Result()
        result.error_msg = error
        if outcome == "succeeded":
            self.counts["goals_succeeded"] += 1
            handle.succeed()
        elif outcome == "canceled":
            self.counts["goals_canceled"] += 1
            handle.canceled()
        else:
            self.counts["goals_aborted"] += 1
            result.error_code = getattr(self._type.Result, "UNKNOWN", 1)
            handle.abort()
        return result

    def step(self) -> None:
        """Once per simulator tick: cancel, finish or give feedback on the running goal."""
        goal, vehicle = self._active, self._robot.vehicle
        if goal is None or vehicle is None or goal.done.done():
            return
        if goal.handle.is_cancel_requested:
            vehicle.set_waypoints(np.zeros((0, 3)))  # stop where it is
            self._active = None
            goal.done.set_result(("canceled", ""))
            return
        queue = vehicle.waypoints
        if queue.shape[0] == 0:
            self._active = None
            goal.done.set_result(("succeeded", ""))
            return
        fb = self._type.Feedback()
        if hasattr(fb, "number_of_poses_remaining"):
            pts = np.vstack([[vehicle.x, vehicle.y], queue[:, :2]])
            fb.current_pose = ros_io.pose_msg(vehicle.x, vehicle.y, vehicle.t,
                                              self._node.get_parameter("frame_id").value)
            fb.navigation_time = _duration(vehicle.t - goal.accepted_t)
            fb.estimated_time_remaining = _duration(float(queue[-1, 2]) - vehicle.t)
            fb.distance_remaining = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
            fb.number_of_poses_remaining = int(queue.shape[0])
        else:
            fb.current_waypoint = max(goal.n_poses - int(queue.shape[0]), 0)
        goal.handle.publish_feedback(fb)

    def diagnostics(self) -> dict[str, int]:
        """Goal counters for ``/diagnostics``."""
        return dict(self.counts)


def _duration(seconds: float) -> Any:
    from builtin_interfaces.msg import Duration

    s = max(float(seconds), 0.0) if math.isfinite(seconds) else 0.0
    return Duration(sec=int(s), nanosec=int(round((s - int(s)) * 1e9)) % 1_000_000_000)


def topic_handler(vehicle_input: str, on_path: Callable[..., None]) -> Callable[..., None]:
    """The ``waypoints`` callback: ``on_path``, or a no-op when the vehicle follows goals.

    Raises:
        ValueError: If ``vehicle_input`` is not one of :data:`VEHICLE_INPUTS`.
    """
    if vehicle_input not in VEHICLE_INPUTS:
        raise ValueError(f"vehicle_input must be one of {list(VEHICLE_INPUTS)}, got "
                         f"{vehicle_input!r}")
    return on_path if vehicle_input == "waypoints" else (lambda *_: None)


def vehicle_action_servers(node: Node, vehicle_input: str, robots: list[Any],
                           follow: Callable[[Any, Path], None],
                           sim_time: Callable[[], float]) -> list[VehicleActionServer]:
    """One server per vehicle (in its namespace) for an action ``vehicle_input``; else none."""
    if vehicle_input == "waypoints":
        return []
    servers = [VehicleActionServer(node, vehicle_input, robot.topic(vehicle_input), robot,
                                   follow, sim_time) for robot in robots]
    node.get_logger().info(f"vehicles follow {vehicle_input} goals (not the waypoints topic)")
    return servers
