"""The planner's outputs (nodes.plan_outputs) on a real rclpy node, over loopback DDS."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Path
from rclpy.node import Node
from stipp_testing import wait_for

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus
from stipp_planner.nodes.plan_outputs import PlanOutputs

WAYPOINTS = np.array([[110.0, 100.0, 15.0], [110.0, 110.0, 20.0]])


@pytest.fixture
def node() -> Iterator[Node]:
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("plan_outputs_test", namespace="/robot_3", context=context)
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)


def received(node: Node, msg_type: type, topic: str) -> list[object]:
    got: list[object] = []
    node.create_subscription(msg_type, topic, got.append, ros_io.QOS_LATCHED)
    return got


def spin_until(node: Node, got: list[object], n: int = 1) -> None:
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    wait_for(lambda: len(got) >= n, 60.0, f"{n} message(s)",
             spin=lambda: executor.spin_once(timeout_sec=0.1))


def test_a_plan_goes_out_in_ros_time_facing_along_its_legs(node: Node) -> None:
    out = PlanOutputs(node)
    paths = received(node, Path, "/robot_3/waypoints")
    wp = WAYPOINTS.copy()
    path = out.plan(wp, 10.0, 1000.0, "map", (100.0, 100.0))
    assert ros_io.stamp_to_seconds(path.header.stamp) == 1010.0
    assert [ros_io.stamp_to_seconds(p.header.stamp) for p in path.poses] == [1015.0, 1020.0]
    q = path.poses[0].pose.orientation  # the first leg heads along +x
    assert math.isclose(2.0 * math.atan2(q.z, q.w), 0.0, abs_tol=1e-9)
    spin_until(node, paths)
    assert len(paths[0].poses) == 2 and paths[0].header.frame_id == "map"
    np.testing.assert_array_equal(wp, WAYPOINTS)  # the caller's array is not shifted


def test_fleet_plan_only_in_a_fleet_and_a_status_is_published(node: Node) -> None:
    out = PlanOutputs(node)
    out.fleet_plan(WAYPOINTS, 10.0, 1000.0, "map")  # a single vehicle: nothing
    assert out.fleet is None
    plans = received(node, Path, "/robot_3/fleet/plan")
    statuses = received(node, PlannerStatus, "/robot_3/planner/status")
    out.add_fleet(node)
    out.fleet_plan(np.zeros((0, 3)), 20.0, 1000.0, "map")  # no plan: the turn passes on
    out.publish_status(PlannerStatus(replanning_index=2, message="holding"))
    spin_until(node, plans)
    spin_until(node, statuses)
    assert ros_io.stamp_to_seconds(plans[0].header.stamp) == 1020.0 and not plans[0].poses
    assert (statuses[0].replanning_index, statuses[0].message) == (2, "holding")
