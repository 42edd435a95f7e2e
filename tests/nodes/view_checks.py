"""Checks of a recorded survey's views: the shipped Foxglove layout and RViz config, map_view/*.

Structural only: the layout and the config are read as files and every topic they name is
looked up in a recorded bag, with the type its panel or display draws and the type the
recorder's contract (``recorder_node.STREAMS``) gives it. Neither application runs here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from stipp_contract import ros_io
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes import map_view as mv
from stipp_planner.nodes.recorder_node import STREAMS

#: Types each Foxglove panel draws (3D: the ROS types its scene renders).
FOXGLOVE_PANEL_TYPES = {
    "3D": {"nav_msgs/msg/OccupancyGrid", "sensor_msgs/msg/PointCloud2",
           "visualization_msgs/msg/MarkerArray", "geometry_msgs/msg/PoseStamped",
           "nav_msgs/msg/Path"},
    "Image": {"sensor_msgs/msg/Image"},
    "Plot": None,  # any type with the plotted numeric field
    "RawMessages": None,
}
#: The RViz 2 default display classes the config uses -> the one type each subscribes.
RVIZ_DISPLAY_TYPES = {
    "rviz_default_plugins/Map": "nav_msgs/msg/OccupancyGrid",
    "rviz_default_plugins/PointCloud2": "sensor_msgs/msg/PointCloud2",
    "rviz_default_plugins/Pose": "geometry_msgs/msg/PoseStamped",
    "rviz_default_plugins/Path": "nav_msgs/msg/Path",
    "rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
    "rviz_default_plugins/Image": "sensor_msgs/msg/Image",
}
#: What a survey view must show (issue 28): mean, std, samples, vehicle, plan, tree, curve,
#: status. RViz's default displays cannot draw the last two (docs/visualisation.md).
REQUIRED = {"/map_view/mean", "/map_view/std", "/map_view/samples", "/vehicle/pose",
            "/waypoints", "/planner/tree", "/map_view/mean_variance", "/planner/status"}
RVIZ_CANNOT = {"/map_view/mean_variance", "/planner/status"}


def share_file(relative: str) -> Path:
    """An installed file of stipp_planner's share directory."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("stipp_planner")) / relative


