"""WGS-84 waypoints: the datum's inverse projection, and the GeoJSON document."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stipp_contract.errors import InvalidInputError
from stipp_planner.geo.datum import Datum
from stipp_planner.geo.waypoints import geographic_waypoints, plan_geojson, write_geojson

DATUM = Datum(21.28, -157.85)


def test_waypoints_round_trip(tmp_path: Path) -> None:
    wp = np.array([[100.0, 200.0, 5.0], [-300.0, 50.0, 10.0]])
    geo = geographic_waypoints(wp, DATUM)
    x, y = DATUM.to_map(geo[:, 0], geo[:, 1])
    np.testing.assert_allclose(np.column_stack([x, y]), wp[:, :2], atol=1e-6)
    assert np.array_equal(geo[:, 2], wp[:, 2])
    doc = plan_geojson(geo, DATUM, 1234.5)
    path = tmp_path / "plan.geojson"
    write_geojson(path, doc)
    back = json.loads(path.read_text())
    assert back["features"][0]["geometry"]["type"] == "LineString"
    pts = back["features"][1:]
    assert [p["properties"]["arrival_time"] for p in pts] == [5.0, 10.0]
    assert pts[1]["geometry"]["coordinates"] == [geo[1, 1], geo[1, 0]]  # [lon, lat]


def test_bad_waypoints() -> None:
    with pytest.raises(InvalidInputError, match="n x 3"):
        geographic_waypoints(np.zeros((2, 2)), DATUM)
