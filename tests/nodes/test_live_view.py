"""The installed ``live_view``: a Foxglove WebSocket client subscribes and decodes the live map.

A mapper and a live_view run as processes; the test sends the mapper samples, then connects
as a Foxglove client (``websockets``, the ``foxglove.sdk.v1`` / ``foxglove.websocket.v1``
subprotocol), subscribes the ``map_view/mean_image`` channel, decodes the CDR message with the
``ros2msg`` schema the server advertised, and compares it with the core GP's posterior. The
server must listen on 127.0.0.1 only (``/proc/net/tcp``). Loopback traffic only.
"""

from __future__ import annotations

import asyncio
import json
import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from node_harness import Probe, start_node, stop_graph, write_params
from stipp_testing import Process, installed_executable

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes import map_view as mv
from stipp_planner.nodes.live_view_node import is_loopback, ros2msg_schema

NS = "live_view_test"
BOUNDS = (0.0, 100.0, 0.0, 100.0)
NX, NY = 10, 8
HYPER = GPHyperparameters(spatial_lengthscale=20.0, temporal_lengthscale=10.0,
                          outputscale=1.0, noise_variance=0.01)
SAMPLES = [(10.0 + 8 * i, 20.0 + 5 * i, 5.0 * i, math.cos(i / 3.0), 0.01) for i in range(8)]


def test_loopback_names() -> None:
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.3.2.1", "::1", "localhost"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "192.168.1.5", "::", "example.org"))


def test_schema_is_the_full_ros2msg_definition() -> None:
    from stipp_planner.bag import stipp_typestore

    text = ros2msg_schema(stipp_typestore(), "sensor_msgs/msg/Image").decode()
    assert text.startswith("std_msgs/Header header\n") and "MSG: builtin_interfaces/Time" in text


def listening_addresses(port: int) -> set[str]:
    """Local IPv4/IPv6 addresses with a LISTEN socket on ``port`` (``/proc/net/tcp*``)."""
    found = set()
    for name in ("tcp", "tcp6"):
        path = Path(f"/proc/net/{name}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.split(":")
            if state == "0A" and int(hexport, 16) == port:
                found.add(addr)
    return found


async def first_image(port: int, topic: str, min_stamp: float) -> tuple[str, dict, object]:
    """Connect as a Foxglove client; the first ``topic`` message stamped >= ``min_stamp``."""
    import websockets
    from mcap_ros2._dynamic import generate_dynamic

    async with websockets.connect(f"ws://127.0.0.1:{port}", open_timeout=30,
                                  subprotocols=["foxglove.sdk.v1",
                                                "foxglove.websocket.v1"]) as ws:
        channel = None
        while channel is None:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 60))
            if msg["op"] == "advertise":
                channel = next((c for c in msg["channels"] if c["topic"] == topic), None)
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 42, "channelId": channel["id"]}]}))
        decode = generate_dynamic(channel["schemaName"], channel["schema"])[
            channel["schemaName"]]
        while True:
            data = await asyncio.wait_for(ws.recv(), 60)
            if isinstance(data, str) or data[0] != 0x01:  # not a message data frame
                continue
            sub_id, _log_time = struct.unpack_from("<IQ", data, 1)
            assert sub_id == 42
            image = decode(data[13:])
            if image.header.stamp.sec + image.header.stamp.nanosec * 1e-9 >= min_stamp:
                return ws.subprotocol, channel, image


@pytest.mark.ros
def test_a_foxglove_client_decodes_the_live_map(tmp_path: Path) -> None:
    probe = Probe("live_view_test_probe")
    t0 = float(math.floor(probe.node.get_clock().now().nanoseconds * 1e-9)) - 100.0
    params = write_params(
        tmp_path / "mapper.yaml", "mapper", bounds=list(BOUNDS), mission_start=t0,
        grid_nx=NX, grid_ny=NY, posterior_period=0.2, map_view_period=0.2,
        spatial_lengthscale=20.0, temporal_lengthscale=10.0, stamp_tolerance=2.0)
    mapper = start_node("stipp_planner", "mapper", tmp_path, NS, params)
    live = Process([installed_executable("stipp_planner", "live_view"), "--ros-args", "-r",
                    f"__ns:=/{NS}", "-p", "port:=0"], tmp_path / "live_view.log")
    procs = (mapper, live)
    try:
        pub = probe.node.create_publisher(SampleMsg, f"/{NS}/samples", ros_io.QOS_SAMPLES)
        cloud_cls, _, cloud_qos = mv.VIEW_STREAMS[mv.TOPIC_SAMPLES]
        clouds = probe.record(cloud_cls, f"/{NS}/{mv.TOPIC_SAMPLES}", cloud_qos)
        probe.wait(lambda: pub.get_subscription_count() > 0, 60, "the mapper", procs)
        for x, y, t, value, noise in SAMPLES:
            msg = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id="test")
            msg.header.stamp = ros_io.seconds_to_stamp(t0 + t)
            msg.header.frame_id = "map"
            pub.publish(msg)
        probe.wait(lambda: any(c.width == len(SAMPLES) for c in clouds), 60,
                   "a samples cloud of every sample", procs)
        complete = min(ros_io.stamp_to_seconds(c.header.stamp) for c in clouds
                       if c.width == len(SAMPLES))
        probe.wait(lambda: re.search(r"serving \d+ topics on ws://127\.0\.0\.1:(\d+)",
                                     live.output()) is not None, 60, "the server", procs)
        port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", live.output()).group(1))
        assert listening_addresses(port) == {"0100007F"}, listening_addresses(port)

        topic = f"/{NS}/{mv.TOPIC_MEAN_IMAGE}"
        subprotocol, channel, image = asyncio.run(first_image(port, topic, complete))
        assert subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == (
            "cdr", "ros2msg", "sensor_msgs/msg/Image")
        assert (image.height, image.width, image.encoding) == (NY, NX, "32FC1")
        assert image.header.frame_id == "map"
        t = image.header.stamp.sec + image.header.stamp.nanosec * 1e-9 - t0
        gp = SpatioTemporalGP(HYPER)
        rows = np.array(SAMPLES)
        gp.add_observations(rows[:, :3], rows[:, 3], rows[:, 4])
        want, _ = gp.predict_grid(QueryGrid.regular(BOUNDS, (t, t), nx=NX, ny=NY, nt=1))
        got = np.frombuffer(bytes(image.data), dtype="<f4").reshape(NY, NX)
        np.testing.assert_allclose(got, want[0], rtol=1e-6, atol=1e-6)
        for p in procs:
            assert p.interrupt() == 0, p.output()  # Ctrl-C stops the server cleanly
    finally:
        stop_graph(procs, probe)


@pytest.mark.ros
def test_a_busy_port_is_one_clear_error(tmp_path: Path) -> None:
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        live = Process([installed_executable("stipp_planner", "live_view"), "--ros-args",
                        "-p", f"port:={port}"], tmp_path / "busy.log")
        assert live.popen.wait(60) == 2, live.output()
    assert f"cannot start: cannot serve on 127.0.0.1:{port}" in live.output()
