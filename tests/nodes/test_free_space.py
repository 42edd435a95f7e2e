"""The one free-space rule of the planner and the mapper (nodes.free_space), without DDS."""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import OccupancyGrid

from stipp_contract.ros_io import occupancy_region
from stipp_contract.segments import Region
from stipp_planner.errors import InvalidInputError
from stipp_planner.nodes.free_space import free_space

BOUNDS = (0.0, 100.0, 0.0, 100.0)
#: Land: the half x >= 70 is blocked.
LAND = Region(lambda x, y: np.asarray(x) < 70.0, 1.0)


def grid(x0: float = 0.0) -> OccupancyGrid:
    """10 x 10 cells of 10 map units from (x0, 0); the column of cells at x in [0, 10) occupied."""
    msg = OccupancyGrid()
    msg.header.frame_id = "map"
    msg.info.width, msg.info.height, msg.info.resolution = 10, 10, 10.0
    msg.info.origin.position.x = x0
    msg.info.origin.orientation.w = 1.0
    msg.data = [100 if i % 10 == 0 else 0 for i in range(100)]
    return msg


def call(land: Region | None, msg: OccupancyGrid | None, **kw: object) -> tuple:
    args = {"use_map": True, "occupied_threshold": 65, "unknown_is_free": False,
            "bounds": BOUNDS} | kw
    return free_space(land, msg, occupancy_region, **args)


def test_without_a_map_or_with_use_map_off_the_land_mask_is_the_free_space() -> None:
    assert call(LAND, None) == (LAND, None)
    assert call(None, None) == (None, None)
    assert call(LAND, grid(), use_map=False) == (LAND, None)


def test_a_map_is_intersected_with_the_land_mask() -> None:
    region, problem = call(LAND, grid())
    assert problem is None
    assert not region(5.0, 50.0)  # occupied on the map
    assert region(50.0, 50.0)
    assert not region(80.0, 50.0)  # land
    alone, _ = call(None, grid())
    assert not alone(5.0, 50.0) and alone(80.0, 50.0)


def test_land_first_keeps_a_set_land_mask_and_reads_the_map_only_without_one() -> None:
    assert call(LAND, grid(5000.0), land_first=True) == (LAND, None)  # not even read
    region, problem = call(None, grid(), land_first=True)
    assert problem is None and not region(5.0, 50.0) and region(80.0, 50.0)


def test_clearance_reaches_the_map() -> None:
    region, _ = call(None, grid(), clearance=7.0)
    assert region.clearance == 7.0


def test_a_refused_map_leaves_the_land_mask_and_returns_the_problem() -> None:
    region, problem = call(LAND, grid(5000.0))
    assert region is LAND
    assert isinstance(problem, InvalidInputError)
    assert "off the survey domain" in str(problem)
