"""The geographic frame of a node: ``pose_source``, ``datum``, ``area`` and WGS-84 plan output.

What planner and mapper share for GPS vehicles (``docs/gps.md``): the parameters

* ``pose_source``: ``pose`` (``geometry_msgs/PoseStamped`` on ``vehicle/pose``, the map frame)
  or ``navsat`` (``sensor_msgs/NavSatFix`` on ``vehicle/fix``, projected at the datum);
* ``datum``: ``[latitude, longitude]`` [deg] of the map origin, required with ``navsat`` or a
  lat/lon ``area`` (:mod:`stipp_planner.geo.datum`: azimuthal equidistant, x east, y north,
  metres). Give every node the same one through one params file (``/**``);
* ``area``: the survey area in latitude/longitude (:mod:`stipp_planner.geo.area`); it sets
  ``bounds`` to its map-frame bounding rectangle and blocks points outside it like land.

A fix is admitted by :class:`~stipp_planner.geo.navsat.FixConverter` (no fix, non-finite:
rejected and counted) and then handed to the node's pose callback as a ``PoseStamped`` in the
map frame with the fix's stamp, so every rule of the pose path (frame, domain, land, time
order, jumps, the first pose starting the mission) applies to fixes unchanged.

With a datum the planner also publishes each plan as ``geographic_msgs/GeoPath`` on
``geo/waypoints`` (latched; each pose's header.stamp its planned arrival time, altitude NaN,
the map-frame orientation as ENU) and, with ``geo_waypoints_file``, writes it as GeoJSON.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter

from stipp_contract import ros_io
from stipp_planner.errors import ConfigError
from stipp_planner.geo.area import SurveyArea, load_area
from stipp_planner.geo.datum import Datum, parse_datum
from stipp_planner.geo.navsat import FixConverter
from stipp_planner.geo.waypoints import geographic_waypoints, plan_geojson, write_geojson

__all__ = ["POSE_SOURCES", "TOPIC_FIX", "TOPIC_GEO_WAYPOINTS", "GeoFrame", "declare_datum"]

#: sensor_msgs/NavSatFix of the vehicle (``pose_source: navsat``).
TOPIC_FIX = "vehicle/fix"
#: geographic_msgs/GeoPath of the plan, latched.
TOPIC_GEO_WAYPOINTS = "geo/waypoints"
POSE_SOURCES = ("pose", "navsat")


def declare_datum(node: Any) -> Datum | None:
    """Declare ``datum`` on ``node`` and return the datum it names (None if empty).

    Raises:
        ConfigError: If the value is not ``[latitude, longitude]`` in range.
    """
    # dynamic typing: [] (no datum) and [21.28, -157.85] (doubles) or [21, -157] are all fine.
    value = node.declare_parameter("datum", [], ParameterDescriptor(
        description="map origin [latitude, longitude] [deg] (WGS-84); the map frame is the "
        "azimuthal equidistant projection there, x east, y north [m]; [] for none (required "
        "with pose_source navsat or a lat/lon area)", read_only=True,
        dynamic_typing=True)).value
    if value is None:  # a params file's `datum: []` arrives unset
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(f"datum must be [latitude, longitude] in degrees, got {value!r}")
    return parse_datum(list(value))


class GeoFrame:
    """A node's geographic parameters, fix subscription and WGS-84 plan output.

    Construct it after the node's ``bounds`` parameter is declared and before anything reads
    ``bounds``: with an ``area`` it overrides them.

    Args:
        node: The planner or mapper node.
        plan_output: Declare ``geo_waypoints_file`` and publish ``geo/waypoints`` (planner).

    Raises:
        ConfigError: If ``pose_source`` is unknown, the datum is missing (with ``navsat``, an
            area or a ``geo_waypoints_file``) or invalid, or the area cannot be read.
    """

    def __init__(self, node: Any, plan_output: bool = False) -> None:
        self.node = node
        d = ros_io.declare
        self.pose_source = d(node, "pose_source", "pose",
                             "where the vehicle's position comes from: pose (PoseStamped on "
                             "vehicle/pose, map frame) | navsat (sensor_msgs/NavSatFix on "
                             "vehicle/fix, projected at datum)", read_only=True)
        if self.pose_source not in POSE_SOURCES:
            raise ConfigError(f"pose_source must be one of {list(POSE_SOURCES)}, got "
                              f"{self.pose_source!r}")
        self.datum = declare_datum(node)
        spec = d(node, "area", "", "survey area in latitude/longitude: '' (bounds) | "
                 "'box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX' | 'geojson:PATH' | 'plan:PATH' "
                 "(QGroundControl geofence); sets bounds, outside is blocked like land",
                 read_only=True)
        if self.pose_source == "navsat" and self.datum is None:
            parse_datum([], required=True)
        self.area: SurveyArea | None = load_area(spec, self.datum)
        self._counts: Counter[str] = Counter()
        self._fixes = None if self.datum is None else FixConverter(self.datum)
        if self.area is not None:
            b = [float(v) for v in self.area.bounds]
            node.set_parameters([Parameter("bounds", Parameter.Type.DOUBLE_ARRAY, b)])
            node.get_logger().info(
                f"area {spec!r}: bounds [{b[0]:.1f}, {b[1]:.1f}, {b[2]:.1f}, {b[3]:.1f}] m "
                f"around the datum ({self.datum.latitude:g}, {self.datum.longitude:g})")
        self._pub_geo = None
        self._geojson = ""
        if plan_output:
            self._geojson = d(node, "geo_waypoints_file", "",
                              "with a datum: also write each plan as GeoJSON to this file "
                              "('' for none)", read_only=True)
            if self._geojson and self.datum is None:
                raise ConfigError(f"geo_waypoints_file {self._geojson!r} writes the plan in "
                                  "WGS-84 and needs a datum: set datum to [latitude, longitude]")
            if self.datum is not None:
                self._pub_geo = self._geo_publisher()

    def _geo_publisher(self) -> Any:
        try:
            from geographic_msgs.msg import GeoPath
        except ImportError as exc:
            raise ConfigError("a datum is set, so the plan is published as "
                              "geographic_msgs/GeoPath, but geographic_msgs is not installed "
                              "(tools/setup.sh builds a fallback)") from exc
        return self.node.create_publisher(GeoPath, TOPIC_GEO_WAYPOINTS, ros_io.QOS_LATCHED)

    # Inputs ---------------------------------------------------------------------------

    def within_area(self, free: Any) -> Any:
        """``free`` (a Region, a predicate or None) restricted to the area, if there is one.

        Plan legs keep the node's ``clearance`` (if it has one) from the area's boundary too.
        """
        if self.area is None:
            return free
        clearance = (self.node.get_parameter("clearance").value
                     if self.node.has_parameter("clearance") else 0.0)
        return self.area.region(clearance).intersect(free)

    @property
    def counts(self) -> Counter[str]:
        """``fixes_accepted``, ``fix_rejected_<reason>`` (navsat) and output failures."""
        out = Counter(self._counts)
        if self.pose_source == "navsat" and self._fixes is not None:
            out.update(self._fixes.counts)
        return out

    def subscribe_position(self, guard: Any, on_pose: Any) -> Any:
        """Subscribe the vehicle's position: ``vehicle/pose`` or (navsat) ``vehicle/fix``.

        Args:
            guard: The node's callback guard, ``guard(name, callback) -> callback``.
            on_pose: The node's ``PoseStamped`` callback; fixes reach it converted.
        """
        if self.pose_source == "pose":
            return ros_io.robot_subscription(self.node, PoseStamped, ros_io.TOPIC_POSE,
                                             guard("pose", on_pose),
                                             ros_io.QOS_POSE_SUBSCRIPTION)
        from sensor_msgs.msg import NavSatFix

        def on_fix(fix: NavSatFix) -> None:
            pose = self.fix_to_pose(fix)
            if pose is not None:
                on_pose(pose)

        return ros_io.robot_subscription(self.node, NavSatFix, TOPIC_FIX, guard("fix", on_fix),
                                         ros_io.QOS_POSE_SUBSCRIPTION)

    def fix_to_pose(self, fix: Any) -> PoseStamped | None:
        """A NavSatFix as a PoseStamped in the map frame, or None (rejected, counted, logged)."""
        assert self._fixes is not None  # noqa: S101 - navsat requires a datum
        out = self._fixes.convert(fix.status.status, fix.latitude, fix.longitude)
        if isinstance(out[0], str):
            self.node.get_logger().warn(f"rejected fix ({out[0]}): {out[1]}",
                                        throttle_duration_sec=5.0)
            return None
        pose = PoseStamped()
        pose.header.stamp = fix.header.stamp
        pose.header.frame_id = self.node.get_parameter("frame_id").value
        pose.pose.position.x, pose.pose.position.y = float(out[0]), float(out[1])
        pose.pose.orientation.w = 1.0
        return pose

    # Outputs --------------------------------------------------------------------------

    def publish_plan(self, path: Any) -> None:
        """Publish a nav_msgs/Path of the plan as GeoPath (and GeoJSON), if there is a datum."""
        if self._pub_geo is None or self.datum is None or not path.poses:
            return
        from geographic_msgs.msg import GeoPath, GeoPoseStamped

        xyt = np.array([[p.pose.position.x, p.pose.position.y,
                         ros_io.stamp_to_seconds(p.header.stamp)] for p in path.poses])
        geo = geographic_waypoints(xyt, self.datum)
        msg = GeoPath()
        msg.header.stamp = path.header.stamp
        msg.header.frame_id = "wgs84"
        for p, (lat, lon, _) in zip(path.poses, geo, strict=True):
            g = GeoPoseStamped()
            g.header = p.header
            g.pose.position.latitude, g.pose.position.longitude = float(lat), float(lon)
            g.pose.position.altitude = math.nan
            g.pose.orientation = p.pose.orientation
            msg.poses.append(g)
        self._pub_geo.publish(msg)
        if self._geojson:
            try:
                write_geojson(self._geojson, plan_geojson(
                    geo, self.datum, ros_io.stamp_to_seconds(path.header.stamp)))
            except OSError as exc:
                self._counts["geojson_write_failed"] += 1
                self.node.get_logger().error(f"cannot write {self._geojson}: {exc}",
                                             throttle_duration_sec=30.0)