def foxglove_topics(path: Path) -> dict[str, list[tuple[str, str | None]]]:
    """Topic -> [(panel kind, message field plotted or None)] of a Foxglove layout file."""
    layout = json.loads(path.read_text())
    found: dict[str, list[tuple[str, str | None]]] = {}
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!", 1)[0]
        assert kind in FOXGLOVE_PANEL_TYPES, f"unexpected panel {panel_id}"
        if kind == "3D":
            for topic in config["topics"]:
                found.setdefault(topic, []).append((kind, None))
        elif kind == "Image":
            found.setdefault(config["imageMode"]["imageTopic"], []).append((kind, None))
        elif kind == "Plot":
            for series in config["paths"]:
                topic, _, fieldname = series["value"].partition(".")
                found.setdefault(topic, []).append((kind, fieldname))
        else:
            topic, _, fieldname = config["topicPath"].partition(".")
            found.setdefault(topic, []).append((kind, fieldname or None))
    # Every panel of configById is placed in the mosaic, and nothing else is.
    placed: list[str] = []

    def walk(node: Any) -> None:
        if isinstance(node, str):
            placed.append(node)
        else:
            walk(node["first"])
            walk(node["second"])
    walk(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"]), placed
    return found


def rviz_topics(path: Path) -> dict[str, tuple[str, dict[str, str]]]:
    """Topic -> (display class, its Topic QoS settings) of an RViz 2 config file."""
    config = yaml.safe_load(path.read_text())
    found = {}
    for display in config["Visualization Manager"]["Displays"]:
        if "Topic" in display:
            topic = display["Topic"]
            found[topic["Value"]] = (display["Class"], topic)
    return found


def check_configs_against_bag(types: dict[str, str], messages: dict[str, list[Any]],
                              ns: str) -> None:
    """Every topic of both shipped files is in the bag with the type its view draws.

    Args:
        types: Fully qualified topic -> ROS type name, of the topics with messages in the bag.
        messages: Fully qualified topic -> decoded messages.
        ns: The survey's namespace in the bag (the files name the root namespace's topics).
    """
    fox = foxglove_topics(share_file("foxglove/survey.json"))
    assert REQUIRED <= set(fox), REQUIRED - set(fox)
    for topic, uses in fox.items():
        full = f"/{ns}{topic}"
        contract = STREAMS[topic.lstrip("/")][1]
        assert types.get(full) == contract, (topic, types.get(full), contract)
        for kind, fieldname in uses:
            allowed = FOXGLOVE_PANEL_TYPES[kind]
            assert allowed is None or contract in allowed, (topic, kind, contract)
            if kind == "Plot":  # the plotted field exists and is a number
                value = getattr(messages[full][-1], fieldname)
                assert isinstance(value, float), (topic, fieldname, value)

    rviz = rviz_topics(share_file("rviz/survey.rviz"))
    assert REQUIRED - RVIZ_CANNOT <= set(rviz), (REQUIRED - RVIZ_CANNOT) - set(rviz)
    for topic, (cls, qos) in rviz.items():
        full = f"/{ns}{topic}"
        _, contract, offered = STREAMS[topic.lstrip("/")]
        assert RVIZ_DISPLAY_TYPES[cls] == contract == types.get(full), (topic, cls, contract)
        # The display's subscription asks no more than the publisher offers.
        if qos["Reliability Policy"] == "Reliable":
            assert offered.reliability == ros_io.QOS_LATCHED.reliability, topic
        if qos["Durability Policy"] == "Transient Local":
            assert offered.durability == ros_io.QOS_LATCHED.durability, topic


def check_mean_image(messages: dict[str, list[Any]], ns: str, hyper: GPHyperparameters,
                     samples: np.ndarray, noise: np.ndarray) -> float:
    """The newest ``map_view/mean_image`` equals the posterior mean of the recorded samples.

    The samples in that posterior are the first ``width`` recorded ones, ``width`` of the
    ``map_view/samples`` cloud of the same stamp (checked against the recorded positions);
    the grid's geometry and survey time are the ``posterior`` FieldGrid's of that stamp.

    Args:
        messages: Fully qualified topic -> decoded messages (mcap-ros2 objects).
        ns: The survey's namespace.
        hyper: The mapper's kernel.
        samples: ``(n, 4)`` recorded samples ``x, y, t, value`` in stamp order.
        noise: ``(n,)`` their noise variances.

    Returns:
        The largest absolute difference.
    """
    def stamp(m: Any) -> float:
        return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9

    image = messages[f"/{ns}/{mv.TOPIC_MEAN_IMAGE}"][-1]
    s = stamp(image)
    cloud = next(c for c in messages[f"/{ns}/{mv.TOPIC_SAMPLES}"] if stamp(c) == s)
    posterior = next(p for p in messages[f"/{ns}/posterior"] if stamp(p) == s)
    n = cloud.width
    assert n > 0 and image.encoding == "32FC1" and image.header.frame_id == "map"
    pts = np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 4)
    np.testing.assert_allclose(pts[:, :2], samples[:n, :2], rtol=1e-6)
    gp = SpatioTemporalGP(hyper)
    gp.add_observations(samples[:n, :3], samples[:n, 3], noise[:n])
    t = posterior.field_time
    nx, ny = posterior.width, posterior.height
    bounds = (posterior.origin_x, posterior.origin_x + nx * posterior.resolution,
              posterior.origin_y, posterior.origin_y + ny * posterior.resolution_y)
    want, _ = gp.predict_grid(QueryGrid.regular(bounds, (t, t), nx=nx, ny=ny, nt=1))
    got = np.frombuffer(bytes(image.data), dtype="<f4").reshape(image.height, image.width)
    assert got.shape == (ny, nx)
    err = float(np.max(np.abs(got - want[0])))
    assert err <= 1e-6, err
    return err
