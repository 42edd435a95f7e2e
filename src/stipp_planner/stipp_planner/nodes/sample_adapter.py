"""The ``sample_adapter`` node: a standard scalar sensor plus a position source -> ``samples``.

``ros2 run stipp_planner sample_adapter``: subscribes one sensor topic, ``sensor``, of a
standard scalar type (``sensor_type``: std_msgs Float32 / Float64, sensor_msgs Temperature,
FluidPressure, RelativeHumidity, Illuminance; :mod:`~stipp_planner.nodes.scalar_readings`)
and the vehicle's position (``pose_source``: PoseStamped on ``vehicle/pose`` in ``frame_id``,
or NavSatFix on ``vehicle/fix`` projected at ``datum``), and publishes each reading as a
``stipp_msgs/Sample`` on ``samples`` (Booth & Carpin, Sec. "Environmental Model": one
observation ``y_i`` at the space-time point ``(x_i, t_i)``).

* Time: a stamped reading is taken at its ``header.stamp``; a std_msgs reading (no header) at
  its receipt, on the node's clock (ROS time).
* Position: interpolated at the reading's time from the two positions around it
  (:class:`~stipp_planner.geo.track.Track`); a reading newer than the newest position waits
  for the next one (until the clock is ``max_pose_gap`` + 1 s past it); a reading with no
  position within ``max_pose_gap`` on both sides is rejected and counted (``no_position``),
  never paired with a stale position.
* Noise: the message's ``variance`` where it has one (0 = unknown), else ``noise_variance``.
* Stamp rules (the planner's): a reading stamped more than ``stamp_tolerance`` ahead of the
  node's clock is rejected (``stamp_in_future``); positions older than the newest are
  rejected (``pose_time_reversed``), as are positions in another frame, non-finite ones and
  fixes without a position (``fix_rejected_*``).
* QoS: subscriptions best effort + volatile (they meet any publisher); ``samples`` is
  published best effort + volatile by default, like a sensor driver (``samples_reliable``
  makes it reliable).

Counters are published on ``/diagnostics`` every second.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.errors import ConfigError
from stipp_planner.geo.datum import parse_datum
from stipp_planner.geo.navsat import FixConverter
from stipp_planner.geo.track import PendingReadings, Track
from stipp_planner.nodes.common import diagnostic_array
from stipp_planner.nodes.geo_frame import POSE_SOURCES, TOPIC_FIX, declare_datum
from stipp_planner.nodes.scalar_readings import SENSOR_TYPES, scalar_type

__all__ = ["READING_REJECT_REASONS", "SampleAdapterNode", "TOPIC_SENSOR", "main"]

#: The sensor's topic (remap it: ``-r sensor:=/ctd/temperature``).
TOPIC_SENSOR = "sensor"
#: Why a reading is not published (counted as ``reading_rejected_<reason>``).
READING_REJECT_REASONS = ("non_finite", "bad_variance", "stamp_in_future", "no_position",
                          "held_too_long")
#: Why a position is not used (counted as ``pose_rejected_<reason>``).
POSITION_REJECT_REASONS = ("wrong_frame_id", "non_finite", "time_reversed")
#: Publisher of samples: as a sensor driver publishes (best effort, volatile).
QOS_DRIVER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)


class SampleAdapterNode(Node):
    """Pairs a scalar sensor's readings with the vehicle's position (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sample_adapter", **kwargs)
        d = ros_io.declare
        type_name = d(self, "sensor_type", "std_msgs/msg/Float64",
                      f"message type on 'sensor': one of {', '.join(sorted(SENSOR_TYPES))}",
                      read_only=True)
        self._type = scalar_type(type_name)
        self._source = d(self, "pose_source", "pose", "position: pose (PoseStamped on "
                         "vehicle/pose, frame_id) | navsat (NavSatFix on vehicle/fix, datum)",
                         read_only=True)
        if self._source not in POSE_SOURCES:
            raise ConfigError(f"pose_source must be one of {list(POSE_SOURCES)}, got "
                              f"{self._source!r}")
        datum = declare_datum(self)
        if self._source == "navsat" and datum is None:
            parse_datum([], required=True)
        self._frame = d(self, "frame_id", "map", "map frame of poses and samples",
                        read_only=True)
        self._noise = d(self, "noise_variance", 0.01, "noise variance of readings whose type "
                        "has no variance (or reports 0, unknown) [field units^2]",
                        1e-12, 1e12, read_only=True)
        self._max_gap = d(self, "max_pose_gap", 1.0, "largest time between a reading and each "
                          "of the two positions it is interpolated from [s]", 1e-6, 1e6,
                          read_only=True)
        self._tolerance = d(self, "stamp_tolerance", 1.0, "a reading stamped more than this "
                            "ahead of the clock is rejected [s]", 0.0, 1e9, read_only=True)
        self._sensor_id = d(self, "sensor_id", "", "sensor_id of the samples; '': the "
                            "resolved sensor topic", read_only=True)
        reliable = d(self, "samples_reliable", False, "publish samples reliable (default: "
                     "best effort, like a driver)", read_only=True)
        if not self._sensor_id:
            self._sensor_id = self.resolve_topic_name(TOPIC_SENSOR)
        self._fixes = None if datum is None else FixConverter(datum)
        self._track = Track(max_gap=self._max_gap)
        self._pending = PendingReadings()
        self._counts: Counter[str] = Counter({"samples_published": 0, "readings_received": 0})
        for r in READING_REJECT_REASONS:
            self._counts[f"reading_rejected_{r}"] = 0
        for r in POSITION_REJECT_REASONS:
            self._counts[f"pose_rejected_{r}"] = 0
        self._guard = CallbackGuard(self.get_logger())
        guard = self._guard.wrap
        qos = QOS_DRIVER if not reliable else QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE)
        self._pub = self.create_publisher(SampleMsg, ros_io.TOPIC_SAMPLES, qos)
        from diagnostic_msgs.msg import DiagnosticArray

        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        ros_io.robot_subscription(self, self._type.message_class(), TOPIC_SENSOR,
                                  guard("sensor", self._on_reading),
                                  ros_io.QOS_SAMPLES_SUBSCRIPTION)
        if self._source == "pose":
            ros_io.robot_subscription(self, PoseStamped, ros_io.TOPIC_POSE,
                                      guard("pose", self._on_pose),
                                      ros_io.QOS_POSE_SUBSCRIPTION)
        else:
            from sensor_msgs.msg import NavSatFix

            ros_io.robot_subscription(self, NavSatFix, TOPIC_FIX, guard("fix", self._on_fix),
                                      ros_io.QOS_POSE_SUBSCRIPTION)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.1, guard("release", self._release), clock=wall)
        self.create_timer(1.0, guard("diagnostics", self._publish_diagnostics), clock=wall)
        where = (f"{self.resolve_topic_name(TOPIC_FIX)} (datum {datum.latitude:g}, "
                 f"{datum.longitude:g})" if self._source == "navsat" and datum is not None
                 else self.resolve_topic_name(ros_io.TOPIC_POSE))
        self.get_logger().info(
            f"sample_adapter ready: {self._type.name} on {self.resolve_topic_name(TOPIC_SENSOR)}"
            f" + position from {where} -> {self.resolve_topic_name(ros_io.TOPIC_SAMPLES)} "
            f"(max_pose_gap {self._max_gap:g} s)")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _reject(self, reason: str, detail: str) -> None:
        self._counts[reason] += 1
        self.get_logger().warn(f"{reason}: {detail}",
                               throttle_duration_sec=5.0)

    # Positions ------------------------------------------------------------------------

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self._frame:
            self._reject("pose_rejected_wrong_frame_id",
                         f"frame_id {msg.header.frame_id!r}, expected {self._frame!r}")
            return
        self._add_position(ros_io.stamp_to_seconds(msg.header.stamp), msg.pose.position.x,
                           msg.pose.position.y)

    def _on_fix(self, msg: Any) -> None:
        assert self._fixes is not None  # noqa: S101 - navsat requires a datum
        out = self._fixes.convert(msg.status.status, msg.latitude, msg.longitude)
        if isinstance(out[0], str):
            self.get_logger().warn(f"rejected fix ({out[0]}): {out[1]}",
                                   throttle_duration_sec=5.0)
            return
        self._add_position(ros_io.stamp_to_seconds(msg.header.stamp), out[0], out[1])

    def _add_position(self, t: float, x: float, y: float) -> None:
        if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)):
            self._reject("pose_rejected_non_finite", f"position ({x}, {y}) at {t}")
            return
        if not self._track.add(t, x, y):
            self._reject("pose_rejected_time_reversed",
                         f"position stamped {t:.3f} s is older than the newest "
                         f"({self._track.newest:.3f} s)")
            return
        self._release()

    # Readings -------------------------------------------------------------------------

    def _on_reading(self, msg: Any) -> None:
        self._counts["readings_received"] += 1
        now = self._now()
        value, variance, stamp = self._type.read(msg)
        if self._type.stamped and stamp is None:
            self._counts["readings_unstamped"] += 1
        t = now if stamp is None else stamp
        if not math.isfinite(value):
            self._reject("reading_rejected_non_finite", f"value {value}")
            return
        if variance is not None and not (math.isfinite(variance) and variance > 0.0):
            self._reject("reading_rejected_bad_variance", f"variance {variance}")
            return
        if t > now + self._tolerance:
            self._reject("reading_rejected_stamp_in_future",
                         f"reading stamped {t:.3f} s, {t - now:.3f} s ahead of the clock "
                         f"(stamp_tolerance {self._tolerance:g} s)")
            return
        for _ in self._pending.offer(t, (t, value, variance if variance is not None
                                          else self._noise)):
            self._reject("reading_rejected_held_too_long", "more readings waiting for a "
                         "position than the adapter holds")
        self._release()

    def _release(self) -> None:
        paired, rejected = self._pending.release(self._track, self._now())
        for reading, _ in rejected:
            t = reading[0]
            newest = self._track.newest
            self._reject("reading_rejected_no_position",
                         f"reading at {t:.3f} s has no position within max_pose_gap "
                         f"{self._max_gap:g} s (newest position "
                         f"{'none' if newest is None else f'{newest:.3f} s'})")
        for (t, value, noise), (x, y) in paired:
            msg = SampleMsg()
            msg.header.stamp = ros_io.seconds_to_stamp(t)
            msg.header.frame_id = self._frame
            msg.x, msg.y, msg.value, msg.noise_variance = float(x), float(y), value, noise
            msg.sensor_id = self._sensor_id
            self._pub.publish(msg)
            self._counts["samples_published"] += 1

    def _publish_diagnostics(self) -> None:
        counts: dict[str, Any] = dict(self._counts)
        if self._fixes is not None:
            counts.update(self._fixes.counts)
        counts["readings_waiting"] = len(self._pending)
        counts.update(self._guard.diagnostics())
        name = self.get_fully_qualified_name()
        rejected = sum(v for k, v in self._counts.items() if k.startswith("reading_rejected"))
        self._pub_diag.publish(diagnostic_array(
            f"{name}: readings", name, counts, self.get_clock().now().to_msg(),
            f"{self._counts['samples_published']} samples published, {rejected} readings "
            "rejected"))


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner sample_adapter``."""
    ros_io.run_or_exit(SampleAdapterNode, "sample_adapter", args)


if __name__ == "__main__":
    main()
