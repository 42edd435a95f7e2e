"""The plan in WGS-84: waypoints as latitude/longitude for autopilots and GIS.

Autopilots (ArduPilot, PX4) and ground stations take missions in WGS-84. The planner's
waypoints (Booth & Carpin, Sec. "Path selection and planning": the first points of the chosen
path, each with its planned arrival time) are inverted through the datum's projection
(:mod:`~stipp_planner.geo.datum`) and written as a GeoJSON ``FeatureCollection``: one
``LineString`` of the whole plan and one ``Point`` per waypoint with its arrival time
(RFC 7946: positions are ``[longitude, latitude]``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from stipp_contract.errors import InvalidInputError
from stipp_planner.geo.datum import Datum

__all__ = ["geographic_waypoints", "plan_geojson", "write_geojson"]


def geographic_waypoints(waypoints: Any, datum: Datum) -> np.ndarray:
    """Map waypoints ``(x, y, t)`` as ``(latitude, longitude, t)``.

    Args:
        waypoints: ``n x 3`` array of x east [m], y north [m], arrival time [s].
        datum: The map frame's origin.

    Returns:
        ``n x 3`` array of latitude [deg], longitude [deg], arrival time [s].

    Raises:
        InvalidInputError: If ``waypoints`` is not ``n x 3`` or holds non-finite values.
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 3 or not np.all(np.isfinite(wp)):
        raise InvalidInputError(f"waypoints must be a finite n x 3 array, got shape {wp.shape}")
    lat, lon = datum.to_geographic(wp[:, 0], wp[:, 1])
    return np.column_stack([lat, lon, wp[:, 2]])


def plan_geojson(geo: Any, datum: Datum, stamp: float) -> dict[str, Any]:
    """A plan as a GeoJSON ``FeatureCollection``.

    Args:
        geo: ``n x 3`` latitude [deg], longitude [deg], arrival time [s, ROS time].
        datum: The datum (recorded in the collection's properties).
        stamp: Time the plan was made, ``t_k`` [s, ROS time].

    Returns:
        The collection: a ``LineString`` feature of the plan, then one ``Point`` per waypoint
        with properties ``index`` and ``arrival_time`` [s].
    """
    g = np.asarray(geo, dtype=float).reshape(-1, 3)
    line = [[float(lon), float(lat)] for lat, lon, _ in g]
    features: list[dict[str, Any]] = [{
        "type": "Feature", "geometry": {"type": "LineString", "coordinates": line},
        "properties": {"name": "plan", "stamp": float(stamp)}}]
    for i, (lat, lon, t) in enumerate(g):
        features.append({"type": "Feature",
                         "geometry": {"type": "Point", "coordinates": [float(lon), float(lat)]},
                         "properties": {"index": i, "arrival_time": float(t)}})
    return {"type": "FeatureCollection", "features": features,
            "properties": {"datum": [datum.latitude, datum.longitude], "stamp": float(stamp)}}


def write_geojson(path: str | os.PathLike[str], doc: dict[str, Any]) -> None:
    """Write a GeoJSON document atomically (a reader never sees half a plan).

    Raises:
        OSError: If the file cannot be written.
    """
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    os.replace(tmp, target)
