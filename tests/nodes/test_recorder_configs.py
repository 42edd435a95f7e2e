"""The recorder keeps every node's latched ``survey/config``, however many nodes latch on it.

field_sim, mapper and planner each latch their parameters on ``survey/config`` (one keyless
topic, three writers). A recorder that subscribes with depth 1 keeps only one of the three
latched messages it is sent on matching. Ten recorders in a row, each started after the three
writers latched, must each record all three.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
import rclpy
import yaml
from rclpy.serialization import deserialize_message
from stipp_testing import Process, installed_executable, wait_for

from stipp_contract import ros_io
from stipp_msgs.msg import SurveyConfig
from stipp_planner.bag import BagReader
from stipp_planner.errors import StippError

pytestmark = pytest.mark.ros

NODES = ("field_sim", "mapper", "planner")


def recorded_configs(bag: Path, topic: str) -> set[str]:
    """Node names of the configs in the bag's first split so far (empty while none flushed)."""
    splits = sorted(bag.glob(f"{bag.name}_*"))
    if not splits:
        return set()
    try:
        msgs = BagReader(splits[0]).messages([topic])
    except StippError:  # the split is still being written
        return set()
    return {next(iter(yaml.safe_load(deserialize_message(m.data, SurveyConfig)
                                     .parameters_yaml))) for m in msgs}


def record_once(tmp_path: Path, ns: str, name: str, nodes: list[Any], pubs: list[Any]) -> set[str]:
    """Start a recorder, wait until it has the configs (or 30 s), stop it; the configs."""
    topic = f"/{ns}/survey/config"
    rec = Process([installed_executable("stipp_planner", "recorder"), "--ros-args",
                   "-r", f"__ns:=/{ns}", "-p", f"bag_dir:={tmp_path}", "-p", f"bag_name:={name}"],
                  tmp_path / f"{name}.log")
    try:
        def matched() -> bool:
            for node in nodes:
                rclpy.spin_once(node, timeout_sec=0.01)
            return all(p.get_subscription_count() > 0 for p in pubs) and \
                f"first message on {topic}" in rec.output()
        wait_for(matched, 60, "the recorder matched to the three writers")
        try:
            wait_for(lambda: recorded_configs(tmp_path / name, topic) == set(NODES), 30,
                     f"{name}: the configs of {NODES}")
        except TimeoutError:
            pass  # the assertion below says which are missing
    finally:
        rec.interrupt()
    return recorded_configs(tmp_path / name, topic)


def test_every_nodes_config_in_ten_recordings(tmp_path: Path) -> None:
    ns = f"rec_configs_{os.getpid()}"
    rclpy.init()
    nodes = [rclpy.create_node(name, namespace=ns) for name in NODES]
    pubs = []
    try:
        for node in nodes:
            pub = node.create_publisher(SurveyConfig, ros_io.TOPIC_SURVEY_CONFIG,
                                        ros_io.QOS_LATCHED)
            msg = SurveyConfig(planner="IIG-ST", scenario="advection_diffusion")
            msg.parameters_yaml = ros_io.parameters_yaml(node.get_name(), {"x": 1.0})
            pub.publish(msg)
            pubs.append(pub)
        for i in range(10):
            assert record_once(tmp_path, ns, f"s{i}", nodes, pubs) == set(NODES), f"bag s{i}"
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
