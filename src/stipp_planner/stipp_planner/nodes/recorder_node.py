"""The ``recorder`` node: the survey's topics, as published, into a rosbag2 MCAP bag.

Booth & Carpin evaluate the final map offline (Section V); on a robot that means recording the
survey. This node subscribes with ``raw=True`` (the CDR bytes are written unchanged, nothing
is re-serialized) to the survey topics of ``docs/graph.md`` with the QoS each stream is
published with (``stipp_contract.ros_io``), so latched and transient-local history
(``survey/config``, every sample so far) reaches a recorder started late or restarted.

Output (see :mod:`stipp_planner.bag.writer`): ``<bag_dir>/<bag_name>/<bag_name>_<k>/``, a
normal rosbag2 bag (``metadata.yaml`` + one ``.mcap``) per run; a restarted recorder with the
same ``bag_name`` writes split ``k + 1`` beside the earlier ones, and ``stipp_planner
evaluate <bag_dir>/<bag_name>`` merges them. Chunks are closed and flushed at least every
``flush_interval`` seconds of wall time, so a recorder killed with SIGKILL loses at most that
much; SIGINT and SIGTERM close the bag cleanly (summary and ``metadata.yaml``).

The first message of each topic is logged (``first message on <topic>``): DDS discovery takes
up to a few seconds, and a publisher that exits before the recorder matched it is not recorded,
so an orchestrator stops the graph only once those lines are in (``tools/survey_demo.py``).
A recorder that received nothing removes its empty split on exit. Log times are ROS time
(``/clock`` under ``use_sim_time``), as ``ros2 bag record --use-sim-time`` does.

For a fleet (``fleet``: the vehicles' namespaces) the per-vehicle streams
(:data:`VEHICLE_STREAMS`) are recorded in every vehicle's namespace, the shared ones (ground
truth, posterior, field_sim's and the mapper's survey/config, ...) in the recorder's own.
"""

from __future__ import annotations

import contextlib
import datetime
import re
import shutil
from pathlib import Path
from typing import Any

import rclpy.logging
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from visualization_msgs.msg import MarkerArray

from stipp_contract import ros_io
from stipp_msgs.msg import (
    FieldGrid,
    GPHyperparameters,
    PlannerStatus,
    Sample,
    SampleArray,
    SurveyConfig,
)
from stipp_planner.bag import BagWriter, QosSpec, next_split_path
from stipp_planner.errors import ConfigError, StippError
from stipp_planner.nodes.common import fleet_namespaces
from stipp_planner.nodes.map_view import VIEW_STREAMS

__all__ = ["STREAMS", "RecorderNode", "main", "qos_spec", "stream_topics"]

#: Stream name (relative topic) -> (message class, ROS type name, subscription/offered QoS).
STREAMS: dict[str, tuple[type, str, QoSProfile]] = {
    ros_io.TOPIC_SAMPLES: (Sample, "stipp_msgs/msg/Sample", ros_io.QOS_SAMPLES),
    ros_io.TOPIC_POSE: (PoseStamped, "geometry_msgs/msg/PoseStamped", ros_io.QOS_POSE),
    ros_io.TOPIC_GROUND_TRUTH: (FieldGrid, "stipp_msgs/msg/FieldGrid", ros_io.QOS_HISTORY),
    ros_io.TOPIC_WAYPOINTS: (PathMsg, "nav_msgs/msg/Path", ros_io.QOS_LATCHED),
    ros_io.TOPIC_GOAL: (PoseStamped, "geometry_msgs/msg/PoseStamped", ros_io.QOS_LATCHED),
    ros_io.TOPIC_POSTERIOR: (FieldGrid, "stipp_msgs/msg/FieldGrid", ros_io.QOS_LATCHED),
    ros_io.TOPIC_HYPERPARAMETERS: (GPHyperparameters, "stipp_msgs/msg/GPHyperparameters",
                                   ros_io.QOS_LATCHED),
    ros_io.TOPIC_STATUS: (PlannerStatus, "stipp_msgs/msg/PlannerStatus", ros_io.QOS_HISTORY),
    # Every node latches its own config on it (field_sim, mapper, planner): a depth-1 reader
    # of one keyless topic keeps only the newest of them, so keep one per node and more.
    ros_io.TOPIC_SURVEY_CONFIG: (SurveyConfig, "stipp_msgs/msg/SurveyConfig",
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                            history=HistoryPolicy.KEEP_LAST)),
    ros_io.TOPIC_TRAINING_SET: (SampleArray, "stipp_msgs/msg/SampleArray", ros_io.QOS_LATCHED),
    # What RViz and Foxglove draw (docs/visualisation.md): the tree and the map's views.
    ros_io.TOPIC_TREE: (MarkerArray, "visualization_msgs/msg/MarkerArray", ros_io.QOS_LATCHED),
    **VIEW_STREAMS,
    "/clock": (ClockMsg, "rosgraph_msgs/msg/Clock", QoSProfile(depth=100)),
}
DEFAULT_STREAMS = [s for s in STREAMS if s not in ("/clock", ros_io.TOPIC_TRAINING_SET)]
#: Streams each vehicle of a fleet has in its own namespace (the planners latch their
#: parameters on their namespace's survey/config; field_sim and the mapper on the shared one).
VEHICLE_STREAMS = (ros_io.TOPIC_SAMPLES, ros_io.TOPIC_POSE, ros_io.TOPIC_WAYPOINTS,
                   ros_io.TOPIC_GOAL, ros_io.TOPIC_STATUS, ros_io.TOPIC_SURVEY_CONFIG,
                   ros_io.TOPIC_TREE)

