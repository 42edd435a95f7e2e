"""The datum's map frame against geodesics: aeqd keeps distance and bearing from the datum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import Geod

from stipp_contract.errors import ConfigError, InvalidInputError
from stipp_planner.geo.datum import Datum, parse_datum

OAHU = (21.28, -157.85)
WGS84 = Geod(ellps="WGS84")


def test_the_datum_is_the_origin() -> None:
    d = Datum(*OAHU)
    x, y = d.to_map(*OAHU)
    assert abs(float(x)) < 1e-9 and abs(float(y)) < 1e-9


@pytest.mark.parametrize("az, dist", [(0.0, 1000.0), (90.0, 2500.0), (225.0, 4000.0),
                                      (-30.0, 750.0)])
def test_distance_and_bearing_from_the_datum_are_geodesic(az: float, dist: float) -> None:
    d = Datum(*OAHU)
    lon, lat, _ = WGS84.fwd(OAHU[1], OAHU[0], az, dist)
    x, y = d.to_map(lat, lon)
    assert math.hypot(float(x), float(y)) == pytest.approx(dist, abs=1e-6)
    assert math.degrees(math.atan2(float(x), float(y))) == pytest.approx(
        az if az <= 180 else az - 360, abs=1e-7)


def test_x_is_east_y_is_north() -> None:
    d = Datum(*OAHU)
    x, y = d.to_map(OAHU[0] + 0.01, OAHU[1])
    assert abs(float(x)) < 1e-6 and float(y) > 1000.0
    x, y = d.to_map(OAHU[0], OAHU[1] + 0.01)
    assert float(x) > 1000.0 and abs(float(y)) < 5.0


def test_inverse_round_trip() -> None:
    d = Datum(*OAHU)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-5000, 5000, size=(200, 2))
    lat, lon = d.to_geographic(xy[:, 0], xy[:, 1])
    x, y = d.to_map(lat, lon)
    np.testing.assert_allclose(x, xy[:, 0], atol=1e-6)
    np.testing.assert_allclose(y, xy[:, 1], atol=1e-6)


@pytest.mark.parametrize("lat, lon, text", [(95.0, 0.0, "latitude"), (0.0, 190.0, "longitude"),
                                            (math.nan, 0.0, "latitude")])
def test_bad_datum(lat: float, lon: float, text: str) -> None:
    with pytest.raises(InvalidInputError, match=text):
        Datum(lat, lon)


def test_parse_datum() -> None:
    assert parse_datum([]) is None
    assert parse_datum([21, -157]) == Datum(21.0, -157.0)
    with pytest.raises(ConfigError, match="datum is required"):
        parse_datum([], required=True)
    with pytest.raises(ConfigError, match=r"\[latitude, longitude\]"):
        parse_datum([1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="latitude must be finite"):
        parse_datum([91.0, 0.0])
