"""Round-trip peer process: latches one message of every stipp_msgs type, serves a query."""

from __future__ import annotations

import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from msg_samples import answer_query, filled_messages  # noqa: E402

from stipp_msgs.srv import QueryPosterior  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("roundtrip_peer")
    publishers = []
    for name, msg in filled_messages().items():
        pub = node.create_publisher(type(msg), f"roundtrip/{name}", LATCHED)
        pub.publish(msg)
        publishers.append(pub)
    node.create_service(QueryPosterior, "roundtrip/query_posterior",
                        lambda req, res: answer_query(req))
    node.get_logger().info("peer ready")
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
