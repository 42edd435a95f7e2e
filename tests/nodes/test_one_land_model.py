"""One land model: field_sim, the planner and the mapper judge every point of a raster alike.

Issue 25, item 9. In the netcdf graph the mapper rejected a water sample at the northern edge as
``on_land`` while the planner took it: field_sim's map (``stipp_contract.ros_io.
occupancy_grid_msg``) rounded the Oahu domain's 74.13 km to 17 rows of 4.31 km (to y = 73.29),
and the mapper intersected that map with the raster's land. Now the map covers the whole domain
(a partial last row or column, judged by the centre of its part inside the domain) and both
nodes take a simulated world's own mask when one is set (``nodes.free_space``, ``land_first``).

Each case builds what the three processes build from the same ``land_mask`` / raster (the
world factory, the published map, each node's ``free_space`` call) and walks every cell of the
map, the edge cells and points on the domain's four boundary lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cf_files import write_cf
from stipp_testing import data_file

from stipp_contract import ros_io
from stipp_field_sim.worlds import (
    RasterSource,
    WorldSpec,
    land_mask_source,
    land_mask_spec,
    make_world,
)
from stipp_planner.nodes.free_space import free_space
from stipp_planner.nodes.world_land import land_mask

THRESHOLD = 65  # the nodes' default map_occupied_threshold


def synthetic_raster(tmp: Path) -> RasterSource:
    """A raster with land on every edge and corners, cells of 0.25 deg lon by 0.3 deg lat."""
    lon = np.arange(200.0, 203.01, 0.25)
    lat = np.arange(10.0, 12.71, 0.3)
    k = np.arange(4)[:, None, None]
    values = lon[None, None, :] + 10.0 * lat[None, :, None] + 100.0 * k
    for rows, cols in ((0, slice(0, 3)), (-1, slice(-4, None)), (slice(3, 5), 0),
                       (slice(2, 4), -1), (-1, 0), (0, -1), (4, 6)):
        values[:, rows, cols] = np.nan
    return RasterSource(str(write_cf(tmp / "coast.nc", lon, lat, values=values)), "v", None)


@pytest.fixture(params=["oahu", "coast"])
def spec(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if request.param == "oahu":
        source = RasterSource(str(data_file("oc-cci-chlor_a-oahu-monthly.nc")), "chlor_a", None)
    else:
        source = synthetic_raster(tmp_path)
    return land_mask_spec(source)


def node_free(land: object, msg: object, bounds: tuple[float, ...]) -> object:
    """The free space as the planner and the mapper take it (their ``free_space`` call)."""
    region, problem = free_space(land, msg, ros_io.occupancy_region, use_map=True,
                                 occupied_threshold=THRESHOLD, unknown_is_free=False,
                                 bounds=bounds, land_first=True)
    assert problem is None
    return region


def test_planner_mapper_and_field_sim_agree_on_every_cell_and_boundary(spec: str) -> None:
    field = make_world(WorldSpec("netcdf", raster=land_mask_source(spec)))  # field_sim's world
    b = field.bounds
    msg = ros_io.occupancy_grid_msg(field.is_valid, b, field.cell_size, "map")  # its map
    planner = node_free(land_mask(spec, 0.0), msg, b)
    mapper = node_free(land_mask(spec), msg, b)
    robot = node_free(None, msg, b)  # a node with land_mask '' judges by the map alone
    info = msg.info
    w, h, res = info.width, info.height, info.resolution
    ox, oy = info.origin.position.x, info.origin.position.y
    # The grid covers the domain (up to grid_region's 1e-9 cells), no column or row outside it.
    assert (ox, oy) == (b[0], b[2])
    assert ox + (w + 1e-9) * res >= b[1] > ox + (w - 1) * res
    assert oy + (h + 1e-9) * res >= b[3] > oy + (h - 1) * res
    blocked = np.asarray(msg.data, dtype=int).reshape(h, w) > THRESHOLD

    # Where each cell is judged: the centre of its part inside the domain.
    cx = 0.5 * (np.minimum(ox + np.arange(w) * res, b[1])
                + np.minimum(ox + np.arange(1, w + 1) * res, b[1]))
    cy = 0.5 * (np.minimum(oy + np.arange(h) * res, b[3])
                + np.minimum(oy + np.arange(1, h + 1) * res, b[3]))
    gx, gy = np.meshgrid(cx, cy)
    edge = np.zeros((h, w), dtype=bool)
    edge[[0, -1], :] = edge[:, [0, -1]] = True
    # The domain's four boundary lines every quarter cell, corners included.
    xs = np.linspace(b[0], b[1], 4 * w + 1)
    ys = np.linspace(b[2], b[3], 4 * h + 1)
    line_x = np.concatenate([xs, xs, np.full(ys.size, b[0]), np.full(ys.size, b[1])])
    line_y = np.concatenate([np.full(xs.size, b[2]), np.full(xs.size, b[3]), ys, ys])

    px = np.concatenate([gx.ravel(), gx[edge], line_x])
    py = np.concatenate([gy.ravel(), gy[edge], line_y])
    truth = field.is_valid(px, py)
    for name, judge in (("planner", planner), ("mapper", mapper)):
        got = np.array([judge(x, y) for x, y in zip(px, py, strict=True)])
        bad = np.flatnonzero(got != truth)
        assert bad.size == 0, (f"{name} disagrees with field_sim at "
                               f"{[(float(px[i]), float(py[i])) for i in bad[:5]]}")
    # The map says at each cell what field_sim says where the cell is judged ...
    np.testing.assert_array_equal(~blocked, field.is_valid(gx, gy))
    assert np.array_equal([robot(x, y) for x, y in zip(gx.ravel(), gy.ravel(), strict=True)],
                          ~blocked.ravel())
    # ... and a point on a boundary line, the last partial row or column included, is judged
    # by the cell that contains it (the far edges belong to the last cells).
    ix = np.minimum(((line_x - ox) / res).astype(int), w - 1)
    iy = np.minimum(((line_y - oy) / res).astype(int), h - 1)
    assert np.array_equal([robot(x, y) for x, y in zip(line_x, line_y, strict=True)],
                          ~blocked[iy, ix])
    # The walk met water on the edges, and land on them where the raster has some.
    assert truth[-line_x.size:].any()
    if "coast.nc" in spec:
        assert not truth[-line_x.size:].all() and blocked[edge].any()
