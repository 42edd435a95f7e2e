"""The ``replay`` node: a recorded survey's samples and poses, played back on a simulated clock.

Booth & Carpin's planner replans from the samples taken so far (Methods, receding horizon);
replaying a recording into a live ``mapper`` and ``planner`` (both with ``use_sim_time``)
re-runs the survey's mapping, e.g. with other priors, without the robot. The node reads a bag
(:class:`~stipp_planner.bag.reader.BagReader`: our bags, ``ros2 bag record -s mcap`` ones,
truncated or split ones), publishes ``/clock`` advancing at ``rate`` times wall time, and
publishes each recorded message of the chosen streams, byte for byte as recorded, once the
clock reaches its ``header.stamp`` (the survey time it describes). Topics are relative, so the
replay lands in the node's namespace whatever namespace the bag was recorded in.

QoS per stream as the live graph publishes it (``stipp_contract.ros_io``): samples stay
available to late joiners (transient local, depth 20000), the pose is latched.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_planner.bag import BagReader
from stipp_planner.bag.survey import SURVEY_TOPICS, stamp_seconds, survey_topics
from stipp_planner.errors import ConfigError, StippError
from stipp_planner.gp.validation import ValueLimits, sample_problem
from stipp_planner.nodes.recorder_node import STREAMS

__all__ = ["ReplayNode", "load_replay", "main"]

#: Wall time between the subscribers matching and the start: their side of discovery [s].
_SETTLE_S = 1.0
#: Stream name (relative topic) -> key in :data:`~stipp_planner.bag.survey.SURVEY_TOPICS`.
_KEYS = {suffix: key for key, (suffix, _) in SURVEY_TOPICS.items()}


def load_replay(bag_paths: list[str], streams: list[str], namespace: str | None,
                limits: ValueLimits | None = None
                ) -> tuple[list[tuple[float, str, bytes]], list[str]]:
    """The messages to replay: ``(stamp [s], stream, CDR bytes)`` in stamp order, and notes.

    Args:
        bag_paths: Bags, split folders or ``.mcap`` files of one survey.
        streams: Relative topics to replay (``samples``, ``vehicle/pose``, ...).
        namespace: Namespace of the survey in the bag; found if None.
        limits: Plausible sample ranges; samples outside them (or non-finite) are skipped
            with a note (:func:`~stipp_planner.gp.validation.sample_problem`).

    Returns:
        The schedule (duplicates of a re-delivered history removed) and the reader's notes.

    Raises:
        ConfigError: An unknown stream.
        DataError: The bag is missing, corrupted, or holds none of the streams.
    """
    unknown = [s for s in streams if s not in _KEYS]
    if unknown:
        raise ConfigError(f"streams: unknown {unknown}; expected names from {list(_KEYS)}")
    bag = BagReader(bag_paths)
    keys = [_KEYS[s] for s in streams]
    _, topics = survey_topics(bag, namespace, require=keys[:1])
    stream_of = {topics[_KEYS[s]]: s for s in streams if _KEYS[s] in topics}
    schedule: list[tuple[float, str, bytes]] = []
    seen: set[tuple[str, bytes]] = set()
    skipped: dict[str, int] = {}
    for msg in bag.messages(stream_of):
        stream = stream_of[msg.topic]
        if (stream, msg.data) in seen:
            continue
        seen.add((stream, msg.data))
        decoded = bag.deserialize(msg)
        stamp = stamp_seconds(decoded.header.stamp)
        if stream == "samples":  # poison must not reach the live graph (issue 16)
            poison = sample_problem(decoded.x, decoded.y, stamp, decoded.value,
                                    decoded.noise_variance, limits)
            if poison is not None:
                skipped[poison[0]] = skipped.get(poison[0], 0) + 1
                continue
        schedule.append((stamp, stream, msg.data))
    schedule.sort(key=lambda e: e[0])  # stable: equal stamps keep their recorded order
    missing = [s for s in streams if s not in stream_of.values()]
    notes = list(bag.notes)
    if skipped:
        notes.append(f"skipped {sum(skipped.values())} sample(s) with non-finite or "
                     "implausible numbers (" + ", ".join(
                         f"{r} {n}" for r, n in sorted(skipped.items())) + "); not replayed")
    if missing:
        notes.append(f"the bag has no messages on {', '.join(missing)}; not replayed")
    return schedule, notes


class ReplayNode(Node):
    """Plays a bag back on a simulated clock (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("replay", **kwargs)
        d = ros_io.declare
        d(self, "bag", "", "the survey's bag: a bag directory, a folder of its splits, or an "
          ".mcap file; '' = wait until it is set (ros2 param set <node> bag <path>)")
        d(self, "namespace_in_bag", "",
          "namespace the survey was recorded in; '' = the only one in the bag", read_only=True)
        d(self, "streams", [ros_io.TOPIC_SAMPLES, ros_io.TOPIC_POSE],
          f"streams to replay, from: {', '.join(_KEYS)}", read_only=True)
        d(self, "rate", 1.0, "simulated seconds per wall second", 0.01, 1000.0, read_only=True)
        d(self, "publish_clock", True, "publish /clock (the mapper and planner use_sim_time)",
          read_only=True)
        d(self, "clock_period", 0.02, "wall time between two /clock messages [s]", 0.001, 1.0,
          read_only=True)
        d(self, "start_time", -1.0,
          "simulated time the replay starts at [s]; negative = the first message's stamp",
          -1.0, 1e12, read_only=True)
        d(self, "end_time", -1.0,
          "simulated time the replay stops at [s]; negative = the last message's stamp",
          -1.0, 1e12, read_only=True)
        d(self, "wait_for_subscribers", 1,
          "start the clock once the first stream (samples) has this many subscribers, so a "
          "fresh mapper gets the survey from its start; 0: start at once", 0, 1000,
          read_only=True)
        d(self, "wait_timeout", 30.0, "longest wall time to wait for them [s]", 0.0, 3600.0,
          read_only=True)
        d(self, "exit_when_done", False,
          "exit (code 0) after the last message; otherwise keep the latched history available",
          read_only=True)
        d(self, "linger", 2.0, "wall time between the last message and the exit [s]", 0.0,
          600.0, read_only=True)
        v = {n: p.value for n, p in self._parameters.items()}
        if v["end_time"] >= 0 and v["start_time"] >= 0 and v["end_time"] < v["start_time"]:
            raise ConfigError(f"end_time {v['end_time']:g} s is before start_time "
                              f"{v['start_time']:g} s")
        streams = list(dict.fromkeys(v["streams"]))
        unknown = [s for s in streams if s not in _KEYS]
        if unknown or not streams:
            raise ConfigError(f"streams: unknown {unknown}; expected names from {list(_KEYS)}")
        self._v = v
        self._rate = v["rate"]
        self._publish_clock = v["publish_clock"]
        self._exit_when_done = v["exit_when_done"]
        self._linger = v["linger"]
        self._pubs = {s: self.create_publisher(STREAMS[s][0], s, STREAMS[s][2])
                      for s in streams}
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self._schedule: list[tuple[float, str, bytes]] = []
        self._loaded = False
        self._t0 = self._t_end = 0.0
        self._next = 0
        self._wall_start: float | None = None
        self._wait_deadline = math.inf
        self._done_at: float | None = None
        self._matched_at: float | None = None
        self.published = 0
        if v["bag"]:
            self._load(v["bag"])  # a bad bag given at start: the node does not start
        else:
            self.get_logger().warning(
                "no bag given: waiting for the 'bag' parameter (ros2 param set "
                f"{self.get_fully_qualified_name()} bag <path>)")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._guard = CallbackGuard(self.get_logger())  # a failing tick is logged and counted
        self.create_timer(v["clock_period"], self._guard.wrap("tick", self._tick),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _load(self, bag: str) -> None:
        """Read the bag and arm the replay (raises DataError / ConfigError)."""
        v = self._v
        schedule, notes = load_replay([bag], list(self._pubs), v["namespace_in_bag"] or None)
        for note in notes:
            self.get_logger().warning(note)
        stamps = [e[0] for e in schedule]
        self._t0 = v["start_time"] if v["start_time"] >= 0 else stamps[0]
        self._t_end = v["end_time"] if v["end_time"] >= 0 else stamps[-1]
        self._schedule = [e for e in schedule if e[0] <= self._t_end]
        self._wait_deadline = time.monotonic() + v["wait_timeout"]
        self._loaded = True
        self.get_logger().info(
            f"replaying {len(self._schedule)} messages ({', '.join(self._pubs)}) of {bag} "
            f"from t = {self._t0:g} s to {self._t_end:g} s at {self._rate:g}x")

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name != "bag":
                continue
            if self._loaded:
                return SetParametersResult(
                    successful=False, reason="a replay is loaded already; start another "
                    "replay node for another bag")
            if not p.value:
                return SetParametersResult(successful=False, reason="bag: expected a path")
            try:
                self._load(str(p.value))
            except StippError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def sim_time(self) -> float:
        """The replay's simulated time now [s]."""
        if self._wall_start is None:
            return self._t0
        return min(self._t0 + self._rate * (time.monotonic() - self._wall_start), self._t_end)

    def _tick(self) -> None:
        if not self._loaded:
            return
        if self._wall_start is None:
            have = self._pubs[next(iter(self._pubs))].get_subscription_count()
            want = self._v["wait_for_subscribers"]
            if have < want and time.monotonic() < self._wait_deadline:
                self._publish_clock_msg(self._t0)
                return
            if want and have >= want:
                # Matched on our side; give the subscribers' side of discovery time too.
                if self._matched_at is None:
                    self._matched_at = time.monotonic()
                    self._report_subscribers()
                if time.monotonic() - self._matched_at < _SETTLE_S:
                    self._publish_clock_msg(self._t0)
                    return
            if have < want:
                self.get_logger().warning(
                    f"only {have} of {want} subscribers after the wait; starting: a subscriber "
                    "that joins later gets only the samples published after it joins, unless "
                    "it subscribes transient local")
            self._wall_start = time.monotonic()
        now = self.sim_time()
        # The clock first: a subscriber then never sees a message stamped after its clock.
        self._publish_clock_msg(now)
        while self._next < len(self._schedule) and self._schedule[self._next][0] <= now:
            _, stream, data = self._schedule[self._next]
            self._pubs[stream].publish(data)
            self._next += 1
            self.published += 1
        if self._done_at is None and self._next == len(self._schedule) and now >= self._t_end:
            self._done_at = time.monotonic()
            self.get_logger().info(f"replay complete: {self.published} messages, "
                                   f"simulated time {now:g} s")
        if (self._exit_when_done and self._done_at is not None
                and time.monotonic() - self._done_at >= self._linger):
            self.context.try_shutdown()

    def _report_subscribers(self) -> None:
        """Say whether every subscriber of the first stream gets every message."""
        from rclpy.qos import ReliabilityPolicy

        pub = self._pubs[next(iter(self._pubs))]
        infos = self.get_subscriptions_info_by_topic(pub.topic_name)
        lossy = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos
                       if i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT)
        self.get_logger().info(f"{len(infos)} subscriber(s) on {pub.topic_name}; starting the "
                               "replay")
        if lossy:
            self.get_logger().warning(
                f"{', '.join(lossy)} subscribe(s) {pub.topic_name} best effort: a message lost "
                "on the way is not resent; for a lossless replay give them reliable QoS "
                f"(qos_overrides.{pub.topic_name}.subscription.reliability:=reliable)")

    def _publish_clock_msg(self, t: float) -> None:
        if self._publish_clock:
            self._clock_pub.publish(ClockMsg(clock=ros_io.seconds_to_stamp(t)))


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner replay --ros-args -p bag:=<bag>``; exits 2 on a bad bag."""
    ros_io.run_or_exit(ReplayNode, "replay", args)


if __name__ == "__main__":
    main()
