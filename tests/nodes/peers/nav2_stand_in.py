"""A stand-in Nav2 vehicle stack: a plain rclpy ``NavigateThroughPoses`` server, no stipp code.

What a vehicle running Nav2 offers the planner: ``vehicle/pose`` (PoseStamped, 5 Hz, wall-clock
stamps, default QoS), ``samples`` (stipp_msgs/Sample every 2 s) and the action server
``navigate_through_poses`` (nav2_msgs/action/NavigateThroughPoses, Jazzy). A goal moves the
point along its poses at ``--speed`` (2 units/s) and publishes feedback (current pose, poses and
distance remaining, estimated time remaining, navigation time) at 5 Hz. Like Nav2's
bt_navigator, a new goal preempts the running one: the old goal is aborted.

Faults, by goal number (1-based, in the order goals arrive): ``--reject N`` rejects goal N,
``--abort M`` aborts goal M at its first feedback. ``--serve-after P`` creates the action server
only once P ``waypoints`` messages have been seen (the server is absent at start).
``--vanish-after G`` destroys the action server once goal G has been accepted (a server that
goes away); it comes back when the next ``waypoints`` message arrives. SIGUSR1 stops the
samples (a dead sensor); the poses and the running goal go on.

Every event is one log line, ``stand_in: goal N <event> ...``, which the test reads.

Usage: ``python nav2_stand_in.py --ns NS [--speed 2] [--reject N] [--abort M] [--serve-after P]``
"""

from __future__ import annotations

import argparse
import math
import signal
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

from nav2_msgs.action import NavigateThroughPoses
from stipp_msgs.msg import Sample


