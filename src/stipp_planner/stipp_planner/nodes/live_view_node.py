"""The ``live_view`` node: the survey's topics served over the Foxglove WebSocket protocol.

Foxglove connects to a live ROS graph through a bridge (``foxglove_bridge``, not installable
here). This node is that bridge for a stipp survey, built on the ``foxglove-sdk`` package: it
subscribes to the survey streams the recorder records (:data:`recorder_node.STREAMS`, with a
fleet's vehicle streams per vehicle) as serialized CDR, and logs each message unchanged on a
WebSocket channel of the same fully qualified topic, encoding ``cdr``, schema the ``ros2msg``
definition of its type (what ``foxglove_bridge`` and MCAP files carry). Foxglove's "Open
connection -> Foxglove WebSocket" at ``ws://127.0.0.1:<port>`` then shows the survey with
``share/stipp_planner/foxglove/survey.json`` (``docs/visualisation.md``).

The newest message of each channel is kept and sent again when a client subscribes, so a
viewer that connects late sees the latched state (map, plan, tree, configuration) at once.

Binding: ``host`` is ``127.0.0.1`` by default, reachable from this machine only. Any other
address (``0.0.0.0``, an interface's address) serves the survey, unauthenticated and
unencrypted, to whoever reaches that port: only when asked for, logged as a warning,
``docs/security.md``.
"""

from __future__ import annotations

import ipaddress
import threading
from typing import Any

from rclpy.node import Node

from stipp_contract import ros_io
from stipp_planner.bag import stipp_typestore
from stipp_planner.errors import ConfigError
from stipp_planner.nodes.recorder_node import DEFAULT_STREAMS, STREAMS, stream_topics

__all__ = ["LiveViewNode", "is_loopback", "main", "ros2msg_schema"]


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (``localhost``, ``127.0.0.0/8``, ``::1``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def ros2msg_schema(typestore: Any, msgtype: str) -> bytes:
    """The ``ros2msg`` schema of a ROS type: its definition and every nested one.

    Args:
        typestore: A rosbags typestore knowing the type (:func:`stipp_typestore`).
        msgtype: E.g. ``"nav_msgs/msg/OccupancyGrid"``.
    """
    text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
    return text.encode()


class LiveViewNode(Node):
    """Serves the survey topics to Foxglove over WebSocket (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("live_view", **kwargs)
        d = ros_io.declare
        d(self, "host", "127.0.0.1", "address the WebSocket server binds to; anything but "
          "loopback serves the survey to the network (docs/security.md)", read_only=True)
        d(self, "port", 8765, "WebSocket port; 0 = any free port (logged)", 0, 65535,
          read_only=True)
        d(self, "streams", list(DEFAULT_STREAMS),
          f"streams to serve (relative topics), from: {', '.join(STREAMS)}", read_only=True)
        d(self, "fleet", "", "a fleet's vehicle namespaces ('/robot_0 /robot_1'): their "
          "per-vehicle streams are served from each of them; '': one vehicle", read_only=True)
        values = {n: p.value for n, p in self._parameters.items()}
        unknown = [s for s in values["streams"] if s not in STREAMS]
        if unknown:
            raise ConfigError(f"streams: unknown {unknown}; expected names from {list(STREAMS)}")
        try:
            import foxglove
            from foxglove.websocket import ServerListener
        except ImportError as exc:
            raise ConfigError(f"live_view needs the foxglove-sdk package "
                              f"(pip install 'foxglove-sdk==0.30.3'): {exc}") from exc
        host = values["host"]
        if not is_loopback(host):
            self.get_logger().warning(
                f"serving the survey on {host}: anyone who reaches port {values['port']} "
                "there sees it, unauthenticated and unencrypted (docs/security.md)")
        self._lock = threading.Lock()
        self._latest: dict[int, bytes] = {}  # channel id -> newest CDR message
        self._channels: dict[str, Any] = {}  # fully qualified topic -> foxglove.Channel
        self._by_id: dict[int, Any] = {}
        self.counts: dict[str, int] = {}
        node = self

        class _Resend(ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                node._resend(channel.id)

        try:
            self._server = foxglove.start_server(name="stipp", host=host, port=values["port"],
                                                 server_listener=_Resend())
        except Exception as exc:  # noqa: BLE001 - the SDK raises RuntimeError / OSError kinds
            raise ConfigError(f"cannot serve on {host}:{values['port']}: {exc}") from exc
        typestore = stipp_typestore()
        for stream, topic in stream_topics(values["streams"], values["fleet"]):
            msg_cls, msgtype, qos = STREAMS[stream]
            sub = self.create_subscription(msg_cls, topic, lambda data, t=topic:
                                           self._on_message(t, data), qos, raw=True)
            name = sub.topic_name
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg",
                                     data=ros2msg_schema(typestore, msgtype))
            channel = foxglove.Channel(name, message_encoding="cdr", schema=schema)
            self._channels[topic] = channel
            self._by_id[channel.id()] = channel
            self.counts[name] = 0
        self.get_logger().info(
            f"serving {len(self._channels)} topics on ws://{host}:{self._server.port} "
            "(Foxglove: Open connection -> Foxglove WebSocket)")

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port)

    def _on_message(self, topic: str, data: bytes) -> None:
        channel = self._channels[topic]
        with self._lock:
            self._latest[channel.id()] = data
        channel.log(data, log_time=self.get_clock().now().nanoseconds)
        self.counts[channel.topic()] += 1

    def _resend(self, channel_id: int) -> None:
        """A new subscriber gets the channel's newest message (latched state) at once."""
        with self._lock:
            data = self._latest.get(channel_id)
        channel = self._by_id.get(channel_id)
        if data is not None and channel is not None:
            channel.log(data, log_time=self.get_clock().now().nanoseconds)

    def destroy_node(self) -> None:
        """Stop the server, then the node."""
        server = getattr(self, "_server", None)
        if server is not None:
            server.stop()
            self._server = None
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner live_view``; exits 2 (one logged line) on a bad configuration."""
    ros_io.run_or_exit(LiveViewNode, "live_view", args)


if __name__ == "__main__":
    main()
