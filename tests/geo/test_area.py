"""Survey areas in lat/lon: box, GeoJSON and QGroundControl plan; bounds and containment."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stipp_contract.errors import ConfigError
from stipp_planner.geo.area import load_area
from stipp_planner.geo.datum import Datum

DATUM = Datum(21.28, -157.85)
#: A triangle off Oahu (lat, lon).
TRIANGLE = [(21.27, -157.86), (21.27, -157.84), (21.29, -157.85)]


def test_box_bounds_are_the_projected_corners() -> None:
    area = load_area("box:21.27,21.29,-157.86,-157.84", DATUM)
    xs, ys = DATUM.to_map([21.27, 21.27, 21.29, 21.29], [-157.86, -157.84, -157.86, -157.84])
    xmin, xmax, ymin, ymax = area.bounds
    # The box's edges are lines of latitude / longitude: its projected extent is reached at
    # the corners or on the densified edges, never farther than the edges' sagitta (< 1 m).
    assert xmin == pytest.approx(xs.min(), abs=1.0) and xmax == pytest.approx(xs.max(), abs=1.0)
    assert ymin == pytest.approx(ys.min(), abs=1.0) and ymax == pytest.approx(ys.max(), abs=1.0)
    assert area.contains(0.0, 0.0)
    assert not area.contains(xmax + 10.0, 0.0)


def geojson_triangle(tmp: Path, wrap: str) -> Path:
    ring = [[lon, lat] for lat, lon in TRIANGLE] + [[TRIANGLE[0][1], TRIANGLE[0][0]]]
    geom = {"type": "Polygon", "coordinates": [ring]}
    doc = {"Feature": {"type": "Feature", "geometry": geom, "properties": {}},
           "FeatureCollection": {"type": "FeatureCollection", "features": [
               {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]},
                "properties": {}},
               {"type": "Feature", "geometry": geom, "properties": {}}]},
           "Polygon": geom}[wrap]
    p = tmp / f"area_{wrap}.geojson"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("wrap", ["Polygon", "Feature", "FeatureCollection"])
def test_geojson_triangle(tmp_path: Path, wrap: str) -> None:
    area = load_area(f"geojson:{geojson_triangle(tmp_path, wrap)}", DATUM)
    check_triangle(area)


def check_triangle(area: object) -> None:
    lat, lon = np.array(TRIANGLE).T
    x, y = DATUM.to_map(lat, lon)
    b = area.bounds
    assert b == pytest.approx((x.min(), x.max(), y.min(), y.max()), abs=0.05)
    cx, cy = x.mean(), y.mean()
    assert area.contains(cx, cy)
    # Inside the bounding box but outside the triangle: blocked (near the top-left corner).
    assert not area.contains(b[0] + 20.0, b[3] - 20.0)
    region = area.region()
    assert region(cx, cy) and not region(b[0] + 20.0, b[3] - 20.0)
    assert not region.segment(np.array([cx, cy]), np.array([b[0] + 20.0, b[3] - 20.0]))


def test_qgc_plan_inclusion_fence(tmp_path: Path) -> None:
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"items": []}, "rallyPoints": {"points": []},
            "geoFence": {"version": 2, "circles": [], "polygons": [
                {"inclusion": True, "version": 1, "polygon": [list(p) for p in TRIANGLE]},
                {"inclusion": False, "version": 1,
                 "polygon": [[21.0, -157.0], [21.0, -156.9], [21.1, -157.0]]}]}}
    p = tmp_path / "mission.plan"
    p.write_text(json.dumps(plan))
    check_triangle(load_area(f"plan:{p}", DATUM))


@pytest.mark.parametrize("spec, text", [
    ("box:21.29,21.27,-157.86,-157.84", "min < max"),
    ("box:1,2,3", "LAT_MIN,LAT_MAX"),
    ("geojson:/nonexistent/area.geojson", "cannot read"),
    ("square:1,2,3,4", "area must be"),
])
def test_bad_areas(spec: str, text: str) -> None:
    with pytest.raises(ConfigError, match=text):
        load_area(spec, DATUM)


def test_geojson_errors(tmp_path: Path) -> None:
    p = tmp_path / "bad.geojson"
    p.write_text("{not json")
    with pytest.raises(ConfigError, match="not JSON"):
        load_area(f"geojson:{p}", DATUM)
    p.write_text(json.dumps({"type": "Point", "coordinates": [0, 0]}))
    with pytest.raises(ConfigError, match="expected a Polygon"):
        load_area(f"geojson:{p}", DATUM)
    p.write_text(json.dumps({"type": "Polygon", "coordinates": [[[21.0, -157.0], [21.1, -157],
                                                                  [21.0, -156.9], [21.0, -157]]]}))
    with pytest.raises(ConfigError, match=r"\[longitude, latitude\]"):
        load_area(f"geojson:{p}", DATUM)
    p = tmp_path / "empty.plan"
    p.write_text(json.dumps({"geoFence": {"polygons": []}}))
    with pytest.raises(ConfigError, match="no inclusion polygon"):
        load_area(f"plan:{p}", DATUM)


def test_an_area_needs_a_datum() -> None:
    with pytest.raises(ConfigError, match="needs a datum"):
        load_area("box:21.27,21.29,-157.86,-157.84", None)
