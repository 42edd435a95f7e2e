"""Every stipp_msgs type: built, filled, (de)serialized, sent process to process over DDS."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import rclpy
from msg_samples import answer_query, differences, filled_messages, query_request
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from stipp_testing import Process, wait_for

from stipp_msgs.srv import QueryPosterior

PEER = Path(__file__).resolve().parent / "peers" / "publish_all_types.py"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.mark.parametrize("name", sorted(filled_messages()))
def test_serialize_roundtrip(name: str) -> None:
    msg = filled_messages()[name]
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 8
    assert differences(msg, deserialize_message(data, type(msg))) == []


def test_differences_sees_a_changed_field() -> None:
    a, b = filled_messages()["FieldGrid"], filled_messages()["FieldGrid"]
    b.variance[1] = 9.0
    assert differences(a, b) == [".variance[1]: 0.20000000298023224 != 9.0"]


@pytest.mark.ros
def test_every_type_crosses_processes(tmp_path: Path) -> None:
    expected = filled_messages()
    received: dict[str, object] = {}
    rclpy.init()
    node = rclpy.create_node("roundtrip_test")
    try:
        for name, msg in expected.items():
            node.create_subscription(type(msg), f"roundtrip/{name}",
                                     lambda m, n=name: received.__setitem__(n, m), LATCHED)
        client = node.create_client(QueryPosterior, "roundtrip/query_posterior")
        with Process([sys.executable, PEER], tmp_path / "peer.log") as peer:
            spin = lambda: rclpy.spin_once(node, timeout_sec=0.1)  # noqa: E731
            wait_for(lambda: len(received) == len(expected), 30, "all latched messages", spin)
            for name, msg in expected.items():
                assert differences(msg, received[name]) == [], name
            assert client.wait_for_service(timeout_sec=20)
            future = client.call_async(query_request())
            wait_for(future.done, 20, "the query_posterior answer", spin)
            assert differences(answer_query(query_request()), future.result()) == []
            assert peer.alive(), peer.output()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