_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


def stream_topics(streams: list[str], fleet: str) -> list[tuple[str, str]]:
    """``(stream, topic to subscribe)`` of each stream, a fleet's vehicle streams per vehicle.

    Args:
        streams: Stream names (keys of :data:`STREAMS`).
        fleet: The ``fleet`` parameter (vehicle namespaces; '' for one vehicle).

    Raises:
        ConfigError: If ``fleet`` is malformed.
    """
    vehicles = fleet_namespaces(fleet)
    topics: list[tuple[str, str]] = []
    for stream in dict.fromkeys(streams):
        if vehicles and stream in VEHICLE_STREAMS:
            topics += [(stream, f"{ns}/{stream}") for ns in vehicles]
        if not vehicles or stream not in VEHICLE_STREAMS or stream == ros_io.TOPIC_SURVEY_CONFIG:
            topics.append((stream, stream))
    return topics


def qos_spec(profile: QoSProfile) -> QosSpec:
    """The rosbag2 description of an rclpy QoS profile."""
    return QosSpec(
        reliability=("best_effort" if profile.reliability == ReliabilityPolicy.BEST_EFFORT
                     else "reliable"),
        durability=("transient_local" if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    else "volatile"),
        history="keep_all" if profile.history == HistoryPolicy.KEEP_ALL else "keep_last",
        depth=int(profile.depth))


def check_bag_name(name: str) -> str:
    """A bag name usable as a directory name (letters, digits, ``_ . -``)."""
    if not _NAME.match(name) or name in (".", ".."):
        raise ConfigError(f"bag_name {name!r}: expected letters, digits, '_', '.' or '-' only "
                          "(it names a directory)")
    return name


