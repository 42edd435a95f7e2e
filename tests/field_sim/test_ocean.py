"""Ocean rasters: OSTIA default, MODIS L3m layout, projected axes, land mask, loader errors.

The default dataset is checked against a direct netCDF4 read with independent time arithmetic.
"""

from __future__ import annotations

import math
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from stipp_contract.errors import ConfigError, DataError, OutOfDomainError
from stipp_field_sim import ocean
from stipp_field_sim.ocean import OceanField
from stipp_field_sim.sensor import PointSensor

R = 6371.0
LAT = np.arange(40.0, 29.99, -0.5)  # descending, as in MODIS L3m
LON = np.arange(-130.0, -114.99, 0.5)


def rrs(lon: np.ndarray, lat: np.ndarray, k: float) -> np.ndarray:
    """Synthetic reflectance [sr^-1], linear in lon, lat and file index k (8-day steps)."""
    return 0.004 + 1e-4 * (lon + 130.0) + 2e-4 * (lat - 30.0) + 5e-4 * k


def write_modis_l3m(path: Path, k: int, cloud: bool = False, coverage: bool = True,
                    variable: str = "Rrs_443") -> Path:
    """One file in the NASA OceanColor L3m layout (packed int16, lat/lon dims, no time axis)."""
    lon2, lat2 = np.meshgrid(LON, LAT)
    vals = rrs(lon2, lat2, k)
    vals[(lon2 >= -119.0) & (lat2 >= 36.0)] = np.nan  # land
    if cloud:
        vals[(lon2 == -124.0) & (lat2 == 34.0)] = np.nan
    with netCDF4.Dataset(path, "w", format="NETCDF4") as ds:
        ds.createDimension("lat", LAT.size)
        ds.createDimension("lon", LON.size)
        ds.createDimension("rgb", 3)
        ds.createDimension("eightbitcolor", 256)
        v = ds.createVariable(variable, "i2", ("lat", "lon"), fill_value=np.int16(-32767))
        v.long_name = "Remote sensing reflectance at 443 nm"
        v.units = "sr^-1"
        v.scale_factor = np.float32(2e-6)
        v.add_offset = np.float32(0.05)
        v.valid_min = np.int16(-30000)
        v.valid_max = np.int16(25000)
        v.set_auto_maskandscale(False)  # write the packed int16 counts, as OBPG does
        v[:] = np.where(np.isnan(vals), -32767, np.round((vals - 0.05) / 2e-6)).astype(np.int16)
        la = ds.createVariable("lat", "f4", ("lat",))
        la.units, la.standard_name = "degrees_north", "latitude"
        la[:] = LAT
        lo = ds.createVariable("lon", "f4", ("lon",))
        lo.units, lo.standard_name = "degrees_east", "longitude"
        lo[:] = LON
        pal = ds.createVariable("palette", "u1", ("rgb", "eightbitcolor"))
        pal[:] = np.zeros((3, 256), dtype=np.uint8)
        start = np.datetime64("2020-01-01") + np.timedelta64(8 * k, "D")
        ds.product_name = f"AQUA_MODIS.{k}.L3m.8D.RRS.Rrs_443.4km.nc"
        ds.map_projection = "Equidistant Cylindrical"
        if coverage:
            ds.time_coverage_start = f"{start}T00:00:00.000Z"
            ds.time_coverage_end = f"{start + np.timedelta64(8, 'D')}T00:00:00.000Z"
    return path


@pytest.fixture
def modis_files(tmp_path: Path) -> list[Path]:
    return [write_modis_l3m(tmp_path / f"A{k}.nc", k, cloud=(k == 1)) for k in (2, 0, 1)]


BBOX = (-126.0, -118.0, 32.0, 38.0)