def main() -> None:  # noqa: C901, PLR0915 - one self-contained peer process
    parser = argparse.ArgumentParser()
    parser.add_argument("--ns", required=True)
    parser.add_argument("--speed", type=float, default=2.0)
    parser.add_argument("--x", type=float, default=250.0)
    parser.add_argument("--y", type=float, default=250.0)
    parser.add_argument("--reject", type=int, default=0)
    parser.add_argument("--abort", type=int, default=0)
    parser.add_argument("--serve-after", type=int, default=0)
    parser.add_argument("--vanish-after", type=int, default=0)
    parser.add_argument("--action", default="navigate_through_poses")
    args = parser.parse_args()
    rclpy.init(args=["--ros-args", "-r", f"__ns:=/{args.ns}"])
    node = rclpy.create_node("nav2_stand_in")
    log = node.get_logger()
    group = ReentrantCallbackGroup()
    lock = threading.Lock()
    state = {"x": args.x, "y": args.y, "arrived": 0, "active": None, "paths": 0,
             "server": None, "sampling": True}
    numbers: dict[bytes, int] = {}
    pub_pose = node.create_publisher(PoseStamped, "vehicle/pose", 10)
    pub_sample = node.create_publisher(Sample, "samples", 10)

    def goal_cb(request: NavigateThroughPoses.Goal) -> GoalResponse:
        with lock:
            state["arrived"] += 1
            n = state["arrived"]
        if n == args.reject:
            log.info(f"stand_in: goal {n} rejected ({len(request.poses)} poses)")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def accepted_cb(handle: object) -> None:
        with lock:
            n = state["arrived"]
            old = state["active"]
            state["active"] = (n, handle)
        if old is not None:
            log.info(f"stand_in: goal {old[0]} preempted by goal {n}")
        numbers[bytes(handle.goal_id.uuid)] = n  # type: ignore[attr-defined]
        handle.execute()  # type: ignore[attr-defined]

    def execute_cb(handle: object) -> NavigateThroughPoses.Result:
        n = numbers[bytes(handle.goal_id.uuid)]  # type: ignore[attr-defined]
        poses = list(handle.request.poses)  # type: ignore[attr-defined]
        stamps = [p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for p in poses]
        log.info(f"stand_in: goal {n} accepted: {len(poses)} poses stamped "
                 f"{stamps[0]:.3f} .. {stamps[-1]:.3f}, first "
                 f"({poses[0].pose.position.x:.3f}, {poses[0].pose.position.y:.3f})")
        if n == args.vanish_after and state["server"] is not None:
            threading.Thread(target=vanish, daemon=True).start()
        start = time.monotonic()
        i = 0
        result = NavigateThroughPoses.Result()
        while rclpy.ok():
            with lock:
                preempted = state["active"] is None or state["active"][0] != n
            if preempted:
                handle.abort()  # type: ignore[attr-defined]
                result.error_msg = "preempted by a newer goal"
                return result
            if handle.is_cancel_requested:  # type: ignore[attr-defined]
                handle.canceled()  # type: ignore[attr-defined]
                log.info(f"stand_in: goal {n} canceled")
                return result
            # Move the point toward pose i at the speed, for one 0.2 s step.
            step = args.speed * 0.2
            with lock:
                while i < len(poses) and step > 0.0:
                    p = poses[i].pose.position
                    dx, dy = p.x - state["x"], p.y - state["y"]
                    d = math.hypot(dx, dy)
                    if d <= step:
                        state["x"], state["y"] = p.x, p.y
                        step -= d
                        i += 1
                    else:
                        state["x"] += step * dx / d
                        state["y"] += step * dy / d
                        step = 0.0
                x, y = state["x"], state["y"]
            remaining = 0.0
            px, py = x, y
            for q in poses[i:]:
                remaining += math.hypot(q.pose.position.x - px, q.pose.position.y - py)
                px, py = q.pose.position.x, q.pose.position.y
            fb = NavigateThroughPoses.Feedback()
            fb.current_pose.header.frame_id = "map"
            fb.current_pose.header.stamp = node.get_clock().now().to_msg()
            fb.current_pose.pose.position.x, fb.current_pose.pose.position.y = x, y
            fb.current_pose.pose.orientation.w = 1.0
            elapsed = time.monotonic() - start
            fb.navigation_time.sec = int(elapsed)
            fb.navigation_time.nanosec = int((elapsed % 1.0) * 1e9)
            eta = remaining / args.speed
            fb.estimated_time_remaining.sec = int(eta)
            fb.estimated_time_remaining.nanosec = int((eta % 1.0) * 1e9)
            fb.distance_remaining = float(remaining)
            fb.number_of_poses_remaining = len(poses) - i
            handle.publish_feedback(fb)  # type: ignore[attr-defined]
            if n == args.abort:
                handle.abort()  # type: ignore[attr-defined]
                log.info(f"stand_in: goal {n} aborted (fault injected)")
                result.error_code = 1
                result.error_msg = "stand-in: injected abort"
                with lock:
                    if state["active"] is not None and state["active"][0] == n:
                        state["active"] = None
                return result
            if i >= len(poses):
                handle.succeed()  # type: ignore[attr-defined]
                log.info(f"stand_in: goal {n} succeeded")
                with lock:
                    if state["active"] is not None and state["active"][0] == n:
                        state["active"] = None
                return result
            time.sleep(0.2)
        return result

    def cancel_cb(_handle: object) -> CancelResponse:
        return CancelResponse.ACCEPT

    def serve() -> None:
        state["server"] = ActionServer(
            node, NavigateThroughPoses, args.action, execute_callback=execute_cb,
            goal_callback=goal_cb, handle_accepted_callback=accepted_cb,
            cancel_callback=cancel_cb, callback_group=group)
        log.info(f"stand_in: action server {args.action} up")

    def vanish() -> None:
        time.sleep(0.5)
        server, state["server"] = state["server"], None
        with lock:
            state["active"] = None
        if server is not None:
            server.destroy()
        log.info("stand_in: action server gone")

    def on_path(_msg: Path) -> None:
        state["paths"] += 1
        if state["server"] is None and state["paths"] >= args.serve_after:
            serve()  # at start after --serve-after plans; after vanishing, at the next plan

    node.create_subscription(Path, "waypoints", on_path, 10, callback_group=group)
    if args.serve_after <= 0:
        serve()

    def drive() -> None:
        with lock:
            x, y = state["x"], state["y"]
        msg = PoseStamped()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.w = 1.0
        pub_pose.publish(msg)

    def sample() -> None:
        if not state["sampling"]:
            return
        with lock:
            x, y = state["x"], state["y"]
        msg = Sample()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = "map"
        msg.x, msg.y = x, y
        msg.value = math.sin(x / 60.0) * math.cos(y / 60.0)
        msg.noise_variance = 0.01
        msg.sensor_id = "nav2_stand_in"
        pub_sample.publish(msg)

    def stop_sampling(*_: object) -> None:
        state["sampling"] = False
        log.info("stand_in: samples stopped")

    signal.signal(signal.SIGUSR1, stop_sampling)
    node.create_timer(0.2, drive, callback_group=group)
    node.create_timer(2.0, sample, callback_group=group)
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