class RecorderNode(Node):
    """Records the survey topics into a bag (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        d = ros_io.declare
        d(self, "bag_dir", "bags", "directory of recorded surveys", read_only=True)
        d(self, "bag_name", "",
          "survey folder name under bag_dir; '' = survey_<date>_<time> (wall clock). A "
          "restarted recorder with the same name continues into a new split", read_only=True)
        d(self, "streams", list(DEFAULT_STREAMS),
          f"streams to record (relative topics; '/clock' absolute), from: {', '.join(STREAMS)}",
          read_only=True)
        d(self, "record_clock", False, "also record /clock (adds the 'clock' stream)",
          read_only=True)
        d(self, "flush_interval", 1.0,
          "wall time between chunk flushes [s]: what a SIGKILL can lose at most", 0.05, 60.0,
          read_only=True)
        d(self, "chunk_bytes", 65536, "close an MCAP chunk once it holds this much [bytes]",
          1024, 64 * 2**20, read_only=True)
        d(self, "fsync", True, "fsync after every flush (survives power loss too)",
          read_only=True)
        d(self, "fleet", "", "a fleet's vehicle namespaces ('/robot_0 /robot_1'): their "
          "per-vehicle streams are recorded in each of them; '': one vehicle", read_only=True)
        values = {n: p.value for n, p in self._parameters.items()}
        streams = list(values["streams"])
        if values["record_clock"] and "/clock" not in streams:
            streams.append("/clock")
        unknown = [s for s in streams if s not in STREAMS]
        if unknown:
            raise ConfigError(f"streams: unknown {unknown}; expected names from "
                              f"{list(STREAMS)}")
        name = values["bag_name"] or datetime.datetime.now().strftime("survey_%Y%m%d_%H%M%S")
        survey_dir = Path(values["bag_dir"]).expanduser() / check_bag_name(name)
        self.bag_path = next_split_path(survey_dir, name)
        self._bag: BagWriter | None = None
        self._counts: dict[str, int] = {}
        self._subs = []
        self._topic_of: dict[str, str] = {}
        # Ctrl-C can land anywhere in here (a KeyboardInterrupt between two statements, also
        # inside BagWriter while it creates the split): leave no stray split behind, whatever
        # step it interrupts.
        try:
            try:
                survey_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ConfigError(f"cannot create the bag folder {survey_dir}: "
                                  f"{exc.strerror}") from exc
            self._bag = BagWriter(
                self.bag_path, chunk_bytes=values["chunk_bytes"],
                flush_interval=values["flush_interval"], fsync=values["fsync"])
            for stream, topic in stream_topics(streams, values["fleet"]):
                msg_cls, msgtype, qos = STREAMS[stream]
                sub = self.create_subscription(
                    msg_cls, topic, lambda data, t=topic: self._on_message(t, data), qos,
                    raw=True)
                self._bag.add_topic(sub.topic_name, msgtype, qos_spec(qos))
                self._subs.append((topic, sub.topic_name))
                self._counts[sub.topic_name] = 0
            self._topic_of = dict(self._subs)
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(values["flush_interval"], self._flush, clock=wall)
            self.get_logger().info(
                f"recording {len(self._subs)} topics ({', '.join(t for _, t in self._subs)}) "
                f"into {self.bag_path}, flushed every {values['flush_interval']:g} s")
        except BaseException:
            if self._bag is None:  # what a BagWriter cut short began (bag_path was new)
                self._remove_split()
            self.close()
            raise

    def _on_message(self, subscribed: str, data: bytes) -> None:
        if self._bag is None:
            return
        topic = self._topic_of[subscribed]
        try:
            self._bag.write(topic, self.get_clock().now().nanoseconds, data)
        except (StippError, OSError) as exc:
            self.get_logger().error(f"cannot write a {topic} message: {exc}",
                                    throttle_duration_sec=5.0)
            return
        self._counts[topic] += 1
        if self._counts[topic] == 1:
            # One line per topic: tells an operator (and a test) that a stream's publisher
            # matched and its history arrived, since DDS discovery takes up to a few seconds.
            self.get_logger().info(f"first message on {topic}")

    def _flush(self) -> None:
        if self._bag is None:
            return
        try:
            self._bag.flush()
        except (StippError, OSError) as exc:
            self.get_logger().error(f"cannot flush {self.bag_path}: {exc}",
                                    throttle_duration_sec=5.0)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return dict(self._counts)

    def close(self) -> None:
        """Finish the bag (summary and ``metadata.yaml``); idempotent."""
        bag, self._bag = self._bag, None
        if bag is None:
            return
        # After SIGINT/SIGTERM the context is shut down: log without /rosout then.
        logger = (self.get_logger() if self.context.ok()
                  else rclpy.logging.get_logger(f"{self.get_name()}_shutdown"))
        try:
            bag.close()
        except StippError as exc:
            logger.error(str(exc))
            return
        total = sum(self._counts.values())
        if total == 0:
            # Nothing recorded (a graph that never started): no empty split to trip over.
            self._remove_split()
            logger.info(f"nothing was recorded; removed the empty bag {self.bag_path}")
            return
        logger.info(f"closed {self.bag_path}: {total} messages "
                    f"({', '.join(f'{t} {n}' for t, n in self._counts.items())})")

    def _remove_split(self) -> None:
        """Delete this recorder's split, and its survey folder if no other split is in it."""
        shutil.rmtree(self.bag_path, ignore_errors=True)
        with contextlib.suppress(OSError):
            self.bag_path.parent.rmdir()

    def destroy_node(self) -> None:
        """Close the bag, then the node."""
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner recorder``; exits 2 (one logged line) on a bad configuration."""
    ros_io.run_or_exit(RecorderNode, "recorder", args)


if __name__ == "__main__":
    main()
