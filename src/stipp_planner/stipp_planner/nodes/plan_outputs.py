"""The planner node's outputs: waypoints, goal_pose, planner/tree, planner/status, fleet/plan.

``docs/graph.md``. Every output is latched (``TRANSIENT_LOCAL``, depth 1), so a late listener
gets the newest, and stamped in ROS time (survey time plus ``mission_start``):

* ``waypoints`` (nav_msgs/Path): header.stamp = ``t_k``, each pose stamped with its planned
  arrival time and facing along the leg that reaches it;
* ``goal_pose`` (PoseStamped): the next waypoint, for a nav2 bt_navigator;
* ``planner/tree`` (MarkerArray): the tree's edges (LINE_LIST) and nodes (POINTS), the chosen
  path and the next goal, ``z = t * tree_z_scale``, coloured by planned time, one hue per
  vehicle of a fleet (:mod:`~stipp_planner.nodes.plan_markers`);
* ``planner/status`` (stipp_msgs/PlannerStatus): one per replanning (and one when it holds);
* ``fleet/plan`` (nav_msgs/Path, a fleet's planners only): this vehicle's plan of ``t_k`` (empty:
  none), for the others (:mod:`~stipp_planner.nodes.fleet_link`).

:class:`PlanOutputs` owns the publishers and turns survey-time waypoints into these messages;
the node decides what goes out when (:func:`~stipp_planner.nodes.plan_job.plan_outcome`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from visualization_msgs.msg import MarkerArray

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus
from stipp_planner.nodes import plan_markers
from stipp_planner.nodes.fleet_link import TOPIC_FLEET_PLAN

__all__ = ["PlanOutputs"]


class PlanOutputs:
    """The planner's latched publishers (see the module docstring).

    Args:
        node: The planner node (its publishers are created on it).
    """

    def __init__(self, node: Any) -> None:
        latched = ros_io.QOS_LATCHED
        self.path = node.create_publisher(Path, ros_io.TOPIC_WAYPOINTS, latched)
        self.goal = node.create_publisher(PoseStamped, ros_io.TOPIC_GOAL, latched)
        self.tree = node.create_publisher(MarkerArray, ros_io.TOPIC_TREE, latched)
        self.status = node.create_publisher(PlannerStatus, ros_io.TOPIC_STATUS, latched)
        self.fleet: Any = None

    def add_fleet(self, node: Any) -> None:
        """A fleet's planner also publishes ``fleet/plan``."""
        self.fleet = node.create_publisher(Path, TOPIC_FLEET_PLAN, ros_io.QOS_LATCHED)

    def plan(self, waypoints: np.ndarray, t_k: float, offset: float, frame_id: str,
             start: tuple[float, float]) -> Any:
        """Publish a plan on ``waypoints`` and return it (the node sends its first pose on).

        Args:
            waypoints: ``n x 3`` (x, y, survey time), n >= 1 (a ``nav_msgs/Path`` in ROS time).
            t_k: Its replanning instant [s, survey time].
            offset: ``mission_start`` [s, ROS time].
            frame_id: The map frame.
            start: The vehicle's position the first leg leaves from [map units].
        """
        shifted = waypoints.copy()
        shifted[:, 2] += offset
        path = ros_io.waypoints_to_path(shifted, t_k + offset, frame_id, start=start)
        self.path.publish(path)
        return path

    def fleet_plan(self, waypoints: np.ndarray, t_k: float, offset: float,
                   frame_id: str) -> None:
        """This vehicle's plan of ``t_k`` (empty: none) on ``fleet/plan``, if in a fleet."""
        if self.fleet is None:
            return
        shifted = np.asarray(waypoints, dtype=float).reshape(-1, 3).copy()
        shifted[:, 2] += offset
        self.fleet.publish(ros_io.waypoints_to_path(shifted, t_k + offset, frame_id))

    def tree_markers(self, tree: Any, waypoints: np.ndarray, frame_id: str, stamp: Any,
                     z_scale: float, rank: int, n_vehicles: int) -> None:
        """The planning tree and the chosen path on ``planner/tree``."""
        self.tree.publish(plan_markers.tree_markers(tree.xyt, tree.parents, waypoints, frame_id,
                                                    stamp, z_scale, rank, n_vehicles))

    def publish_status(self, status: Any) -> None:
        """A ``planner/status`` message, not lost to a live subscriber (ros_io.publish_latest)."""
        ros_io.publish_latest(self.status, status)
