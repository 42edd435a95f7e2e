"""Synthetic CF NetCDF rasters for the loader and user-data tests."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

#: Latitudes of the synthetic rasters (5 rows) [deg].
LAT = np.arange(10.0, 12.01, 0.5)


def write_cf(path: Path, lon: np.ndarray, lat: np.ndarray = LAT, *,
             times: np.ndarray | None = None, units: str = "days since 2020-01-01",
             values: np.ndarray | None = None, resolution: str | None = None,
             time_axis: bool = True) -> Path:
    """A CF file ``v(time, lat, lon)`` (or ``v(lat, lon)``), values ``lon + 10 lat + 100 k``."""
    times = np.arange(4, dtype=float) * 10.0 if times is None else np.asarray(times, float)
    if values is None:
        k = np.arange(times.size)[:, None, None]
        values = (np.asarray(lon)[None, None, :] + 10.0 * np.asarray(lat)[None, :, None]
                  + 100.0 * k)
    with netCDF4.Dataset(path, "w", format="NETCDF4") as ds:
        ds.createDimension("lat", lat.size)
        ds.createDimension("lon", lon.size)
        dims: tuple[str, ...] = ("lat", "lon")
        if time_axis:
            ds.createDimension("time", times.size)
            t = ds.createVariable("time", "f8", ("time",))
            t.units, t.standard_name = units, "time"
            t[:] = times
            dims = ("time", *dims)
        la = ds.createVariable("lat", "f8", ("lat",))
        la.units = "degrees_north"
        la[:] = lat
        lo = ds.createVariable("lon", "f8", ("lon",))
        lo.units = "degrees_east"
        lo[:] = lon
        v = ds.createVariable("v", "f8", dims, fill_value=-999.0)
        v.units = "K"
        v[:] = values if time_axis else values[0]
        if resolution is not None:
            ds.time_coverage_resolution = resolution
        if not time_axis:
            ds.time_coverage_start = "2020-01-01T00:00:00Z"
            ds.time_coverage_end = "2020-01-02T00:00:00Z"
    return path
