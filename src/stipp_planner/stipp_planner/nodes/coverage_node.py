"""The ``coverage`` node: circle / lemniscate / lawnmower baselines as a waypoint source.

Booth & Carpin, Sec. "Experimental setting" and Fig. 2: the coverage baselines get a path budget
and an observation budget equal to the median of the informed planners' (paper: 21
observations over 1,610 map units), on a circle in the synthetic environment and a lemniscate
in the ocean; a lawnmower is the textbook survey. The pattern comes from
:mod:`stipp_planner.planning.coverage`, through
:class:`~stipp_planner.planning.planners.CoveragePlanner`.

Same topics and protocol as ``planner`` (``docs/graph.md``): at every replanning instant
``t_k`` (survey time), once a pose stamped ``>= t_k`` arrived, it publishes the pattern's
waypoints still ahead on ``waypoints`` (header.stamp = ``t_k``), the next one on ``goal_pose``
and a ``planner/status``. The pattern starts at its first waypoint at ``t = 0``: start the
vehicle there (the node logs the position, and warns if the vehicle is elsewhere).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_msgs.msg import PlannerStatus
from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.nodes.common import (
    ConfigPublisher,
    diagnostic_array,
    parameter_values,
)
from stipp_planner.nodes.world_land import land_mask, planning_water
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import COVERAGE_PATTERNS
from stipp_planner.planning.planners import CoveragePlanner
from stipp_planner.planning.receding_horizon import SurveyState, check_waypoints
from stipp_planner.planning.replan_scheduler import instant_index

__all__ = ["CoverageNode", "build_pattern", "coverage_defaults", "main"]

_EPS = 1e-6


#: Parameters: name -> (default, description, low, high).
_PARAMS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "pattern": ("circle", "coverage pattern: circle | lemniscate | lawnmower", None, None),
    "frame_id": ("map", "map frame of poses and the plan", None, None),
    "bounds": ([0.0, 500.0, 0.0, 500.0], "survey domain [xmin, xmax, ymin, ymax] [map units]",
               None, None),
    "mission_start": (0.0, "ROS time of survey time 0 [s]", 0.0, 1e12),
    "t_max": (100.0, "mission end, survey time [s] (paper: 100)", 1e-6, 1e12),
    "sampling_interval": (5.0, "time between waypoints / samples [s] (paper: 5)", 1e-6, 1e9),
    "replanning_interval": (10.0, "time between two publications of the remaining pattern "
                            "[s] (paper: 10)", 1e-6, 1e9),
    "max_speed": (20.0, "vehicle speed limit [map units / s] (paper: 20)", 1e-9, 1e12),
    "coverage_observations": (21, "observation budget (paper: 21)", 2, 100_000_000),
    "coverage_path_length": (1610.0, "path-length budget [map units] (paper: 1,610)",
                             1e-9, 1e12),
    "land_mask": ("", "land the pattern is routed around: '' (none) | "
                  "'netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]' (a user's raster)", None, None),
}


def coverage_defaults() -> dict[str, Any]:
    """Default value of every coverage node parameter."""
    return {name: spec[0] for name, spec in _PARAMS.items()}


def build_pattern(values: dict[str, Any]) -> CoveragePlanner:
    """The coverage planner a set of node parameter values describes.

    Args:
        values: Parameter name -> value of the coverage node.

    Returns:
        The planner with its whole survey laid out.

    Raises:
        ConfigError: If a value is invalid or the budget is infeasible at the vehicle's speed.
    """
    if values["pattern"] not in COVERAGE_PATTERNS:
        raise ConfigError(
            f"pattern must be one of {list(COVERAGE_PATTERNS)}, got {values['pattern']!r}"
        )
    b = list(values["bounds"])
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[0] >= b[1] or b[2] >= b[3]:
        raise ConfigError(f"bounds must be [xmin, xmax, ymin, ymax] with min < max, got {b}")
    config = PlannerConfig(
        max_speed=values["max_speed"], sampling_interval=values["sampling_interval"],
        replanning_interval=values["replanning_interval"], t_max=values["t_max"],
        coverage_observations=values["coverage_observations"],
        coverage_path_length=values["coverage_path_length"],
    )
    try:
        water = None
        if values.get("land_mask"):
            water = planning_water(land_mask(values["land_mask"]), config.step_length)
        return CoveragePlanner.from_budget(values["pattern"], (b[0], b[1], b[2], b[3]), config,
                                           is_valid=water)
    except InvalidInputError as exc:
        raise ConfigError(str(exc)) from exc


class CoverageNode(Node):
    """Fixed-pattern waypoint source (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("coverage", **kwargs)
        for name, (default, desc, low, high) in _PARAMS.items():
            ros_io.declare(self, name, default, desc, low, high)
        self._source = build_pattern(self._values())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._pose: tuple[float, float, float] | None = None
        self._k = -1
        self._done = False
        self._warned_start = False
        self._rejected_poses = 0
        self._pub_path = self.create_publisher(Path, ros_io.TOPIC_WAYPOINTS, ros_io.QOS_LATCHED)
        self._pub_goal = self.create_publisher(PoseStamped, ros_io.TOPIC_GOAL,
                                               ros_io.QOS_LATCHED)
        self._pub_status = self.create_publisher(PlannerStatus, ros_io.TOPIC_STATUS,
                                                 ros_io.QOS_LATCHED)
        from diagnostic_msgs.msg import DiagnosticArray

        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        ConfigPublisher(self, planner_param="pattern").publish()
        self._guard = CallbackGuard(self.get_logger())  # every callback inside the boundary
        ros_io.robot_subscription(self, PoseStamped, ros_io.TOPIC_POSE,
                                  self._guard.wrap("pose", self._on_pose),
                                  ros_io.QOS_POSE_SUBSCRIPTION)
        self.create_timer(0.05, self._guard.wrap("tick", self._tick), clock=self._wall)
        self.create_timer(1.0, self._guard.wrap("diagnostics", self._publish_diagnostics),
                          clock=self._wall)
        x0, y0 = self._source.start
        self.get_logger().info(
            f"coverage {self._source.name}: {self._source.waypoints.shape[0]} waypoints; start "
            f"the vehicle at ({x0:.2f}, {y0:.2f}) at t = {self._source.start_time:g} s"
        )

    def _values(self, changes: list[Parameter] | None = None) -> dict[str, Any]:
        return parameter_values(self, changes)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            source = build_pattern(self._values(params))
        except ConfigError as exc:
            self.get_logger().warn(f"rejected parameter update: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._source = source
        return SetParametersResult(successful=True)

    def _on_pose(self, msg: PoseStamped) -> None:
        x, y = msg.pose.position.x, msg.pose.position.y
        t = ros_io.stamp_to_seconds(msg.header.stamp) - self.get_parameter("mission_start").value
        frame = self.get_parameter("frame_id").value
        if msg.header.frame_id != frame or not (math.isfinite(x) and math.isfinite(y)):
            self._rejected_poses += 1
            self.get_logger().warn(
                f"rejected pose ({x}, {y}) in frame {msg.header.frame_id!r} (expected {frame!r})",
                throttle_duration_sec=5.0,
            )
            return
        self._pose = (x, y, t)

    def _tick(self) -> None:
        if self._done or self._pose is None:
            return
        x, y, t_pose = self._pose
        v = self._values()
        now_t = self.get_clock().now().nanoseconds * 1e-9 - v["mission_start"]
        k = instant_index(max(now_t, t_pose), v["replanning_interval"])
        t_k = k * v["replanning_interval"]
        if k <= self._k or t_pose < t_k - _EPS or now_t < t_k - _EPS:
            return
        if t_k >= v["t_max"] - _EPS:
            self._done = True
            self.get_logger().info(f"mission time t_max = {v['t_max']:g} s reached")
            return
        self._k = k
        b = v["bounds"]
        state = SurveyState(x=x, y=y, t=t_k, samples_X=np.zeros((0, 3)), samples_y=np.zeros(0),
                            path_length=0.0, remaining_distance=math.inf, t_max=v["t_max"],
                            bounds=(b[0], b[1], b[2], b[3]))
        tic = time.perf_counter()
        waypoints = self._source.plan(state)
        wall = time.perf_counter() - tic
        message = f"{waypoints.shape[0]} waypoints of the {self._source.name} pattern"
        try:
            check_waypoints(waypoints, state, v["max_speed"], name=self._source.name)
        except InvalidInputError as exc:
            if not self._warned_start:
                self._warned_start = True
                x0, y0 = self._source.start
                self.get_logger().warn(
                    f"{exc}: the vehicle at ({x:.1f}, {y:.1f}) is off the pattern; start it at "
                    f"({x0:.2f}, {y0:.2f}) to keep the budget"
                )
            message += "; vehicle off the pattern, it will run late"
        status = PlannerStatus()
        status.header.stamp = ros_io.seconds_to_stamp(t_k + v["mission_start"])
        status.header.frame_id = v["frame_id"]
        status.replanning_index = k
        status.planner = self._source.name
        status.planning_wall_time = wall
        status.stop_reason = "budget"
        status.predicted_mean_variance = math.nan
        if waypoints.shape[0] == 0:
            status.message = "pattern complete: no waypoints left"
            ros_io.publish_latest(self._pub_status, status)
            self._done = True
            return
        shifted = waypoints.copy()
        shifted[:, 2] += v["mission_start"]
        self._pub_path.publish(ros_io.waypoints_to_path(shifted, t_k + v["mission_start"],
                                                        v["frame_id"]))
        self._pub_goal.publish(ros_io.pose_msg(*shifted[0], v["frame_id"]))
        status.message = message
        ros_io.publish_latest(self._pub_status, status)

    def _publish_diagnostics(self) -> None:
        name = self.get_fully_qualified_name()
        self._pub_diag.publish(diagnostic_array(
            f"{name}: vehicle/pose", name,
            {"pose_rejected": self._rejected_poses, **self._guard.diagnostics()},
            self.get_clock().now().to_msg(), f"{self._rejected_poses} poses rejected",
        ))


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner coverage``."""
    ros_io.run_or_exit(CoverageNode, "coverage", args)


if __name__ == "__main__":
    main()
