"""What a field day's own rasters throw at the loader (issue 25, item 8), on xarray fixtures.

A time axis of seconds where months were meant, undeclared fill sentinels, a bbox across the
dateline in every spelling, and a file with no time axis. Oracles: values written into the
files (a cell's value is its longitude, so a crop's order and extent can be read back), the
equirectangular width ``R cos(lat_c) dlon``, and the counts of cells written.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from raster_fixtures import LAT, write

from stipp_contract.errors import ConfigError, DataError
from stipp_field_sim.ocean import FILL_SENTINELS, OceanField

R = 6371.0


def linear(nt: int, lon: np.ndarray) -> np.ndarray:
    """Values ``lon + 10 lat + 100 k`` of raster ``k``."""
    return (lon[None, None, :] + 10.0 * LAT[None, :, None]
            + 100.0 * np.arange(nt)[:, None, None])


# (a) A time axis of seconds since an arbitrary origin --------------------------------------

def test_monthly_rasters_numbered_as_seconds_are_an_error_naming_time_spacing(
        tmp_path: Path) -> None:
    # The broken OC-CCI copy: 300 monthly rasters written as 1 ... 300 s since 1970.
    lon = np.arange(200.0, 203.1, 1.0)
    path = write(tmp_path / "s.nc", linear(300, lon), lon, times=np.arange(1.0, 301.0),
                 time_units="seconds since 1970-01-01")
    with pytest.raises(DataError, match=r"the time axis counts seconds \('seconds since "
                       r"1970-01-01'\) and its 300 rasters are 1 s apart \(span 299 s.*"
                       r"--time-spacing DAYS \(survey\), time_spacing_days \(field_sim\)"):
        OceanField.from_netcdf(path, "v")
    # The remedy the message names: the rasters kept, their times replaced.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = OceanField.from_netcdf(path, "v", standardise=False, time_spacing=30.44)
    assert f.times.size == 300 and f.t_range[1] == pytest.approx(299 * 30.44)
    assert f.value(0.0, 0.0, 3 * 30.44) == pytest.approx(200.0 + 100.0 + 300.0)


def test_sub_hour_rasters_in_seconds_that_the_file_declares_are_data(tmp_path: Path) -> None:
    # A real 10-minute product says so (time_coverage_resolution PT10M): no error, no warning.
    lon = np.arange(200.0, 203.1, 1.0)
    path = write(tmp_path / "m.nc", linear(4, lon), lon, times=600.0 * np.arange(4),
                 time_units="seconds since 2020-01-01")
    xr_ds = xr.open_dataset(path)
    ds = xr_ds.load()
    xr_ds.close()
    ds.attrs["time_coverage_resolution"] = "PT10M"
    declared = tmp_path / "declared.nc"
    ds.to_netcdf(declared)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = OceanField.from_netcdf(declared, "v", time_unit="hour")
    assert f.t_range[1] == pytest.approx(0.5)
    with pytest.raises(DataError, match="counts seconds"):
        OceanField.from_netcdf(path, "v")


# (b) Fill sentinels and missing_value ------------------------------------------------------

@pytest.mark.parametrize("sentinel", FILL_SENTINELS, ids=lambda s: f"{s:g}")
def test_an_undeclared_fill_sentinel_is_missing_data_with_a_count(tmp_path: Path,
                                                                  sentinel: float) -> None:
    lon = np.arange(200.0, 203.1, 1.0)
    vals = linear(4, lon).astype(np.float32)
    vals[:, 0, 0] = sentinel  # at every time: land
    vals[2, 1, 2] = sentinel  # once: a gap
    path = write(tmp_path / "f.nc", vals, lon, times=10.0 * np.arange(4))
    with xr.open_dataset(path) as ds:
        assert "_FillValue" not in ds["v"].encoding and "missing_value" not in ds["v"].attrs
    with pytest.warns(RuntimeWarning, match=r"5 cell value\(s\) of 'v' equal a common fill "
                      r"sentinel .*--fill-value VALUE \(survey\), fill_value \(field_sim\)"):
        f = OceanField.from_netcdf(path, "v", standardise=False)
    assert int(f.land.sum()) == 1 and f.land[0, 0]
    # The gap is filled from its neighbours in time (the data are linear in time).
    assert f.frames[2, 1, 2] == pytest.approx(202.0 + 110.0 + 200.0, rel=1e-6)
    assert np.nanmin(f.frames) > 0


def test_a_missing_value_attribute_and_a_named_fill_value_are_missing_data(
        tmp_path: Path) -> None:
    lon = np.arange(200.0, 203.1, 1.0)
    vals = linear(4, lon)
    vals[:, 2, 3] = -1.0
    path = write(tmp_path / "mv.nc", vals, lon, times=10.0 * np.arange(4),
                 attrs={"units": "K", "missing_value": -1.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # declared: no warning
        f = OceanField.from_netcdf(path, "v", standardise=False)
    assert int(f.land.sum()) == 1 and f.land[2, 3]
    vals[:, 2, 3] = 1234.5  # a sentinel of the user's own, undeclared
    other = write(tmp_path / "own.nc", vals, lon, times=10.0 * np.arange(4))
    assert not OceanField.from_netcdf(other, "v").land.any()
    g = OceanField.from_netcdf(other, "v", standardise=False, fill_value=1234.5)
    assert int(g.land.sum()) == 1 and g.land[2, 3]
    with pytest.raises(ConfigError, match="fill_value must be a finite number"):
        OceanField.from_netcdf(other, "v", fill_value=math.nan)


# (c) A bbox across the dateline, in any spelling -------------------------------------------

GRIDS = {"-180..180": np.arange(-179.5, 180.0, 1.0), "0..360": np.arange(0.5, 360.0, 1.0)}


@pytest.mark.parametrize("grid", sorted(GRIDS))
@pytest.mark.parametrize("lon0,lon1", [(-185.0, -175.0), (175.0, 185.0), (175.0, -175.0),
                                       (535.0, 545.0)])
def test_a_bbox_across_the_dateline_is_wrapped(tmp_path: Path, grid: str, lon0: float,
                                               lon1: float) -> None:
    lon = GRIDS[grid]
    east = np.mod(lon, 360.0)  # a cell's value is its longitude east of Greenwich
    vals = np.broadcast_to(east[None, None, :], (2, LAT.size, lon.size)).copy()
    path = write(tmp_path / "g.nc", vals, lon, times=np.array([0.0, 10.0]))
    f = OceanField.from_netcdf(path, "v", bbox=(lon0, lon1, 9.0, 13.0), standardise=False)
    # 10 cells, 175.5 ... 184.5 E, in order from the west, one degree apart.
    assert f.x.size == 10
    np.testing.assert_allclose(f.frames[0, 0], 175.5 + np.arange(10))
    width = R * math.cos(math.radians(11.0)) * math.radians(9.0)
    assert f.bounds[1] == pytest.approx(width, rel=1e-9)
    west, _ = f.lonlat(0.0, 0.0)
    assert float(np.mod(west, 360.0)) == pytest.approx(175.5)


def test_a_bbox_that_does_not_cross_and_empty_or_too_wide_ones(tmp_path: Path) -> None:
    lon = GRIDS["-180..180"]
    vals = np.broadcast_to(np.mod(lon, 360.0)[None, None, :], (2, LAT.size, lon.size)).copy()
    path = write(tmp_path / "g.nc", vals, lon, times=np.array([0.0, 10.0]))
    f = OceanField.from_netcdf(path, "v", bbox=(201.0, 204.0, 9.0, 13.0), standardise=False)
    np.testing.assert_allclose(f.frames[0, 0], [201.5, 202.5, 203.5])
    with pytest.raises(ConfigError, match="is empty: lon0 and lon1 are one meridian"):
        OceanField.from_netcdf(path, "v", bbox=(10.0, 370.0 - 360.0, 9.0, 13.0))
    with pytest.raises(ConfigError, match="spans 400 degrees of longitude"):
        OceanField.from_netcdf(path, "v", bbox=(-200.0, 200.0, 9.0, 13.0))
    with pytest.raises(ConfigError, match="ymin < ymax"):
        OceanField.from_netcdf(path, "v", bbox=(170.0, 190.0, 13.0, 9.0))


# (e) A file with no time axis ---------------------------------------------------------------

def test_a_file_with_no_time_at_all_is_a_static_field_when_asked(tmp_path: Path) -> None:
    lon = np.arange(200.0, 203.1, 1.0)
    path = write(tmp_path / "bathy.nc", linear(1, lon)[0], lon)
    with xr.open_dataset(path) as ds:
        assert "time" not in ds.variables and "time_coverage_start" not in ds.attrs
    with pytest.raises(DataError, match=r"no time axis.*--static DAYS"):
        OceanField.from_netcdf(path, "v")
    f = OceanField.from_netcdf(path, "v", standardise=False, static_span=30.0)
    assert f.t_range == (0.0, 30.0) and f.time_origin == np.datetime64("1970-01-01", "ns")
    assert f.value(0.0, 0.0, 0.0) == pytest.approx(200.0 + 100.0)
    assert f.value(0.0, 0.0, 21.0) == pytest.approx(200.0 + 100.0)
    g = OceanField.from_netcdf(path, "v", static_span=7.0, start="2024-03-01")
    assert g.time_origin == np.datetime64("2024-03-01", "ns") and g.t_range == (0.0, 7.0)


def test_the_broken_oc_cci_copy_is_refused_and_time_spacing_repairs_it(tmp_path: Path) -> None:
    # The measured case of issue 25: the real file with its 300 months written as 1 ... 300 s.
    from stipp_testing import data_file

    with xr.open_dataset(data_file("oc-cci-chlor_a-oahu-monthly.nc"),
                         decode_times=False) as ds:
        ds = ds.load()
    ds["time"] = ("time", np.arange(1.0, 301.0), {"units": "seconds since 1970-01-01",
                                                  "standard_name": "time"})
    broken = tmp_path / "oc-cci-seconds.nc"
    ds.to_netcdf(broken)
    with pytest.raises(DataError, match=r"its 300 rasters are 1 s apart \(span 299 s"):
        OceanField.from_netcdf(broken, "chlor_a")
    f = OceanField.from_netcdf(broken, "chlor_a", time_spacing=30.44)
    assert f.times.size == 300 and int(f.land.sum()) == 45
    assert f.t_range[1] == pytest.approx(299 * 30.44)


def test_a_static_variable_named_t_is_not_taken_for_a_time_axis(tmp_path: Path) -> None:
    lon = np.arange(200.0, 203.1, 1.0)
    path = write(tmp_path / "temp.nc", linear(1, lon)[0], lon)
    with xr.open_dataset(path) as ds:
        ds.load().rename({"v": "t"}).to_netcdf(tmp_path / "t.nc")
    f = OceanField.from_netcdf(tmp_path / "t.nc", "t", standardise=False, static_span=5.0)
    assert f.t_range == (0.0, 5.0) and f.value(0.0, 0.0, 2.0) == pytest.approx(300.0)
