"""A stand-in robot for the README's "On a robot" test: what a vehicle's drivers publish.

Publishes ``vehicle/pose`` (PoseStamped) at 5 Hz and ``samples`` (stipp_msgs/Sample) every 2 s,
both with wall-clock stamps (ROS time, no ``/clock``) and the QoS a driver would use: the ROS
default (reliable, volatile, depth 10) or sensor data (best effort). It drives toward the newest
``goal_pose`` at ``--speed``. SIGUSR1 stops the samples (a dead sensor); the poses go on.

Usage: ``python stand_in_robot.py --ns NS [--qos default|sensor] [--speed 20] [--x 250 --y 250]``
"""

from __future__ import annotations

import argparse
import math
import signal

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.qos import qos_profile_sensor_data

from stipp_msgs.msg import Sample


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ns", required=True)
    parser.add_argument("--qos", choices=("default", "sensor"), default="default")
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--x", type=float, default=250.0)
    parser.add_argument("--y", type=float, default=250.0)
    args = parser.parse_args()
    rclpy.init(args=["--ros-args", "-r", f"__ns:=/{args.ns}"])
    node = rclpy.create_node("stand_in_robot")
    qos = qos_profile_sensor_data if args.qos == "sensor" else 10
    pub_pose = node.create_publisher(PoseStamped, "vehicle/pose", qos)
    pub_sample = node.create_publisher(Sample, "samples", qos)
    state = {"x": args.x, "y": args.y, "goal": None, "sampling": True, "first": True}

    def on_goal(msg: PoseStamped) -> None:
        state["goal"] = (msg.pose.position.x, msg.pose.position.y)

    node.create_subscription(PoseStamped, "goal_pose", on_goal, 10)

    def drive() -> None:
        goal = state["goal"]
        if goal is not None:
            dx, dy = goal[0] - state["x"], goal[1] - state["y"]
            dist, step = math.hypot(dx, dy), args.speed * 0.2
            if dist > 1e-9:
                f = min(1.0, step / dist)
                state["x"] += f * dx
                state["y"] += f * dy
        msg = PoseStamped()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.position.y = state["x"], state["y"]
        msg.pose.orientation.w = 1.0
        pub_pose.publish(msg)
        if state["first"]:
            state["first"] = False
            node.get_logger().info("first pose published")

    def sample() -> None:
        if not state["sampling"]:
            return
        msg = Sample()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = "map"
        msg.x, msg.y = state["x"], state["y"]
        msg.value = math.sin(msg.x / 60.0) * math.cos(msg.y / 60.0)
        msg.noise_variance = 0.01
        msg.sensor_id = "stand_in_robot"
        pub_sample.publish(msg)

    def stop_sampling(*_: object) -> None:
        state["sampling"] = False
        node.get_logger().info("samples stopped")

    signal.signal(signal.SIGUSR1, stop_sampling)
    node.create_timer(0.2, drive)
    node.create_timer(2.0, sample)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
