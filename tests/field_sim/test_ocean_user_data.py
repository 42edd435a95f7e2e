"""A user's own CF NetCDF rasters: every loader case on synthetic files, and the real file.

The real file is the OC-CCI chlorophyll of the repository's ``data/``.

Oracles: values written into the files (linear in lon, lat and time, so interpolation is exact),
the equirectangular width ``R cos(lat_c) dlon``, and independent time arithmetic.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from cf_files import LAT, write_cf
from stipp_testing import data_file

from stipp_contract.errors import DataError
from stipp_field_sim.ocean import OceanField

R = 6371.0


def test_a_time_axis_in_wrong_units_is_an_error_and_time_spacing_overrides_it(
        tmp_path: Path) -> None:
    # OC-CCI style: the months written as 1..12 "seconds since 1970" (issue 25: an error now).
    path = write_cf(tmp_path / "s.nc", np.arange(0.0, 2.01, 0.5), times=np.arange(1.0, 13.0),
                    units="seconds since 1970-01-01")
    with pytest.raises(DataError, match=r"counts seconds \('seconds since 1970-01-01'\) and "
                       r"its 12 rasters are 1 s apart.*--time-spacing DAYS"):
        OceanField.from_netcdf(path, "v", standardise=False)
    # Hours 1..12 since an origin are odd (a spacing of an hour is not a survey's) but data.
    hours = write_cf(tmp_path / "h.nc", np.arange(0.0, 2.01, 0.5), times=np.arange(1.0, 13.0),
                     units="hours since 1970-01-01", resolution="P1M")
    with pytest.warns(RuntimeWarning, match=r"12 rasters decoded 0.04167 days apart.*"
                      r"'hours since 1970-01-01'.*time_spacing \[days\] "
                      r"\(survey --time-spacing"):
        f = OceanField.from_netcdf(hours, "v", standardise=False)
    assert f.t_range[1] == pytest.approx(11.0 / 24.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = OceanField.from_netcdf(path, "v", standardise=False, time_spacing=30.0)
    np.testing.assert_allclose(g.times, 30.0 * np.arange(12))
    # Same rasters, only their times replaced: raster 3 at t = 90.
    assert g.value(0.0, 0.0, 90.0) == pytest.approx(0.0 + 100.0 + 300.0)


def test_a_spacing_unlike_the_declared_time_resolution_warns(tmp_path: Path) -> None:
    path = write_cf(tmp_path / "r.nc", np.arange(0.0, 2.01, 0.5), times=np.arange(4.0),
                    resolution="P1M")
    with pytest.warns(RuntimeWarning, match=r"time_coverage_resolution P1M \(30.44 d\)"):
        OceanField.from_netcdf(path, "v")
    ok = write_cf(tmp_path / "ok.nc", np.arange(0.0, 2.01, 0.5), times=30.0 * np.arange(4.0),
                  resolution="P1M")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        OceanField.from_netcdf(ok, "v")


def test_time_spacing_and_resample_are_different_options(tmp_path: Path) -> None:
    path = write_cf(tmp_path / "t.nc", np.arange(0.0, 2.01, 0.5))  # rasters at 0, 10, 20, 30
    resampled = OceanField.from_netcdf(path, "v", standardise=False, time_step=5.0)
    np.testing.assert_allclose(resampled.times, 5.0 * np.arange(7))
    assert resampled.value(0.0, 0.0, 15.0) == pytest.approx(100.0 + 150.0)
    respaced = OceanField.from_netcdf(path, "v", standardise=False, time_spacing=5.0)
    np.testing.assert_allclose(respaced.times, 5.0 * np.arange(4))
    assert respaced.value(0.0, 0.0, 15.0) == pytest.approx(100.0 + 300.0)


def test_a_start_between_rasters_starts_the_field_there(tmp_path: Path) -> None:
    path = write_cf(tmp_path / "b.nc", np.arange(0.0, 2.01, 0.5))  # 2020-01-01 + 0, 10, 20, 30
    f = OceanField.from_netcdf(path, "v", standardise=False, start="2020-01-05",
                               end="2020-01-28")
    assert f.t_range == (0.0, 23.0)
    np.testing.assert_allclose(f.times, [0.0, 6.0, 16.0, 23.0])
    assert f.time_origin == np.datetime64("2020-01-05", "ns")
    # Linear in time: 4 days after raster 0 is 0.4 of the way to raster 1.
    assert f.value(0.0, 0.0, 0.0) == pytest.approx(100.0 + 40.0)
    assert f.value(0.0, 0.0, 23.0) == pytest.approx(100.0 + 270.0)


@pytest.mark.parametrize("lon", [
    np.concatenate([np.arange(178.0, 179.6, 0.5), np.arange(-180.0, -177.9, 0.5)]),  # -180..180
    np.concatenate([np.arange(358.0, 359.6, 0.5), np.arange(0.0, 2.01, 0.5)]),        # 0..360
], ids=["across-180", "across-0"])
def test_longitudes_are_unwrapped_across_the_seam(tmp_path: Path, lon: np.ndarray) -> None:
    path = write_cf(tmp_path / "d.nc", lon, values=np.ones((4, LAT.size, lon.size)))
    f = OceanField.from_netcdf(path, "v", standardise=False)
    width = R * math.cos(math.radians(11.0)) * math.radians(4.0)  # 9 cells, 0.5 deg apart
    assert f.bounds[1] == pytest.approx(width, rel=1e-9)
    np.testing.assert_allclose(np.diff(f.x), width / 8, rtol=1e-9)
    lon0, _ = f.lonlat(0.0, 0.0)
    assert float(lon0) in (pytest.approx(178.0), pytest.approx(-2.0))


def test_inf_is_missing_data_and_an_all_inf_cell_is_land(tmp_path: Path) -> None:
    lon = np.arange(0.0, 2.01, 0.5)
    vals = np.broadcast_to(lon[None, None, :] + 10.0 * LAT[None, :, None]
                           + 100.0 * np.arange(4)[:, None, None], (4, 5, 5)).copy()
    vals[1, 2, 2] = np.inf  # a gap in one raster
    vals[:, 0, 0] = -np.inf  # inf at every time: land
    path = write_cf(tmp_path / "i.nc", lon, values=vals)
    f = OceanField.from_netcdf(path, "v", standardise=False)
    assert f.land.sum() == 1 and f.land[0, 0]
    assert np.all(np.isfinite(f.frames[:, ~f.land]))
    # The gap is filled by linear interpolation in time, which the linear data make exact.
    assert f.frames[1, 2, 2] == pytest.approx(1.0 + 110.0 + 100.0)


def test_latitudes_outside_the_globe_are_rejected(tmp_path: Path) -> None:
    path = write_cf(tmp_path / "l.nc", np.arange(0.0, 2.01, 0.5), lat=np.arange(80.0, 100.1, 5.0))
    with pytest.raises(DataError, match=r"latitudes of 'v' .* must lie in \[-90, 90\], got "
                       r"80\.\.100"):
        OceanField.from_netcdf(path, "v")


def test_a_single_raster_is_an_error_or_a_static_field_when_asked(tmp_path: Path) -> None:
    path = write_cf(tmp_path / "one.nc", np.arange(0.0, 2.01, 0.5), time_axis=False)
    with pytest.raises(DataError, match=r"holds a single raster of 'v'.*static_span / --static"):
        OceanField.from_netcdf(path, "v")
    f = OceanField.from_netcdf(path, "v", standardise=False, static_span=30.0)
    assert f.t_range == (0.0, 30.0)
    assert f.value(0.0, 0.0, 0.0) == pytest.approx(f.value(0.0, 0.0, 30.0))
    assert f.value(0.0, 0.0, 17.0) == pytest.approx(100.0)


def test_the_real_oc_cci_file_loads_with_its_island_and_no_warning() -> None:
    path = data_file("oc-cci-chlor_a-oahu-monthly.nc")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = OceanField.from_netcdf(path, "chlor_a")
    assert f.times.size == 300 and f.frames.shape == (300, 17, 21)
    assert f.time_origin == np.datetime64("1998-01-01", "ns")
    assert f.t_range[1] == (np.datetime64("2022-12-01") - np.datetime64("1998-01-01")).astype(int)
    assert int(f.land.sum()) == 45  # Oahu: NaN in all 300 months
    lon, lat = f.lonlat(0.0, 0.0)
    assert float(lon) == pytest.approx(201.604, abs=1e-3) and float(lat) == pytest.approx(
        21.146, abs=1e-3)
    assert f.physical_units == "mg m-3"