def test_modis_l3m_files_load_with_packing_land_and_coverage_times(
    modis_files: list[Path],
) -> None:
    f = OceanField.from_netcdf(modis_files, "Rrs_443", bbox=BBOX, standardise=False)
    assert f.frames.shape == (3, 13, 17)
    np.testing.assert_allclose(f.times, [0.0, 8.0, 16.0])  # midpoints, days since 2020-01-05
    assert f.time_origin == np.datetime64("2020-01-05T00:00:00", "ns")
    assert f.physical_units == "sr^-1" and f.units == "sr^-1"
    # Equirectangular about the box centre latitude (35 N), y ascending.
    dx = R * math.cos(math.radians(35.0)) * math.radians(0.5)
    np.testing.assert_allclose(np.diff(f.x), dx, rtol=1e-6)
    np.testing.assert_allclose(np.diff(f.y), R * math.radians(0.5), rtol=1e-6)
    lon, lat = f.lonlat(f.x, f.y)
    np.testing.assert_allclose(lon, np.arange(-126.0, -117.99, 0.5), atol=1e-4)
    np.testing.assert_allclose(lat, np.arange(32.0, 38.01, 0.5), atol=1e-4)
    glon, glat = np.meshgrid(lon, lat)
    land = (glon >= -119.0 - 1e-6) & (glat >= 36.0 - 1e-6)
    np.testing.assert_array_equal(f.land, land)
    gx, gy = np.meshgrid(f.x, f.y)
    for k in range(3):
        got = f.value(gx, gy, 8.0 * k)
        np.testing.assert_allclose(got[~land], rrs(glon, glat, k)[~land], atol=2e-6)
        assert np.all(np.isnan(got[land]))
    # The cloud gap of the middle composite is filled by interpolation in time.
    i, j = np.argmin(abs(lat - 34.0)), np.argmin(abs(lon + 124.0))
    assert f.frames[1, i, j] == pytest.approx(rrs(-124.0, 34.0, 1), abs=2e-6)
    # Linear in time between composites.
    np.testing.assert_allclose(f.value(gx, gy, 4.0)[~land], rrs(glon, glat, 0.5)[~land],
                               atol=2e-6)


def test_modis_resampled_weekly_and_standardised(modis_files: list[Path]) -> None:
    f = OceanField.from_netcdf(modis_files, "Rrs_443", bbox=BBOX, time_step=7.0)
    np.testing.assert_allclose(f.times, [0.0, 7.0, 14.0])
    ocean_vals = f.frames[:, ~f.land]
    assert ocean_vals.mean() == pytest.approx(0.0, abs=1e-12)
    assert ocean_vals.std() == pytest.approx(1.0, rel=1e-12)
    gx, gy = np.meshgrid(f.x, f.y)
    lon, lat = f.lonlat(gx, gy)
    phys = f.to_physical(f.value(gx, gy, 7.0))
    np.testing.assert_allclose(phys[~f.land], rrs(lon, lat, 7.0 / 8.0)[~f.land], atol=2e-6)
    assert f.units == "1 (standardised sr^-1)"


def test_bilinear_interpolation_drops_land_weights_at_the_coast(
    modis_files: list[Path],
) -> None:
    f = OceanField.from_netcdf(modis_files, "Rrs_443", bbox=BBOX, standardise=False)
    # Between an ocean cell (-119.5 E) and a land cell (-119.0 E) at 36 N, nearer the ocean one:
    # the value is the ocean cell's; nearer the land one, the point is invalid.
    x_ocean, y36 = f.projection.forward(-119.5, 36.0)
    x_land, _ = f.projection.forward(-119.0, 36.0)
    near_ocean = x_ocean + 0.3 * (x_land - x_ocean)
    near_land = x_ocean + 0.7 * (x_land - x_ocean)
    assert f.value(near_ocean, y36, 0.0) == pytest.approx(rrs(-119.5, 36.0, 0), abs=2e-6)
    assert np.isnan(f.value(near_land, y36, 0.0))
    assert bool(f.is_valid(near_ocean, y36)) and not bool(f.is_valid(near_land, y36))


def test_projected_axes_in_metres_with_a_time_axis(tmp_path: Path) -> None:
    path = tmp_path / "proj.nc"
    x = np.arange(0.0, 50001.0, 10000.0)  # m
    y = np.arange(0.0, 30001.0, 10000.0)
    with netCDF4.Dataset(path, "w") as ds:
        ds.createDimension("time", 3)
        ds.createDimension("y", y.size)
        ds.createDimension("x", x.size)
        t = ds.createVariable("time", "f8", ("time",))
        t.units, t.calendar = "days since 2021-03-01", "standard"
        t[:] = [0.0, 14.0, 28.0]
        for name, vals in (("x", x), ("y", y)):
            c = ds.createVariable(name, "f8", (name,))
            c.units = "m"
            c.standard_name = f"projection_{name}_coordinate"
            c[:] = vals
        v = ds.createVariable("chl", "f4", ("time", "y", "x"), fill_value=np.float32(-999))
        v.units = "mg m-3"
        v[:] = (np.arange(3)[:, None, None] + 0.001 * x[None, None, :] + 0 * y[None, :, None])
    f = OceanField.from_netcdf(path, "chl", bbox=(10000.0, 40000.0, 0.0, 30000.0),
                               time_unit="week", standardise=False)
    np.testing.assert_allclose(f.x, [0.0, 10.0, 20.0, 30.0])  # km, origin at the first cell
    np.testing.assert_allclose(f.y, [0.0, 10.0, 20.0, 30.0])
    np.testing.assert_allclose(f.times, [0.0, 2.0, 4.0])  # weeks
    assert f.value(5.0, 10.0, 1.0) == pytest.approx(0.5 + 15.0)
    assert f.projection.inverse(0.0, 0.0) == (10.0, 0.0)


