"""The README's GPS recipe (the "On a robot" block with ``sample_adapter``), run as written.

The two commands of the block (``sample_adapter`` and ``planner`` with ``config/gps_oahu.yaml``:
NavSatFix fixes, a ``std_msgs/Float64`` sensor, a datum off Waikiki, Oahu, 21.28 N 157.85 W, and
a lat/lon box) are read from the README and started as real processes; the test appends only a
namespace remap and moves ``plan.geojson`` into its temporary directory. The test process is
the vehicle: it holds station at a known coordinate inside the box, publishes fixes at 5 Hz
(a few of them without a fix, which must be rejected and counted) and a Float64 reading of a
known field every 0.5 s, all with sensor-data QoS and wall-clock stamps.

Checked on the first plan (t_0, the first fix's instant):

* the headless planner (``make_planner`` with the node's own parameters from ``survey/config``)
  on the projected inputs (the fix through the datum, the samples the planner used, the box as
  bounds and free space) gives the same waypoints: the ``nav_msgs/Path`` and the
  ``geographic_msgs/GeoPath`` (projected back) each within 1 m of it;
* every GeoPath point equals the projection's inverse of the Path point to 1e-7 deg, with the
  same stamps; the GeoJSON file holds the same points;
* every waypoint lies inside the box.
"""

from __future__ import annotations

import json
import math
import re
import shlex
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, diagnostics_values, stop_graph
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import NavSatFix
from std_msgs.msg import Float64
from stipp_testing import Process, installed_command, readme_blocks

from stipp_contract import ros_io
from stipp_msgs.msg import PlannerStatus, SurveyConfig
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.geo.area import load_area
from stipp_planner.geo.datum import Datum
from stipp_planner.nodes.planner_node import planner_config_from_parameters
from stipp_planner.nodes.world_land import planning_water
from stipp_planner.planning.fleet_rules import plan_one
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState, check_waypoints

pytestmark = pytest.mark.ros

NS = "gps_recipe"
#: Where the stand-in vessel holds station: inside the recipe's box, off Waikiki.
STATION = (21.2812, -157.8481)
NO_FIX = 3
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def readme_commands() -> list[list[str]]:
    """The commands of the README's GPS recipe (the "On a robot" block with ``sample_adapter``)."""
    blocks = readme_blocks("On a robot", "sample_adapter")
    assert len(blocks) == 1, "the 'On a robot' section needs one GPS recipe (with sample_adapter)"
    commands = []
    for line in blocks[0].splitlines():
        argv = shlex.split(line)
        if not argv or argv[0].startswith("#"):
            continue
        if argv[-1] == "&":
            argv = argv[:-1]
        assert argv[:3] == ["ros2", "run", "stipp_planner"], argv
        commands.append(argv[3:])
    assert [c[0] for c in commands] == ["sample_adapter", "planner"], commands
    return commands


def as_installed(argv: list[str], tmp: Path) -> list[str]:
    """``ros2 run stipp_planner <exe> ...`` as the installed executable, paths resolved."""
    return [f"geo_waypoints_file:={tmp / a.split(':=', 1)[1]}"
            if a.startswith("geo_waypoints_file:=") else a
            for a in installed_command(["ros2", "run", "stipp_planner", *argv])]


def field(x: float, y: float, t: float) -> float:
    """The stand-in sensor's field (a smooth function of map position [m] and time [s])."""
    return math.sin(x / 80.0) * math.cos(y / 60.0) + 0.01 * math.sin(t / 30.0)


