"""A lat/lon survey area in real mapper and planner processes: bounds, and outside blocked.

The mapper gets a QGroundControl ``.plan`` geofence and the planner a GeoJSON polygon (the same
triangle off Oahu); both take a datum. Checked: the nodes' ``bounds`` become the triangle's
projected bounding rectangle; samples inside the rectangle but outside the triangle are rejected
as ``on_land``; a fix outside the triangle is rejected as ``on_land`` by the planner, and one
stamped before the last accepted fix as ``time_reversed``; every waypoint of its first plan lies
inside the triangle.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, start_node, stop_graph, write_params
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import NavSatFix

from stipp_contract import ros_io
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.geo.area import load_area
from stipp_planner.geo.datum import Datum

pytestmark = pytest.mark.ros

NS = "gps_area"
DATUM = (21.28, -157.85)
TRIANGLE = [(21.272, -157.858), (21.272, -157.842), (21.288, -157.85)]  # (lat, lon)


@pytest.fixture(scope="module")
def nodes(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("gps_area")
    plan = tmp / "mission.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "geoFence": {"version": 2, "polygons": [
        {"inclusion": True, "version": 1, "polygon": [list(p) for p in TRIANGLE]}]}}))
    ring = [[lon, lat] for lat, lon in TRIANGLE + TRIANGLE[:1]]
    geojson = tmp / "area.geojson"
    geojson.write_text(json.dumps({"type": "Feature", "properties": {},
                                   "geometry": {"type": "Polygon", "coordinates": [ring]}}))
    probe = Probe("gps_area_probe")
    mapper = start_node("stipp_planner", "mapper", tmp, NS, write_params(
        tmp / "mapper.yaml", "mapper", datum=list(DATUM), area=f"plan:{plan}", grid_nx=5,
        grid_ny=5), robot_qos=True)
    planner = start_node("stipp_planner", "planner", tmp, NS, write_params(
        tmp / "planner.yaml", "planner", datum=list(DATUM), area=f"geojson:{geojson}",
        pose_source="navsat", max_speed=2.0, grid_nx=8, grid_ny=8, grid_nt=10,
        max_iterations=40, max_wall_time=30.0, sample_wait_timeout=1.0), robot_qos=True)
    procs = (mapper, planner)
    try:
        probe.wait(lambda: "ready; waiting for samples" in planner.output() and
                   "mapper ready" in mapper.output(), 90, "mapper and planner", procs)
        yield {"probe": probe, "procs": procs, "area": load_area(f"plan:{plan}",
                                                                 Datum(*DATUM))}
    finally:
        stop_graph(procs, probe)


def test_bounds_follow_the_polygon(nodes: dict[str, Any]) -> None:
    probe, area = nodes["probe"], nodes["area"]
    for name in ("mapper", "planner"):
        bounds = probe.get_parameter(f"/{NS}/{name}", "bounds")
        assert bounds == pytest.approx(list(area.bounds), abs=1e-6), name


def test_outside_the_polygon_is_blocked(nodes: dict[str, Any]) -> None:
    probe, area = nodes["probe"], nodes["area"]
    node = probe.node
    diag = probe.record(DiagnosticArray, "/diagnostics", 100)
    paths = probe.record(PathMsg, f"/{NS}/waypoints", ros_io.QOS_LATCHED)
    pub_fix = node.create_publisher(NavSatFix, f"/{NS}/vehicle/fix", qos_profile_sensor_data)
    pub_sample = node.create_publisher(SampleMsg, f"/{NS}/samples", qos_profile_sensor_data)
    probe.wait(lambda: pub_fix.get_subscription_count() >= 1 and
               pub_sample.get_subscription_count() >= 2, 60, "subscribers", nodes["procs"])
    xmin, xmax, ymin, ymax = area.bounds
    inside = (0.5 * (xmin + xmax), ymin + 0.3 * (ymax - ymin))
    corner = (xmin + 30.0, ymax - 30.0)  # in the rectangle, outside the triangle
    assert area.contains(*inside) and not area.contains(*corner)
    datum = Datum(*DATUM)
    now = lambda: node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
    state = {"next": now(), "i": 0}

    def step() -> bool:
        t = now()
        if t >= state["next"]:
            state["next"] += 0.2
            i = state["i"] = state["i"] + 1
            lat, lon = datum.to_geographic(*(corner if i == 3 else inside))
            fix = NavSatFix(latitude=float(lat), longitude=float(lon), altitude=math.nan)
            # The pose rules hold for fixes: one stamped before the last accepted is refused.
            fix.header.stamp = ros_io.seconds_to_stamp(t - 5.0 if i == 5 else t)
            pub_fix.publish(fix)
            if i <= 6:  # three samples inside, three outside
                x, y = inside if i % 2 else corner
                msg = SampleMsg(x=x, y=y, value=0.1 * i, noise_variance=0.01, sensor_id="t")
                msg.header.stamp, msg.header.frame_id = ros_io.seconds_to_stamp(t), "map"
                pub_sample.publish(msg)
        m = diagnostics_values(diag, f"/{NS}/mapper: samples")
        p = diagnostics_values(diag, f"/{NS}/planner: samples")
        return bool(paths) and m.get("on_land") == "3" and m.get("accepted") == "3" and \
            p.get("pose_rejected_on_land") == "1" and p.get("pose_rejected_time_reversed") == "1"
    probe.wait(step, 120, "the counts and a plan", nodes["procs"])
    wp = ros_io.path_to_waypoints(paths[0])
    assert wp.shape[0] >= 1
    assert np.all(area.contains(wp[:, 0], wp[:, 1])), wp