def test_default_ocean_field_matches_a_direct_netcdf4_read() -> None:
    f = ocean.default_ocean_field(standardise=False)
    assert f.frames.shape == (53, 18, 17)
    np.testing.assert_allclose(f.times, np.arange(0.0, 365.0, 7.0))
    assert f.time_origin == np.datetime64("2007-07-16", "ns")
    assert f.bounds[1] == pytest.approx(1482.6, abs=0.5)
    assert f.bounds[3] == pytest.approx(1050.2, abs=0.5)
    assert int(f.land.sum()) == 20
    with netCDF4.Dataset(ocean.default_ocean_path()) as ds:
        lon = ds["longitude"][:].data
        sel = np.flatnonzero((lon > 265.8) & (lon < 279.2))
        sst = ds["surface_temperature"][:, :, sel].filled(np.nan)
        tvar = ds["time"]
        when = netCDF4.num2date(tvar[:], tvar.units, tvar.calendar,
                                only_use_cftime_datetimes=False)
    days = np.array([(np.datetime64(w.isoformat()) - np.datetime64("2007-07-16"))
                     / np.timedelta64(1, "D") for w in when])
    for t in (0.0, 7.0, 182.0, 364.0):
        k = np.searchsorted(days, t) - 1
        w = (t - days[k]) / (days[k + 1] - days[k])
        expected = (1 - w) * sst[k] + w * sst[k + 1]
        got = f.frames[int(t // 7)]
        np.testing.assert_allclose(got[~f.land], expected[~f.land], rtol=1e-6)
    assert np.all(np.isnan(sst[:, f.land]))
    assert 285.0 < np.nanmin(f.frames) and np.nanmax(f.frames) < 305.0


def test_default_ocean_field_is_standardised_and_galapagos_is_land() -> None:
    f = ocean.default_ocean_field()
    vals = f.frames[:, ~f.land]
    assert vals.mean() == pytest.approx(0.0, abs=1e-10)
    assert vals.std() == pytest.approx(1.0, rel=1e-10)
    assert 295.0 < f.offset < 300.0 and f.scale > 1.0
    x, y = f.projection.forward(-90.8333, -0.5556)  # Isabela, Galapagos
    assert not bool(f.is_valid(x, y))
    assert np.isnan(f.value(x, y, 10.0))
    assert np.isnan(f.snapshot(0.0)).sum() > 0
    with pytest.raises(OutOfDomainError, match="on a masked \\(land\\) cell"):
        PointSensor(f, 0.01, np.random.default_rng(0)).measure(float(x), float(y), 10.0)
    assert ocean.WAVE_GLIDER_SPEED_KM_PER_DAY * 7 == pytest.approx(330.0)


# Errors -----------------------------------------------------------------------------------


def test_wrong_variable_lists_the_available_ones(modis_files: list[Path]) -> None:
    with pytest.raises(DataError, match=r"variable 'Rrs_44' not found in .*A2.nc; available "
                                        r"data variables: \['Rrs_443', 'palette'\]"):
        OceanField.from_netcdf(modis_files, "Rrs_44")


def test_wrong_dimensions(tmp_path: Path) -> None:
    path = tmp_path / "depth.nc"
    with netCDF4.Dataset(path, "w") as ds:
        for name, n in (("depth", 2), ("lat", 3), ("lon", 4), ("a", 3), ("b", 4)):
            ds.createDimension(name, n)
        for name, vals, units in (("lat", [0, 1, 2], "degrees_north"),
                                  ("lon", [0, 1, 2, 3], "degrees_east")):
            c = ds.createVariable(name, "f8", (name,))
            c.units = units
            c[:] = vals
        ds.createVariable("sst", "f4", ("depth", "lat", "lon"))[:] = np.ones((2, 3, 4))
        ds.createVariable("odd", "f4", ("a", "b"))[:] = np.ones((3, 4))
        ds.time_coverage_start = "2020-01-01T00:00:00Z"
        ds.time_coverage_end = "2020-01-02T00:00:00Z"
    with pytest.raises(DataError, match="extra dimension 'depth' of size 2 .*select one 'depth'"):
        OceanField.from_netcdf(path, "sst")
    with pytest.raises(DataError, match=r"has dimensions \('a', 'b'\); expected \(time, lat, "):
        OceanField.from_netcdf(path, "odd")


def test_files_without_time_need_explicit_times(tmp_path: Path) -> None:
    paths = [write_modis_l3m(tmp_path / f"n{k}.nc", k, coverage=False) for k in range(2)]
    with pytest.raises(DataError, match="has no time axis.*pass times="):
        OceanField.from_netcdf(paths, "Rrs_443", bbox=BBOX)
    f = OceanField.from_netcdf(paths, "Rrs_443", bbox=BBOX, times=["2020-01-01", "2020-01-08"])
    np.testing.assert_allclose(f.times, [0.0, 7.0])
    with pytest.raises(DataError, match="times has 1 entries for 2 files"):
        OceanField.from_netcdf(paths, "Rrs_443", times=["2020-01-01"])


def test_loader_errors(tmp_path: Path, modis_files: list[Path]) -> None:
    with pytest.raises(DataError, match="NetCDF file not found: .*nope.nc"):
        OceanField.from_netcdf(tmp_path / "nope.nc", "Rrs_443")
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    with pytest.raises(DataError, match="cannot read .*bad.nc as NetCDF"):
        OceanField.from_netcdf(bad, "Rrs_443")
    with pytest.raises(DataError, match=r"bbox \(10.0, 20.0, 0.0, 5.0\) selects 0 x 0 cells"):
        OceanField.from_netcdf(modis_files, "Rrs_443", bbox=(10.0, 20.0, 0.0, 5.0))
    # Across the dateline is a box (issue 25), here one off the data.
    with pytest.raises(DataError, match=r"bbox \(170.0, -170.0, 0.0, 5.0\) selects 0 x 0"):
        OceanField.from_netcdf(modis_files, "Rrs_443", bbox=(170.0, -170.0, 0.0, 5.0))
    with pytest.raises(ConfigError, match="bbox must be .*ymin < ymax"):
        OceanField.from_netcdf(modis_files, "Rrs_443", bbox=(230.0, 240.0, 5.0, 0.0))
    with pytest.raises(DataError, match="time window .* inside the data's"):
        OceanField.from_netcdf(modis_files, "Rrs_443", start="2019-06-01")
    with pytest.raises(ConfigError, match="time_unit must be one of"):
        OceanField.from_netcdf(modis_files, "Rrs_443", time_unit="month")
    with pytest.raises(ConfigError, match="time_step must be a finite number > 0"):
        OceanField.from_netcdf(modis_files, "Rrs_443", time_step=0.0)
    with pytest.raises(DataError, match="every cell is land"):
        OceanField.from_netcdf(modis_files, "Rrs_443", bbox=(-119.0, -115.0, 36.0, 40.0))
    with pytest.raises(DataError, match="two rasters have the same time"):
        OceanField.from_netcdf([modis_files[0], modis_files[0]], "Rrs_443")


def test_files_with_different_grids_are_rejected(tmp_path: Path) -> None:
    a = write_modis_l3m(tmp_path / "a.nc", 0)
    b = tmp_path / "b.nc"
    with netCDF4.Dataset(b, "w") as ds:
        ds.createDimension("lat", 2)
        ds.createDimension("lon", 2)
        for name, units in (("lat", "degrees_north"), ("lon", "degrees_east")):
            c = ds.createVariable(name, "f4", (name,))
            c.units = units
            c[:] = [35.0, 35.5] if name == "lat" else [-125.0, -124.5]
        ds.createVariable("Rrs_443", "f4", ("lat", "lon"))[:] = np.ones((2, 2))
        ds.time_coverage_start = "2020-01-09T00:00:00Z"
        ds.time_coverage_end = "2020-01-17T00:00:00Z"
    with pytest.raises(DataError, match="has a different grid from .*a.nc"):
        OceanField.from_netcdf([a, b], "Rrs_443")
