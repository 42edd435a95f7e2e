"""A datum and its local map frame: WGS-84 latitude/longitude <-> x east, y north [m].

Survey vehicles that navigate by GPS report ``sensor_msgs/NavSatFix`` (WGS-84 latitude and
longitude [deg]); the planner (Booth & Carpin, Sec. "Informative Planning") works on a planar
domain in map units. One ``datum`` shared by every node defines that plane: pyproj's azimuthal
equidistant projection (``+proj=aeqd``) centred on the datum, on the WGS-84 ellipsoid, so
distances and bearings from the datum are true and x points east, y north, in metres. Over a
survey area of a few kilometres the scale error elsewhere is far below GPS noise.

Reference: PROJ, "Azimuthal Equidistant" (https://proj.org/operations/projections/aeqd.html).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pyproj import CRS, Transformer

from stipp_contract.errors import ConfigError, InvalidInputError

__all__ = ["Datum", "parse_datum"]


@dataclass(frozen=True)
class Datum:
    """The origin of a local map frame and the projection to and from it.

    Attributes:
        latitude: Latitude of the map origin [deg], in [-90, 90] (poles excluded).
        longitude: Longitude of the map origin [deg], in [-180, 180].
    """

    latitude: float
    longitude: float
    _forward: Any = field(init=False, repr=False, compare=False)
    _inverse: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check the coordinates and build the two pyproj transformers.

        Raises:
            InvalidInputError: If a coordinate is non-finite or out of range.
        """
        lat, lon = float(self.latitude), float(self.longitude)
        if not (math.isfinite(lat) and -90.0 < lat < 90.0):
            raise InvalidInputError(f"datum latitude must be finite in (-90, 90) deg, got {lat}")
        if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            raise InvalidInputError(
                f"datum longitude must be finite in [-180, 180] deg, got {lon}")
        local = CRS.from_proj4(f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +x_0=0 +y_0=0 "
                               "+ellps=WGS84 +units=m +no_defs")
        wgs84 = CRS.from_epsg(4326)
        object.__setattr__(self, "latitude", lat)
        object.__setattr__(self, "longitude", lon)
        # always_xy: (longitude, latitude) in, (x east, y north) out, whatever the axis order
        # of EPSG:4326.
        object.__setattr__(self, "_forward",
                           Transformer.from_crs(wgs84, local, always_xy=True))
        object.__setattr__(self, "_inverse",
                           Transformer.from_crs(local, wgs84, always_xy=True))

    def to_map(self, latitude: Any, longitude: Any) -> tuple[np.ndarray, np.ndarray]:
        """Project WGS-84 coordinates into the map frame.

        Args:
            latitude: Latitudes [deg], any shape.
            longitude: Longitudes [deg], the same shape.

        Returns:
            ``(x, y)`` [m], x east and y north of the datum, the input's shape.
        """
        lat = np.asarray(latitude, dtype=float)
        lon = np.asarray(longitude, dtype=float)
        x, y = self._forward.transform(lon, lat)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def to_geographic(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """The inverse of :meth:`to_map`.

        Args:
            x: East of the datum [m], any shape.
            y: North of the datum [m], the same shape.

        Returns:
            ``(latitude, longitude)`` [deg] on WGS-84, the input's shape.
        """
        lon, lat = self._inverse.transform(np.asarray(x, dtype=float),
                                           np.asarray(y, dtype=float))
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)


def parse_datum(value: Sequence[float] | None, required: bool = False,
                name: str = "datum") -> Datum | None:
    """The :class:`Datum` a ``datum`` parameter ``[latitude, longitude]`` names.

    Args:
        value: ``[latitude, longitude]`` [deg]; empty (or None) for no datum.
        required: Whether a datum must be given (``pose_source: navsat``, a lat/lon ``area``).
        name: The parameter's name, for messages.

    Returns:
        The datum, or None if none was given and none is required.

    Raises:
        ConfigError: If the value is missing while required, is not two numbers, or is out of
            range; the message says what was expected.
    """
    values = [] if value is None else list(value)
    if not values:
        if required:
            raise ConfigError(
                f"{name} is required (pose_source: navsat, or an area in latitude/longitude): "
                f"set it to the map origin as [latitude, longitude] in degrees, e.g. "
                f"-p {name}:='[21.28, -157.85]'")
        return None
    if len(values) != 2:
        raise ConfigError(f"{name} must be [latitude, longitude] in degrees, got {values}")
    try:
        return Datum(float(values[0]), float(values[1]))
    except (InvalidInputError, TypeError, ValueError) as exc:
        raise ConfigError(f"{name} {values}: {exc}") from exc