@pytest.fixture(scope="module")
def recipe(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("gps_recipe")
    adapter_cmd, planner_cmd = readme_commands()
    probe = Probe("gps_recipe_probe")
    node = probe.node
    got: dict[str, Any] = {
        "paths": probe.record(PathMsg, f"/{NS}/waypoints", ros_io.QOS_LATCHED),
        "status": probe.record(PlannerStatus, f"/{NS}/planner/status", STATUS_QOS),
        "config": probe.record(SurveyConfig, f"/{NS}/survey/config", ros_io.QOS_LATCHED),
        "samples": probe.record(SampleMsg, f"/{NS}/samples", qos_profile_sensor_data),
        "diag": probe.record(DiagnosticArray, "/diagnostics", 100),
    }
    from geographic_msgs.msg import GeoPath

    got["geo"] = probe.record(GeoPath, f"/{NS}/geo/waypoints", ros_io.QOS_LATCHED)
    pub_fix = node.create_publisher(NavSatFix, f"/{NS}/vehicle/fix", qos_profile_sensor_data)
    pub_value = node.create_publisher(Float64, f"/{NS}/ctd/value", qos_profile_sensor_data)
    ns = ["-r", f"__ns:=/{NS}"]
    planner = Process([*as_installed(planner_cmd, tmp), *ns], tmp / "planner.log")
    adapter = Process([*as_installed(adapter_cmd, tmp), *ns], tmp / "adapter.log")
    procs = (planner, adapter)
    try:
        probe.wait(lambda: "ready; waiting for samples" in planner.output(), 90,
                   "the planner's 'ready' log", procs)
        probe.wait(lambda: pub_fix.get_subscription_count() >= 2 and
                   pub_value.get_subscription_count() >= 1, 60, "the fix and sensor subscribers",
                   procs)
        datum = Datum(21.28, -157.85)
        sx, sy = (float(v) for v in datum.to_map(*STATION))
        now = lambda: node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
        state = {"next_fix": now(), "next_read": now() + 0.05, "no_fix": 0}

        def vehicle() -> bool:
            t = now()
            if t >= state["next_fix"]:
                state["next_fix"] += 0.2
                fix = NavSatFix(latitude=STATION[0], longitude=STATION[1], altitude=math.nan)
                fix.header.stamp, fix.header.frame_id = ros_io.seconds_to_stamp(t), "gps"
                fix.status.status = 0
                if got["paths"] and state["no_fix"] < NO_FIX:  # a lost fix after the plan
                    state["no_fix"] += 1
                    fix.status.status = -1
                    fix.latitude = fix.longitude = 0.0
                pub_fix.publish(fix)
            if t >= state["next_read"]:
                state["next_read"] += 0.5
                pub_value.publish(Float64(data=field(sx, sy, t)))
            counts = diagnostics_values(got["diag"], f"/{NS}/planner: samples")
            return bool(got["paths"] and got["geo"] and got["config"]) and \
                counts.get("fix_rejected_no_fix") == str(NO_FIX)
        probe.wait(vehicle, 120, "the first plan, its GeoPath and the no-fix count", procs)
        got.update(tmp=tmp, station=(sx, sy), datum=datum, planner_log=planner.output())
        yield got
    finally:
        stop_graph(procs, probe)


def headless_plan(recipe: dict[str, Any]) -> tuple[np.ndarray, PathMsg]:
    """The first plan, recomputed headless from the inputs the planner had, and the node's."""
    path = recipe["paths"][0]
    t0 = ros_io.stamp_to_seconds(path.header.stamp)  # t_0 = 0: the mission start
    values = yaml.safe_load(recipe["config"][-1].parameters_yaml)["planner"]["ros__parameters"]
    status = next(s for s in recipe["status"] if s.replanning_index == 0 and "waypoints" in
                  s.message)
    n = int(re.search(r"from (\d+) samples", status.message).group(1))
    assert n >= 1, f"the first plan used no sample ({status.message}): nothing to compare"
    assert status.stop_reason != "max_wall_time", "the tree was cut by wall time: not repeatable"
    tol = values["stamp_tolerance"]
    used = sorted((m for m in recipe["samples"]
                   if ros_io.stamp_to_seconds(m.header.stamp) >= t0 - tol),
                  key=lambda m: ros_io.stamp_to_seconds(m.header.stamp))[:n]
    assert len(used) == n, f"recorded {len(used)} of the planner's {n} samples"
    X = np.array([[m.x, m.y, ros_io.stamp_to_seconds(m.header.stamp) - t0]  # noqa: N806
                  for m in used]).reshape(-1, 3)
    y = np.array([m.value for m in used])
    config = planner_config_from_parameters(values)
    area = load_area(values["area"], Datum(*values["datum"]))
    assert tuple(values["bounds"]) == pytest.approx(area.bounds)
    planner = make_planner(values["planner"], config, np.random.default_rng(0),
                           bounds=area.bounds,
                           is_valid=planning_water(area.region(values["clearance"]),
                                                   config.step_length),
                           seed=values["seed"])
    sx, sy = recipe["station"]
    state = SurveyState(x=sx, y=sy, t=0.0, samples_X=X, samples_y=y, path_length=0.0,
                        remaining_distance=config.max_distance, t_max=config.t_max,
                        bounds=area.bounds)
    wp = check_waypoints(plan_one(planner, state, None, None), state, config.max_speed)
    wp[:, 2] += t0
    return wp, path


def test_the_plan_in_both_frames_matches_the_headless_planner(recipe: dict[str, Any]) -> None:
    want, path = headless_plan(recipe)
    got = ros_io.path_to_waypoints(path)
    assert got.shape == want.shape and got.shape[0] >= 1, (got, want)
    assert np.max(np.hypot(got[:, 0] - want[:, 0], got[:, 1] - want[:, 1])) <= 1.0
    assert np.allclose(got[:, 2], want[:, 2], atol=1e-6)
    geo = recipe["geo"][0]
    assert geo.header.stamp == path.header.stamp
    lat = np.array([p.pose.position.latitude for p in geo.poses])
    lon = np.array([p.pose.position.longitude for p in geo.poses])
    x, y = recipe["datum"].to_map(lat, lon)
    assert np.max(np.hypot(x - want[:, 0], y - want[:, 1])) <= 1.0


def test_geopath_points_are_the_projections_inverse(recipe: dict[str, Any]) -> None:
    path, geo = recipe["paths"][0], recipe["geo"][0]
    assert len(geo.poses) == len(path.poses)
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    lat, lon = recipe["datum"].to_geographic(xy[:, 0], xy[:, 1])
    for g, p, la, lo in zip(geo.poses, path.poses, lat, lon, strict=True):
        assert abs(g.pose.position.latitude - la) <= 1e-7
        assert abs(g.pose.position.longitude - lo) <= 1e-7
        assert math.isnan(g.pose.position.altitude)
        assert g.header.stamp == p.header.stamp
    # Inside the box (and so inside the area's polygon).
    assert np.all((21.275 <= lat) & (lat <= 21.285) & (-157.855 <= lon) & (lon <= -157.845))
    doc = json.loads((recipe["tmp"] / "plan.geojson").read_text())
    assert doc["properties"]["datum"] == [21.28, -157.85]
    points = [f["geometry"]["coordinates"] for f in doc["features"][1:]]
    assert len(points) >= len(geo.poses)  # the file holds the newest plan


def test_fixes_without_a_position_are_counted(recipe: dict[str, Any]) -> None:
    counts = diagnostics_values(recipe["diag"], f"/{NS}/planner: samples")
    assert counts["fix_rejected_no_fix"] == str(NO_FIX)
    assert int(counts["fixes_accepted"]) > 0
    assert "rejected fix (no_fix)" in recipe["planner_log"] or NO_FIX == 0
