"""The survey area in latitude/longitude: a box, a GeoJSON polygon or a QGroundControl geofence.

Field teams get their mission area as geographic coordinates: a bounding box, a GeoJSON polygon
drawn in a GIS, or the inclusion geofence of a QGroundControl ``.plan`` file. Projected into a
datum's map frame (:mod:`~stipp_planner.geo.datum`) it gives the planner's domain (Booth &
Carpin, Sec. "Problem formulation": the bounded region the vehicle surveys): its bounding
rectangle becomes ``bounds``, and points outside the polygon are blocked like land. The polygon
is projected vertex by vertex, its edges sampled densely first (every ~1/64 of the edge), so
the straight lat/lon edges follow the projection (at survey scale the difference is below a
centimetre).

Formats (``area`` parameter):

* ``box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX`` [deg];
* ``geojson:PATH``: a GeoJSON ``Polygon`` or ``MultiPolygon`` geometry, a ``Feature`` holding
  one, or a ``FeatureCollection`` whose first polygon feature is used (RFC 7946: positions are
  ``[longitude, latitude]``);
* ``plan:PATH``: a QGroundControl plan's ``geoFence.polygons`` entries with ``inclusion: true``
  (their ``polygon`` vertices are ``[latitude, longitude]``); several are united.

References: RFC 7946 (GeoJSON); QGroundControl "Plan File Format"
(https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape

from stipp_contract.errors import ConfigError, InvalidInputError
from stipp_contract.segments import Region
from stipp_planner.geo.datum import Datum

__all__ = ["SurveyArea", "load_area", "parse_area"]

_DENSIFY = 64


@dataclass(frozen=True)
class SurveyArea:
    """A survey area: its geographic polygon and its projection into the map frame.

    Attributes:
        geographic: The area in (longitude, latitude) [deg] (shapely, GeoJSON axis order).
        polygon: The area in the map frame (x east, y north) [m].
    """

    geographic: Polygon | MultiPolygon
    polygon: Polygon | MultiPolygon

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """The map-frame bounding rectangle ``(xmin, xmax, ymin, ymax)`` [m]."""
        xmin, ymin, xmax, ymax = self.polygon.bounds
        return float(xmin), float(xmax), float(ymin), float(ymax)

    def contains(self, x: Any, y: Any) -> np.ndarray:
        """Whether map points lie inside the area (its boundary included).

        Args:
            x: Map x [m], any shape.
            y: Map y [m], the same shape.

        Returns:
            A bool array of that shape.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        inside = shapely.intersects_xy(self.polygon, xa.ravel(), ya.ravel())
        return np.asarray(inside, dtype=bool).reshape(xa.shape)

    def region(self, clearance: float = 0.0) -> Region:
        """The area as free space: outside is blocked like land.

        Legs are checked every 1/400 of the area's shorter side, at most every metre.

        Args:
            clearance: Distance legs keep from the boundary [m].
        """
        b = self.bounds
        spacing = min(1.0, min(b[1] - b[0], b[3] - b[2]) / 400.0)
        return Region(self.contains, spacing, clearance)


def _densified(poly: Polygon) -> Polygon:
    def ring(coords: Any) -> list[tuple[float, float]]:
        pts = np.asarray(coords, dtype=float)[:, :2]
        out = []
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            for s in np.arange(_DENSIFY) / _DENSIFY:
                out.append(tuple(a + s * (b - a)))
        return out

    return Polygon(ring(poly.exterior.coords), [ring(r.coords) for r in poly.interiors])


def _project(geom: Polygon | MultiPolygon, datum: Datum) -> Polygon | MultiPolygon:
    def one(poly: Polygon) -> Polygon:
        dense = _densified(poly)

        def proj(coords: Any) -> list[tuple[float, float]]:
            lonlat = np.asarray(coords, dtype=float)
            x, y = datum.to_map(lonlat[:, 1], lonlat[:, 0])
            return list(zip(x.tolist(), y.tolist(), strict=True))

        return Polygon(proj(dense.exterior.coords), [proj(r.coords) for r in dense.interiors])

    if isinstance(geom, MultiPolygon):
        return MultiPolygon([one(p) for p in geom.geoms])
    return one(geom)


