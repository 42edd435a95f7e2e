"""Small CF NetCDF rasters written by xarray for the raster-rule tests (issue 25)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

#: Latitudes of the small rasters (3 rows) [deg].
LAT = np.array([10.0, 11.0, 12.0])


def write(path: Path, values: np.ndarray, lon: np.ndarray, *, times: object = None,
          time_units: str = "days since 2020-01-01", attrs: dict | None = None,
          fill: float | None = None) -> Path:
    """``v(time, lat, lon)`` (or ``v(lat, lon)`` with ``times=None``) written by xarray.

    ``fill=None`` writes no ``_FillValue`` at all (xarray would otherwise add NaN's).
    """
    dims = ("lat", "lon") if times is None else ("time", "lat", "lon")
    coords: dict = {"lat": ("lat", LAT, {"units": "degrees_north"}),
                    "lon": ("lon", np.asarray(lon, float), {"units": "degrees_east"})}
    enc: dict = {"v": {"_FillValue": fill}}
    if times is not None:
        coords["time"] = ("time", np.asarray(times, float),
                          {"units": time_units, "standard_name": "time"})
        enc["time"] = {"_FillValue": None}
    da = xr.DataArray(values, dims=dims, coords=coords, name="v", attrs=attrs or {"units": "K"})
    ds = da.to_dataset()
    ds["v"].encoding.update(enc["v"])
    ds.to_netcdf(path, encoding=enc, engine="netcdf4")
    return path


def write_island(path: Path, *, times: object = None,
                 time_units: str = "days since 2021-01-01") -> Path:
    """101 x 81 cells of 0.01 deg from (200 E, 20 N), an island of radius 15 cells at (50, 40).

    Values ``x + y + 10 k`` in raster ``k`` (cell indices), NaN on the island; five rasters
    10 days apart by default, or ``v(lat, lon)`` (no time at all) with ``times=False``.
    """
    gx, gy = np.meshgrid(np.arange(101.0), np.arange(81.0))
    island = np.hypot(gx - 50.0, gy - 40.0) <= 15.0
    t = 10.0 * np.arange(5) if times is None else times
    nt = 1 if t is False else len(t)  # type: ignore[arg-type]
    frames = np.stack([gx + gy + 10.0 * k for k in range(nt)])
    frames[:, island] = np.nan
    lat = 20.0 + np.arange(81) * 0.01
    lon = 200.0 + np.arange(101) * 0.01
    dims = ("time", "lat", "lon") if t is not False else ("lat", "lon")
    coords: dict = {"lat": ("lat", lat, {"units": "degrees_north"}),
                    "lon": ("lon", lon, {"units": "degrees_east"})}
    enc: dict = {"sst": {"_FillValue": np.nan}}
    if t is not False:
        coords["time"] = ("time", np.asarray(t, float), {"units": time_units})
        enc["time"] = {"_FillValue": None}
    data = frames if t is not False else frames[0]
    xr.Dataset({"sst": (dims, data, {"units": "K"})}, coords=coords).to_netcdf(
        path, encoding=enc, engine="netcdf4")
    return path
