"""``field_sim scenario:=netcdf`` on bad input: one clear line and exit 2, no traceback.

Real processes on a synthetic CF raster with an island (a NaN block at every time step), and
the pure start rule of the node.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from cf_files import LAT, write_cf
from node_harness import start_node, write_params

from stipp_contract.errors import OutOfDomainError
from stipp_field_sim.worlds import WorldSpec, make_world, place_fleet_starts, place_start

pytestmark = pytest.mark.ros

LON = np.arange(0.0, 2.01, 0.25)  # 9 columns x 5 rows, 0.25 x 0.5 deg


def island_file(tmp_path: Path) -> Path:
    vals = np.ones((4, LAT.size, LON.size))
    vals[:, 1:4, 3:6] = np.nan  # the island: 3 x 3 cells around the centre
    vals[2, 0, 0] = np.nan  # a cloud: not land
    return write_cf(tmp_path / "island.nc", LON, values=vals)


def values(path: Path, **extra: object) -> dict:
    v = {"scenario": "netcdf", "t_max": 1.0, "netcdf": str(path), "variable": "v",
         "bbox": [math.nan] * 4, "start_date": "", "end_date": "", "time_spacing_days": 0.0,
         "resample_days": 0.0, "static_days": 0.0,
         "start_x": math.nan, "start_y": math.nan, "max_speed": 10.0, "sampling_interval": 1.0}
    return {**v, **extra}


def test_default_start_leaves_the_island_and_a_start_on_it_names_a_valid_one(
        tmp_path: Path) -> None:
    v = values(island_file(tmp_path))
    field = make_world(WorldSpec.from_parameters(v))
    assert int(field.land.sum()) == 9
    # The centre is land: water half a step (5 km) clear, as field_sim places it.
    (x, y), how = place_start(field, (v["start_x"], v["start_y"]), default_clearance=5.0)
    assert bool(field.is_valid(x, y)) and "the water nearest the centre" in how
    cx, cy = 0.5 * field.bounds[1], 0.5 * field.bounds[3]
    with pytest.raises(OutOfDomainError, match=r"is on land; the "
                       r"nearest valid start is \(.*\) \(start_x:=.* start_y:=.*\)"):
        place_start(field, (cx, cy))


def field_sim_exit(tmp_path: Path, ns: str, path: Path, extra: dict) -> tuple[int, str]:
    """Run field_sim on the raster ``path`` with ``extra`` settings until it exits: (rc, log)."""
    settings = {"scenario": "netcdf", "netcdf": str(path), "variable": "v", "max_speed": 10.0,
                "sampling_interval": 1.0, "replanning_interval": 2.0, "clock_step": 0.5,
                **extra}
    params = write_params(tmp_path / "fs.yaml", "field_sim", **settings)
    proc = start_node("stipp_field_sim", "field_sim", tmp_path, ns, params)
    try:
        proc.popen.wait(90)
    finally:
        out = proc.output()
        proc.interrupt()
    return proc.popen.returncode, out


@pytest.mark.parametrize("extra,want", [
    ({"t_max": 100.0}, "t_max 100 days is beyond the data of"),
    ({"t_max": 20.0, "start_x": 100.0, "start_y": 110.0},
     "start (100, 110) is on land; the nearest valid start is ("),
    ({"t_max": 20.0, "variable": "sst"}, "variable 'sst' not found in"),
    ({"t_max": 20.0, "bbox": [0.0, 1.0, math.nan, math.nan]}, "bbox must be [lon0, lon1, lat0"),
], ids=["t_max-beyond-data", "start-on-land", "no-variable", "half-bbox"])
def test_field_sim_refuses_bad_netcdf_settings(tmp_path: Path, extra: dict, want: str) -> None:
    path = island_file(tmp_path)
    rc, out = field_sim_exit(tmp_path, "fs_bad", path, extra)
    assert rc == 2, out
    assert "cannot build the netcdf world" in out and want in out, out
    assert "Traceback" not in out


def test_field_sim_names_a_seconds_time_axis_in_a_fatal_and_exits(tmp_path: Path) -> None:
    # Issue 25: monthly rasters written as 1 ... 300 s once ended field_sim with "clock_step
    # ... out of range"; now the FATAL names the cause and the parameter that fixes it.
    vals = np.ones((300, LAT.size, LON.size))
    path = write_cf(tmp_path / "seconds.nc", LON, values=vals, times=np.arange(1.0, 301.0),
                    units="seconds since 1970-01-01")
    rc, out = field_sim_exit(tmp_path, "fs_seconds", path, {"t_max": 20.0})
    assert rc == 2, out
    fatal = [line for line in out.splitlines() if "FATAL" in line]
    assert fatal and "counts seconds ('seconds since 1970-01-01')" in fatal[0], out
    assert "300 rasters are 1 s apart" in fatal[0] and "time_spacing_days" in fatal[0], out
    assert "Traceback" not in out


def test_the_fill_value_parameter_is_missing_data(tmp_path: Path) -> None:
    vals = np.ones((4, LAT.size, LON.size))
    vals[:, :, 0] = 555.0  # the western column, the user's own fill
    path = write_cf(tmp_path / "own.nc", LON, values=vals)
    assert not make_world(WorldSpec.from_parameters(values(path))).land.any()
    field = make_world(WorldSpec.from_parameters(values(path, fill_value=555.0)))
    assert field.land[:, 0].all() and int(field.land.sum()) == LAT.size
    assert not make_world(WorldSpec.from_parameters(values(path, fill_value=math.nan))).land.any()


def test_field_sim_moves_a_fleet_start_off_the_island(tmp_path: Path) -> None:
    # robots:=4 on the island: two of the circle's starts are on land (the node refused them
    # with a FATAL); now each moves to water half a step clear, as survey --robots places them.
    path = island_file(tmp_path)
    field = make_world(WorldSpec.from_parameters(values(path)))
    settings = {"scenario": "netcdf", "netcdf": str(path), "variable": "v", "max_speed": 10.0,
                "sampling_interval": 1.0, "replanning_interval": 2.0, "clock_step": 0.5,
                "t_max": 20.0, "robots": 4, "planner_wait_timeout": 60.0}
    params = write_params(tmp_path / "fs.yaml", "field_sim", **settings)
    proc = start_node("stipp_field_sim", "field_sim", tmp_path, "fs_fleet", params)
    pattern = re.compile(r"robot_(\d)/?:? ?vehicle starts at \(([-\d.e+]+), ([-\d.e+]+)\)")
    try:
        for _ in range(120):  # up to 60 s for the world to load and be logged
            out = proc.output()
            if len(pattern.findall(out)) >= 4 or "FATAL" in out or not proc.alive():
                break
            time.sleep(0.5)
    finally:
        out = proc.output()
        proc.interrupt()
    assert "FATAL" not in out, out
    starts = [(float(x), float(y)) for _, x, y in pattern.findall(out)]
    assert len(starts) == 4, out
    assert all(bool(field.is_valid(x, y)) for x, y in starts), starts
    want = place_fleet_starts(field, 4, default_clearance=5.0)  # half a step: 10 km/d x 1 d
    np.testing.assert_allclose(starts, want, rtol=1e-5)