def _checked(geom: Any, where: str) -> Polygon | MultiPolygon:
    if not isinstance(geom, (Polygon, MultiPolygon)):
        raise InvalidInputError(f"{where}: expected a Polygon or MultiPolygon, got "
                                f"{geom.geom_type}")
    if geom.is_empty or not geom.is_valid:
        raise InvalidInputError(f"{where}: the polygon is empty or invalid "
                                f"({shapely.is_valid_reason(geom)})")
    lon0, lat0, lon1, lat1 = geom.bounds
    if not (-180.0 <= lon0 <= lon1 <= 180.0 and -90.0 <= lat0 <= lat1 <= 90.0):
        raise InvalidInputError(
            f"{where}: coordinates outside longitude [-180, 180], latitude [-90, 90] "
            f"(bounds {geom.bounds}); GeoJSON positions are [longitude, latitude]")
    return geom


def _geojson_polygon(doc: Any, where: str) -> Polygon | MultiPolygon:
    if not isinstance(doc, dict) or "type" not in doc:
        raise InvalidInputError(f"{where}: not a GeoJSON object (no 'type')")
    if doc["type"] == "FeatureCollection":
        for feature in doc.get("features", []):
            geom = (feature or {}).get("geometry") or {}
            if geom.get("type") in ("Polygon", "MultiPolygon"):
                return _geojson_polygon(geom, where)
        raise InvalidInputError(f"{where}: the FeatureCollection holds no Polygon feature")
    if doc["type"] == "Feature":
        return _geojson_polygon(doc.get("geometry") or {}, where)
    try:
        return _checked(shape(doc), where)
    except (AttributeError, TypeError, ValueError, shapely.errors.GEOSException) as exc:
        if isinstance(exc, InvalidInputError):
            raise
        raise InvalidInputError(f"{where}: not a valid GeoJSON geometry ({exc})") from exc


def _plan_polygon(doc: Any, where: str) -> Polygon | MultiPolygon:
    fence = doc.get("geoFence") if isinstance(doc, dict) else None
    polys = []
    for entry in (fence or {}).get("polygons", []):
        if entry.get("inclusion", True) and len(entry.get("polygon", [])) >= 3:
            latlon = np.asarray(entry["polygon"], dtype=float)
            polys.append(_checked(Polygon(latlon[:, ::-1]), where))
    if not polys:
        raise InvalidInputError(f"{where}: the plan's geoFence has no inclusion polygon "
                                "(geoFence.polygons[] with inclusion: true)")
    union = shapely.union_all(polys)
    return _checked(union, where)


def parse_area(spec: str) -> Polygon | MultiPolygon | None:
    """The geographic polygon an ``area`` parameter names (see the module docstring).

    Args:
        spec: ``""`` (none), ``"box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX"``, ``"geojson:PATH"`` or
            ``"plan:PATH"``.

    Returns:
        The polygon in (longitude, latitude) [deg], or None for ``""``.

    Raises:
        ConfigError: If the spec is malformed, the file unreadable or not JSON, or it holds no
            valid polygon; the message names the file and what was expected.
    """
    if spec == "":
        return None
    kind, _, rest = spec.partition(":")
    try:
        if kind == "box":
            try:
                lat0, lat1, lon0, lon1 = (float(v) for v in rest.split(","))
            except ValueError as exc:
                raise InvalidInputError("expected box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX [deg]"
                                        ) from exc
            if not all(math.isfinite(v) for v in (lat0, lat1, lon0, lon1)) or \
                    lat0 >= lat1 or lon0 >= lon1:
                raise InvalidInputError("expected box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX with "
                                        "min < max [deg]")
            return _checked(shapely.box(lon0, lat0, lon1, lat1), "box")
        if kind in ("geojson", "plan"):
            try:
                doc = json.loads(Path(rest).read_text())
            except OSError as exc:
                raise InvalidInputError(f"cannot read {rest} ({exc.strerror})") from exc
            except json.JSONDecodeError as exc:
                raise InvalidInputError(f"{rest} is not JSON ({exc})") from exc
            return (_geojson_polygon if kind == "geojson" else _plan_polygon)(doc, rest)
    except InvalidInputError as exc:
        raise ConfigError(f"area {spec!r}: {exc}") from exc
    raise ConfigError(f"area must be '', 'box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX', "
                      f"'geojson:PATH' or 'plan:PATH', got {spec!r}")


def load_area(spec: str, datum: Datum | None) -> SurveyArea | None:
    """The survey area an ``area`` parameter names, projected at ``datum``.

    Raises:
        ConfigError: As :func:`parse_area`, or if an area is given without a datum.
    """
    geo = parse_area(spec)
    if geo is None:
        return None
    if datum is None:
        raise ConfigError(f"area {spec!r} is in latitude/longitude and needs a datum: set "
                          "datum to [latitude, longitude] [deg]")
    return SurveyArea(geo, _project(geo, datum))
