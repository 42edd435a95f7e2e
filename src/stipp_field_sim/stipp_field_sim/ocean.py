r"""Ocean raster fields: gridded satellite/analysis time series as a survey ground truth.

Implements the environment of Booth & Carpin, Sec. IV-C "Ocean particulate mapping scenario":
weekly rasters over a region of about 1500 x 1000 km, surveyed by a Wave Glider that covers at
most 330 km per week. The paper used MODIS-Aqua L3 mapped remote-sensing reflectance at 443 nm
(``Rrs_443``) off California for 2020; :meth:`OceanField.from_netcdf` reads those NASA
OceanColor L3m files as downloaded (one file per composite period, ``lat``/``lon`` dimensions,
time from the ``time_coverage_start``/``time_coverage_end`` attributes), and any CF-convention
NetCDF with a time axis or one file per time step, geographic (lat/lon) or projected (x/y in m
or km) axes.

Default dataset (:func:`default_ocean_field`), which needs no download: the monthly OSTIA sea
surface temperature analysis shipped in the PyPI package ``iris-sample-data``
(``sample_data/ostia_monthly.nc``, Met Office, 0.833 deg x 0.556 deg, 2006-04 to 2010-09,
5 S - 4.4 N):

* region: the eastern equatorial Pacific cold tongue, cell centres 94.17 W - 80.83 W,
  5.00 S - 4.44 N (17 x 18 cells, about 1482 x 1050 km), with the Galapagos Islands and the coast
  of Ecuador/Peru as land (20 of 306 cells);
* period: 2007-07-16 to 2008-07-14, the 2007-08 La Nina (regional mean SST 22.2 - 27.8 C),
  interpolated linearly from the monthly means to 53 weekly rasters;
* units: time in days since 2007-07-16 (t = 0, 7, ..., 364), map in km, values standardised SST
  (``physical [K] = value * scale + offset``).

Map projection: local equirectangular about the bounding box (x = R cos(lat_c) dlon,
y = R dlat, R = 6371.0 km, origin at the first cell centre); its scale error in x is
``|cos(lat) / cos(lat_c) - 1|``, below 0.4 % on the default region and about 6 % at the edges of
a 10-degree box at 35 N.

Values: land (cells that are NaN at every time step, or an explicit mask) is masked: the vehicle
cannot enter it and the sensor cannot sample it (:meth:`ScalarField.is_valid`). Ocean cells that
are NaN only at some time steps (clouds in MODIS composites) are filled by linear interpolation
in time. By default values are standardised to mean 0 and standard deviation 1 over the ocean
cells of the space-time volume, so a zero-mean GP with unit prior variance is a sensible prior.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stipp_contract.errors import ConfigError, DataError
from stipp_field_sim.field import ScalarField

#: Raster values beyond this magnitude are fill values or faults, not data [physical units].
MAX_ABS_RASTER_VALUE = 1e30
#: Fill sentinels common in rasters whose files do not declare them (no ``_FillValue`` or
#: ``missing_value``): treated as missing data, with a warning (issue 25). 9.96921e36 is
#: netCDF's default float fill.
FILL_SENTINELS: tuple[float, ...] = (-999.0, -9999.0, -32768.0, 9.969209968386869e36)

__all__ = [
    "EARTH_RADIUS_KM",
    "FILL_SENTINELS",
    "MAX_ABS_RASTER_VALUE",
    "WAVE_GLIDER_KM_PER_WEEK",
    "WAVE_GLIDER_SPEED_KM_PER_DAY",
    "DEFAULT_REGION",
    "Projection",
    "OceanField",
    "default_ocean_field",
    "default_ocean_path",
]

EARTH_RADIUS_KM = 6371.0
#: Paper Sec. IV-C: Wave Glider long-mission average of 1.5 knots, at most 330 km per week.
WAVE_GLIDER_KM_PER_WEEK = 330.0
#: The same in the ocean default's time unit (days): 47.14 km / day.
WAVE_GLIDER_SPEED_KM_PER_DAY = WAVE_GLIDER_KM_PER_WEEK / 7.0
#: Bounding box (lon_min, lon_max, lat_min, lat_max) [deg] of the default region.
DEFAULT_REGION = (-94.5, -80.5, -5.1, 4.6)
_DEFAULT_START = "2007-07-16"
_DEFAULT_END = "2008-07-14"

_TIME_UNITS = {"day": 1.0, "week": 7.0, "hour": 1.0 / 24.0}
_LAT_NAMES = ("lat", "latitude", "nav_lat")
_LON_NAMES = ("lon", "longitude", "nav_lon")
_Y_NAMES = ("y", "projection_y_coordinate", "northing")
_X_NAMES = ("x", "projection_x_coordinate", "easting")
_TIME_NAMES = ("time", "t")
_M_UNITS = ("m", "metre", "meter", "metres", "meters")
_KM_UNITS = ("km", "kilometre", "kilometer", "kilometres", "kilometers")


@dataclass(frozen=True)
class Projection:
    """Mapping between source coordinates and the metric map [km].

    Attributes:
        kind: ``"equirectangular"`` (source in degrees lon/lat) or ``"identity"`` (projected
            source axes, already metric).
        x0: Source x (lon [deg] or projected [km]) of map x = 0.
        y0: Source y (lat [deg] or projected [km]) of map y = 0.
        lat_c: Reference latitude of the equirectangular projection [deg].
    """

    kind: str
    x0: float
    y0: float
    lat_c: float = 0.0

    def forward(self, sx: np.ndarray, sy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Source coordinates (lon, lat [deg] or projected [km]) to map ``(x, y)`` [km]."""
        sx, sy = np.asarray(sx, dtype=float), np.asarray(sy, dtype=float)
        if self.kind == "identity":
            return sx - self.x0, sy - self.y0
        k = math.pi / 180.0 * EARTH_RADIUS_KM
        return k * math.cos(math.radians(self.lat_c)) * (sx - self.x0), k * (sy - self.y0)

    def inverse(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map ``(x, y)`` [km] back to source coordinates (lon, lat [deg] or projected [km])."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.kind == "identity":
            return x + self.x0, y + self.y0
        k = math.pi / 180.0 * EARTH_RADIUS_KM
        return self.x0 + x / (k * math.cos(math.radians(self.lat_c))), self.y0 + y / k


def _fill_time_gaps(frames: np.ndarray, times: np.ndarray, land: np.ndarray) -> np.ndarray:
    """Fill NaN of ocean cells by linear interpolation in time (ends held constant)."""
    out = frames.copy()
    gaps = np.isnan(out).any(axis=0) & ~land
    for iy, ix in zip(*np.nonzero(gaps), strict=True):
        series = out[:, iy, ix]
        ok = ~np.isnan(series)
        out[:, iy, ix] = np.interp(times, times[ok], series[ok])
    return out


class OceanField(ScalarField):
    """Time series of rasters on a rectilinear metric grid with a land mask.

    Interpolation is bilinear in space between cell centres, with the weights of land cells
    dropped (so values stay defined up to the coast), and linear in time between rasters. A
    point is valid when it lies inside ``bounds`` (the extent of the cell centres) and its
    nearest cell is ocean.

    Attributes:
        x: Cell-centre x, ``(nx,)`` ascending [km].
        y: Cell-centre y, ``(ny,)`` ascending [km].
        frames: Values, ``(nt, ny, nx)`` [``units``], NaN on land.
        land: Land mask, ``(ny, nx)`` bool.
        offset: Physical value of field value 0 [``physical_units``].
        scale: Physical value per field unit [``physical_units``].
        physical_units: Units of the source variable.
        time_unit: ``"day"``, ``"week"`` or ``"hour"``.
        time_origin: Calendar time of t = 0 (``numpy.datetime64``), or None.
        projection: The :class:`Projection` from source coordinates to the map.
        source: Free-form provenance (files, variable, region, period).
    """

    def __init__(
        self,
        frames: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        times: np.ndarray,
        *,
        land: np.ndarray | None = None,
        name: str = "ocean raster",
        physical_units: str = "",
        standardise: bool = True,
        time_unit: str = "day",
        time_origin: np.datetime64 | None = None,
        projection: Projection | None = None,
        source: dict[str, Any] | None = None,
    ) -> None:
        """Build the field from physical rasters.

        Args:
            frames: Rasters ``(nt, ny, nx)`` [physical units]; NaN marks land or gaps.
            x: Cell-centre x, ``(nx,)`` strictly increasing [km].
            y: Cell-centre y, ``(ny,)`` strictly increasing [km].
            times: Raster times, ``(nt,)`` strictly increasing [time units], ``nt >= 2``.
            land: Optional land mask ``(ny, nx)``; default: cells NaN at every time step.
            name: Name of the quantity.
            physical_units: Units of ``frames``.
            standardise: Standardise to mean 0, std 1 over ocean cells and times.
            time_unit: Unit of ``times``.
            time_origin: Calendar time of t = 0.
            projection: Source-to-map projection (default: identity at 0).
            source: Provenance metadata.

        Raises:
            DataError: If shapes disagree, axes are not increasing, there are fewer than 2
                rasters or 2 x 2 cells, or every cell is land.
        """
        fr = np.array(frames, dtype=float)
        xs, ys, ts = (np.asarray(a, dtype=float) for a in (x, y, times))
        if fr.ndim != 3 or fr.shape[1:] != (ys.size, xs.size) or ts.shape != (fr.shape[0],):
            raise DataError(
                f"rasters must be (nt, ny, nx) matching times (nt,), y (ny,), x (nx,); got "
                f"{fr.shape}, {ts.shape}, {ys.shape}, {xs.shape}"
            )
        if ts.size < 2 or xs.size < 2 or ys.size < 2:
            raise DataError(
                f"need at least 2 rasters and 2 x 2 cells, got {ts.size} rasters of "
                f"{ys.size} x {xs.size} cells"
            )
        for nm, a in (("x", xs), ("y", ys), ("times", ts)):
            if not (np.all(np.isfinite(a)) and np.all(np.diff(a) > 0)):
                raise DataError(f"{nm} must be finite and strictly increasing")
        if time_unit not in _TIME_UNITS:
            raise ConfigError(f"time_unit must be one of {sorted(_TIME_UNITS)}, got {time_unit!r}")
        # inf, DBL_MAX or an undeclared fill sentinel (-3.4e38, 9.97e36) would poison the
        # standardisation of every cell: treat them as missing, like NaN (issue 16).
        poison = ~np.isnan(fr) & ~(np.abs(fr) <= MAX_ABS_RASTER_VALUE)
        if poison.any():
            warnings.warn(f"{int(poison.sum())} raster value(s) are non-finite or beyond "
                          f"|value| <= {MAX_ABS_RASTER_VALUE:g} (fill values?); treated as "
                          "missing", RuntimeWarning, stacklevel=2)
            fr[poison] = np.nan
        if land is None:
            land_mask = np.all(np.isnan(fr), axis=0)
        else:
            land_mask = np.asarray(land, dtype=bool)
            if land_mask.shape != fr.shape[1:]:
                raise DataError(f"land mask must be {fr.shape[1:]}, got {land_mask.shape}")
            land_mask = land_mask | np.all(np.isnan(fr), axis=0)
        if land_mask.all():
            raise DataError("every cell is land (NaN at all times): check the bbox and variable")
        fr = _fill_time_gaps(fr, ts, land_mask)
        ocean = fr[:, ~land_mask]
        if standardise:
            self.offset = float(ocean.mean())
            std = float(ocean.std())
            self.scale = std if std > 0 else 1.0
        else:
            self.offset, self.scale = 0.0, 1.0
        fr = (fr - self.offset) / self.scale
        fr[:, land_mask] = np.nan
        self.frames = fr
        self.x, self.y, self.times = xs, ys, ts
        self.land = land_mask
        self.physical_units = physical_units
        # Physical values: to_physical(value) = value * scale + offset [physical_units].
        self.units = f"1 (standardised {physical_units})" if standardise else physical_units
        self.name = name
        self.time_unit = time_unit
        self.time_origin = time_origin
        self.projection = projection or Projection("identity", 0.0, 0.0)
        self.source = dict(source or {})
        self.bounds = (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1]))
        self.t_range = (float(ts[0]), float(ts[-1]))
        self.cell_size = float(min(np.diff(xs).min(), np.diff(ys).min()))
        # Zero on land so that weighted sums need no NaN handling.
        self._filled = np.where(land_mask[None], 0.0, fr)
        self._ocean_w = (~land_mask).astype(float)

    # Geometry --------------------------------------------------------------------------

    def _nearest(self, axis: np.ndarray, v: np.ndarray) -> np.ndarray:
        i = np.clip(np.searchsorted(axis, v), 1, axis.size - 1)
        return np.where(np.abs(v - axis[i - 1]) <= np.abs(axis[i] - v), i - 1, i)

    def _valid_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return ~self.land[self._nearest(self.y, y), self._nearest(self.x, x)]

    def to_physical(self, values: np.ndarray) -> np.ndarray:
        """Convert field values to physical units, ``values * scale + offset``."""
        return np.asarray(values, dtype=float) * self.scale + self.offset

    def lonlat(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map ``(x, y)`` [km] to source coordinates (lon, lat [deg] for geographic data)."""
        return self.projection.inverse(x, y)

    # Values ----------------------------------------------------------------------------

    def value(self, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Bilinear-in-space (land weights dropped), linear-in-time interpolation.

        Args:
            x: x [km], broadcastable with ``y`` and ``t``.
            y: y [km].
            t: Times [time units] in ``t_range``.

        Returns:
            Values of shape ``broadcast(x, y, t).shape``; NaN outside the bounds or on land.

        Raises:
            InvalidInputError: For non-finite or non-broadcastable input.
            OutOfDomainError: If a time lies outside ``t_range``.
        """
        xa, ya, ta = self._broadcast_xyt(x, y, t)
        ix = np.clip(np.searchsorted(self.x, xa) - 1, 0, self.x.size - 2)
        iy = np.clip(np.searchsorted(self.y, ya) - 1, 0, self.y.size - 2)
        wx = np.clip((xa - self.x[ix]) / (self.x[ix + 1] - self.x[ix]), 0.0, 1.0)
        wy = np.clip((ya - self.y[iy]) / (self.y[iy + 1] - self.y[iy]), 0.0, 1.0)
        k = np.clip(np.searchsorted(self.times, ta) - 1, 0, self.times.size - 2)
        wt = np.clip((ta - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0, 1.0)
        num = np.zeros(xa.shape)
        den = np.zeros(xa.shape)
        f = self._filled
        for jy, sy in ((iy, 1.0 - wy), (iy + 1, wy)):
            for jx, sx in ((ix, 1.0 - wx), (ix + 1, wx)):
                w = sx * sy * self._ocean_w[jy, jx]
                num += w * ((1.0 - wt) * f[k, jy, jx] + wt * f[k + 1, jy, jx])
                den += w
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.is_valid(xa, ya), num / den, np.nan)

    # Loading ---------------------------------------------------------------------------

    @classmethod
    def from_netcdf(
        cls,
        paths: str | Path | Sequence[str | Path],
        variable: str,
        bbox: tuple[float, float, float, float] | None = None,
        time_step: float | None = None,
        *,
        start: str | np.datetime64 | None = None,
        end: str | np.datetime64 | None = None,
        times: Sequence[str | np.datetime64] | None = None,
        time_unit: str = "day",
        standardise: bool = True,
        land: np.ndarray | None = None,
        time_spacing: float | None = None,
        static_span: float | None = None,
        fill_value: float | None = None,
    ) -> OceanField:
        """Load a raster time series from CF-convention NetCDF files (via xarray).

        Time: the rasters' times are decoded from the file (CF time axis, scalar time
        coordinate or ``time_coverage_*`` attributes). A decoded spacing that disagrees with the
        file's ``time_coverage_resolution`` attribute by more than a factor of 3, or that is
        below one hour or above two years, warns (``RuntimeWarning``) with the file's time
        units and the remedy: ``time_spacing`` replaces the decoded times by
        ``first + k * time_spacing`` (a wrong time axis), while ``time_step`` resamples the
        (correct) times onto a new step. A ``start`` or ``end`` between two rasters gets a
        raster interpolated linearly at that instant, so the field starts at t = 0 exactly.

        Space: longitudes are unwrapped across the antimeridian (a -180..180 grid around 180
        and a 0..360 grid around 0 both give a contiguous domain), latitudes outside
        [-90, 90] are rejected, and ``inf`` values are treated as missing like ``_FillValue``.

        Args:
            paths: One file with a time axis, or several files each holding one or more time
                steps (e.g. NASA OceanColor MODIS L3m files, one per composite period).
            variable: Data variable to read (e.g. ``"Rrs_443"``, ``"chlor_a"``,
                ``"surface_temperature"``); packing and ``_FillValue`` are decoded.
            bbox: ``(xmin, xmax, ymin, ymax)`` in source coordinates: degrees
                ``(lon_min, lon_max, lat_min, lat_max)`` (either -180..180 or 0..360) for
                geographic data, axis units for projected data; cell centres inside are kept.
                None keeps the whole raster.
            time_step: Resample to this step [``time_unit``] from ``start`` to ``end`` by
                linear interpolation in time; None keeps the native times.
            start: First time kept / t = 0 (ISO date); default: first time in the data.
            end: Last time kept; default: last time in the data.
            times: Times of files without a time coordinate or ``time_coverage_*`` attributes,
                one per file.
            time_unit: ``"day"`` (default), ``"week"`` or ``"hour"``.
            standardise: Standardise values to mean 0, std 1 over ocean cells and times.
            land: Optional extra land mask ``(ny, nx)`` on the cropped grid (y ascending).
            time_spacing: If given, the rasters (after sorting) are ``time_spacing``
                [``time_unit``] apart from the first decoded time, whatever the file says.
            static_span: If given and the data hold a single raster, the field is that raster
                held constant over ``[0, static_span]`` [``time_unit``]; without it a single
                raster is an error. A file with no time at all (no time axis, coordinate or
                ``time_coverage_*`` attributes) is then a static field from ``start`` (default
                1970-01-01).
            fill_value: One more fill sentinel of the variable [physical units], missing data
                like ``_FillValue``, ``missing_value`` and :data:`FILL_SENTINELS` (which warn
                with their count when the file does not declare them).

        Returns:
            The field on a metric grid [km] with t in ``time_unit`` since ``start``.

        Raises:
            DataError: If a file is missing or unreadable, the variable is absent (the message
                lists the available ones), its dimensions are not (time?, lat, lon) or
                (time?, y, x), times are missing, files disagree on the grid, or the bbox or
                time window selects too little.
            ConfigError: For a bad ``time_unit``, ``time_step``, ``time_spacing``,
                ``static_span`` or bbox.
        """
        import xarray as xr  # heavy import, only needed here

        if time_unit not in _TIME_UNITS:
            raise ConfigError(f"time_unit must be one of {sorted(_TIME_UNITS)}, got {time_unit!r}")
        for nm, val in (("time_step", time_step), ("time_spacing", time_spacing),
                        ("static_span", static_span)):
            if val is not None and not (math.isfinite(val) and val > 0):
                raise ConfigError(f"{nm} must be a finite number > 0, got {val!r}")
        path_list = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
        if not path_list:
            raise DataError("no NetCDF paths given")
        if times is not None and len(times) != len(path_list):
            raise DataError(f"times has {len(times)} entries for {len(path_list)} files")
        pieces: list[tuple[np.ndarray, np.ndarray]] = []
        grid: tuple[str, np.ndarray, np.ndarray, str] | None = None
        meta: dict[str, str] = {}
        for n, path in enumerate(path_list):
            if not path.is_file():
                raise DataError(f"NetCDF file not found: {path}")
            try:
                ds = xr.open_dataset(path)
            except (OSError, ValueError) as exc:
                raise DataError(f"cannot read {path} as NetCDF: {exc}") from exc
            with ds:
                file_time = None if times is None else np.datetime64(times[n], "ns")
                if file_time is None and static_span is not None and not _has_time(ds):
                    file_time = np.datetime64(start or "1970-01-01", "ns")
                kind, sx, sy, vals, tvals, units = _read_variable(ds, variable, path, file_time,
                                                                   bbox)
                meta.setdefault("long_name", str(ds[variable].attrs.get("long_name", variable)))
                meta.setdefault("time_units", _time_units(ds))
                meta.setdefault("time_resolution",
                                str(ds.attrs.get("time_coverage_resolution", "")))
            if grid is None:
                grid = (kind, sx, sy, units)
            elif (kind != grid[0] or sx.shape != grid[1].shape or sy.shape != grid[2].shape
                  or not np.allclose(sx, grid[1]) or not np.allclose(sy, grid[2])):
                raise DataError(
                    f"{path} has a different grid from {path_list[0]} after cropping to the "
                    f"bbox ({sy.size} x {sx.size} vs {grid[2].size} x {grid[1].size} cells)"
                )
            pieces.append((tvals, vals))
        kind, sx, sy, units = grid  # type: ignore[misc]  # set by the first file
        tall = np.concatenate([p[0] for p in pieces])
        vall = np.concatenate([p[1] for p in pieces], axis=0)
        order = np.argsort(tall, kind="stable")
        tall, vall = tall[order], vall[order]
        _mask_fill_sentinels(vall, variable, path_list[0], fill_value)
        if np.any(np.diff(tall) == np.timedelta64(0)):
            raise DataError("two rasters have the same time; pass each time step once")
        unit_ns = _TIME_UNITS[time_unit] * 86400e9
        if time_spacing is not None:
            step_ns = np.timedelta64(int(round(time_spacing * unit_ns)), "ns")
            tall = tall[0] + step_ns * np.arange(tall.size)
        elif tall.size >= 2:
            _check_time_spacing(tall, meta, path_list[0], time_unit)
        if tall.size == 1:
            if static_span is None:
                raise DataError(
                    f"{path_list[0]} holds a single raster of {variable!r} (at {tall[0]}); a "
                    f"survey needs a time series: pass several files, or ask for a static field "
                    f"(static_span / --static DAYS) to hold this raster constant"
                )
            span_ns = np.timedelta64(int(round(static_span * unit_ns)), "ns")
            tall = np.array([tall[0], tall[0] + span_ns])
            vall = np.concatenate([vall, vall], axis=0)
        t0 = tall[0] if start is None else np.datetime64(start, "ns")
        t1 = tall[-1] if end is None else np.datetime64(end, "ns")
        if t0 < tall[0] or t1 > tall[-1] or t1 <= t0:
            raise DataError(
                f"time window [{t0}, {t1}] must be non-empty and inside the data's "
                f"[{tall[0]}, {tall[-1]}]"
            )
        tnum = (tall - t0).astype("timedelta64[ns]").astype(float) / unit_ns
        t_end = float((t1 - t0).astype("timedelta64[ns]").astype(float) / unit_ns)
        # Gaps (clouds) are filled at the native times, before any resampling.
        all_nan = np.all(np.isnan(vall), axis=0)
        vall = _fill_time_gaps(vall, tnum, all_nan)
        if time_step is None:
            keep = (tnum >= -1e-9) & (tnum <= t_end + 1e-9)
            tnew, frames = tnum[keep], vall[keep]
            # A start or end between two rasters: a raster interpolated at that instant, so the
            # field covers exactly [0, t_end].
            if tnew.size == 0 or tnew[0] > 1e-9:
                tnew = np.concatenate([[0.0], tnew])
                frames = np.concatenate([_interp_time(vall, tnum, np.array([0.0])), frames])
            if tnew[-1] < t_end - 1e-9:
                tnew = np.concatenate([tnew, [t_end]])
                frames = np.concatenate([frames, _interp_time(vall, tnum, np.array([t_end]))])
        else:
            tnew = np.arange(0.0, t_end + 1e-9 * max(1.0, t_end), time_step)
            frames = _interp_time(vall, tnum, tnew)
        if tnew.size < 2:
            raise DataError(
                f"the time window [{t0}, {t1}] holds {tnew.size} raster(s); need at least 2 "
                f"(widen start/end or pass time_step)"
            )
        if kind == "geographic":
            lat_c = 0.5 * (sy[0] + sy[-1])
            proj = Projection("equirectangular", float(sx[0]), float(sy[0]), float(lat_c))
        else:
            proj = Projection("identity", float(sx[0]), float(sy[0]))
        xk, _ = proj.forward(sx, np.full_like(sx, sy[0]))
        _, yk = proj.forward(np.full_like(sy, sx[0]), sy)
        return cls(
            frames, xk, yk, tnew, land=land, name=f"{variable} ({meta['long_name']})",
            physical_units=units, standardise=standardise, time_unit=time_unit,
            time_origin=t0, projection=proj,
            source={"paths": [str(p) for p in path_list], "variable": variable,
                    "bbox": bbox, "start": str(t0), "end": str(t1), "time_step": time_step,
                    "time_spacing": time_spacing, "static_span": static_span,
                    "time_units": meta.get("time_units", ""),
                    **({} if fill_value is None else {"fill_value": fill_value})},
        )


#: Decoded raster spacing outside this range [days] is implausible for a survey's rasters.
_PLAUSIBLE_SPACING_DAYS = (1.0 / 24.0, 731.0)


def _time_units(ds: Any) -> str:
    """The file's time units as written (``seconds since 1970-01-01``), or ``""``."""
    for name in _TIME_NAMES:
        if name in ds.variables:
            var = ds[name]
            return str(var.encoding.get("units", var.attrs.get("units", "")))
    return ""


def _iso_duration_days(text: str) -> float | None:
    """Days of an ISO 8601 duration such as ``P1M``, ``P8D``, ``P1Y``, ``PT6H``; None if not."""
    import re

    m = re.fullmatch(r"P(?:(\d+(?:\.\d+)?)Y)?(?:(\d+(?:\.\d+)?)M)?(?:(\d+(?:\.\d+)?)W)?"
                     r"(?:(\d+(?:\.\d+)?)D)?(?:T(?:(\d+(?:\.\d+)?)H)?(?:(\d+(?:\.\d+)?)M)?"
                     r"(?:(\d+(?:\.\d+)?)S)?)?", text.strip().upper())
    if not m or not any(m.groups()):
        return None
    y, mo, w, d, h, mi, sec = (float(g) if g else 0.0 for g in m.groups())
    return 365.25 * y + 30.4375 * mo + 7.0 * w + d + h / 24.0 + mi / 1440.0 + sec / 86400.0


def _in_seconds(units: str) -> bool:
    """Whether CF time units count seconds (``seconds since ...``, ``s since ...``)."""
    import re

    return re.match(r"\s*(s|sec|secs|second|seconds)\s+since\b", units.lower()) is not None


def _check_time_spacing(tall: np.ndarray, meta: dict[str, str], path: Path,
                        time_unit: str) -> None:
    """Refuse a time axis of seconds since an arbitrary origin; warn on other odd spacings.

    Raises:
        DataError: If the rasters are under one hour apart while the time units count seconds
            and no ``time_coverage_resolution`` of the file declares that spacing: rasters
            counted 1, 2, 3 ... written as seconds (issue 25: an OC-CCI copy with 300 monthly
            rasters 1 s apart), which would make a survey of a fraction of a second.
    """
    import warnings

    spacing = float(np.median(np.diff(tall).astype("timedelta64[ns]").astype(float))) / 86400e9
    declared = _iso_duration_days(meta.get("time_resolution", ""))
    units = meta.get("time_units", "")
    agrees = declared is not None and declared / 3.0 <= spacing <= 3.0 * declared
    if spacing < _PLAUSIBLE_SPACING_DAYS[0] and _in_seconds(units) and not agrees:
        raise DataError(
            f"{path}: the time axis counts seconds ({units!r}) and its {tall.size} rasters are "
            f"{spacing * 86400.0:.4g} s apart (span {spacing * 86400.0 * (tall.size - 1):.4g} "
            f"s, {tall[0]} .. {tall[-1]}): raster numbers (months? days?) written as seconds "
            f"since an arbitrary origin, not a time axis; give the rasters' true spacing with "
            f"--time-spacing DAYS (survey), time_spacing_days (field_sim) or time_spacing "
            f"(Python), e.g. 30.44 for monthly rasters"
        )
    if declared is not None:
        bad = not agrees
        expect = (f"the file's time_coverage_resolution {meta['time_resolution']} "
                  f"({declared:.4g} d)")
    else:
        lo, hi = _PLAUSIBLE_SPACING_DAYS
        bad = not (lo <= spacing <= hi)
        expect = f"a plausible raster spacing of {lo * 24:g} h to {hi:g} d"
    if bad:
        span = spacing * (tall.size - 1)
        warnings.warn(
            f"{path}: {tall.size} rasters decoded {spacing:.4g} days apart (span {span:.4g} days, "
            f"{tall[0]} .. {tall[-1]}) from the time units {meta.get('time_units') or '(none)'!r}"
            f", unlike {expect}; if the time axis is wrong, override its spacing with "
            f"time_spacing [{time_unit}s] (survey --time-spacing DAYS, field_sim "
            f"time_spacing_days)",
            RuntimeWarning, stacklevel=3,
        )


def _has_time(ds: Any) -> bool:
    """Whether a dataset says when its rasters are (a time variable or coverage attributes)."""
    return any(n in ds.coords or n in ds.dims for n in _TIME_NAMES) or (
        "time_coverage_start" in ds.attrs and "time_coverage_end" in ds.attrs)


def _mask_fill_sentinels(vals: np.ndarray, variable: str, path: Path,
                         fill_value: float | None) -> None:
    """Set the common fill sentinels and ``fill_value`` to NaN in place; warn with the count.

    Declared fills (``_FillValue``, ``missing_value``) are NaN already (xarray decodes them);
    these are the undeclared ones, which would otherwise be surveyed as data (issue 25).
    """
    def hits(sentinel: float) -> np.ndarray:
        return np.isclose(vals, sentinel, rtol=1e-6, atol=0.0)

    if fill_value is not None:
        if not math.isfinite(fill_value):
            raise ConfigError(f"fill_value must be a finite number, got {fill_value!r}")
        vals[hits(fill_value)] = np.nan
    found = {s: int(hits(s).sum()) for s in FILL_SENTINELS}
    found = {s: n for s, n in found.items() if n}
    if not found:
        return
    for s in found:
        vals[hits(s)] = np.nan
    total = sum(found.values())
    listed = ", ".join(f"{n} x {s:g}" for s, n in found.items())
    warnings.warn(
        f"{path}: {total} cell value(s) of {variable!r} equal a common fill sentinel ({listed}) "
        f"that the file does not declare (_FillValue / missing_value); treated as missing data "
        f"(land where missing at every time). A fill value other than "
        f"{', '.join(f'{s:g}' for s in FILL_SENTINELS)}: name it with --fill-value VALUE "
        f"(survey), fill_value (field_sim) or fill_value= (Python)",
        RuntimeWarning, stacklevel=3)


def _interp_time(frames: np.ndarray, t: np.ndarray, tnew: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``(nt, ny, nx)`` rasters from times ``t`` to ``tnew``."""
    k = np.clip(np.searchsorted(t, tnew) - 1, 0, t.size - 2)
    w = np.clip((tnew - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0)[:, None, None]
    return (1.0 - w) * frames[k] + w * frames[k + 1]


def _unwrap_longitudes(lon: np.ndarray) -> np.ndarray:
    """Longitudes shifted by multiples of 360 so the grid is contiguous across 180 or 0.

    A -180..180 grid that holds 170..180 and -180..-170 becomes 170..190; a 0..360 grid that
    holds 350..360 and 0..10 becomes -10..10. A grid that is contiguous already is returned as
    it is.
    """
    if lon.size < 2 or np.ptp(lon) <= 180.0:
        return lon
    m = np.mod(lon, 360.0)
    srt = np.sort(m)
    gaps = np.diff(np.concatenate([srt, [srt[0] + 360.0]]))
    k = int(np.argmax(gaps))
    if np.ptp(lon) <= 360.0 - gaps[k] + 1e-9:
        return lon  # already contiguous in its own convention
    west = srt[(k + 1) % srt.size]  # first longitude after the largest gap
    return np.where(m >= west, m, m + 360.0) - (360.0 if west > 180.0 else 0.0)


def _wrap_lon_box(b: np.ndarray, lon: np.ndarray, bbox: Any,
                  tol: float) -> tuple[np.ndarray, np.ndarray]:
    """A longitude box in any form, across the dateline or not, against a grid's longitudes.

    The box runs east from ``b[0]`` to ``b[1]``: ``-185..-175``, ``175..185`` and ``175..-175``
    are one box, 10 degrees across the dateline, whether the grid is on -180..180 or 0..360.
    Grid longitudes are shifted by multiples of 360 into ``[b[0], b[0] + 360)``, so the cells
    inside the box are one contiguous run from ``b[0]``.

    Args:
        b: ``(lon0, lon1, lat0, lat1)`` [deg].
        lon: Grid longitudes ``(nx,)`` [deg].
        bbox: The box as given (for messages).
        tol: Tolerance [deg].

    Returns:
        The box with ``lon1`` east of ``lon0`` (``lon0 < lon1 <= lon0 + 360``), and the grid's
        longitudes in the box's convention.

    Raises:
        ConfigError: If the box is empty (``lon0`` and ``lon1`` the same meridian) or wider
            than 360 degrees.
    """
    width = b[1] - b[0]
    if width <= -360.0 or width > 360.0 + tol:
        raise ConfigError(f"bbox {tuple(bbox)!r} spans {abs(width):g} degrees of longitude; "
                          f"expected at most 360")
    if abs(width) <= tol:
        raise ConfigError(f"bbox {tuple(bbox)!r} is empty: lon0 and lon1 are one meridian")
    if width < 0:  # lon1 west of lon0: the box crosses the dateline (170 .. -170)
        width += 360.0
    shifted = b[0] + np.mod(lon - b[0] + tol, 360.0) - tol
    return np.array([b[0], b[0] + width, b[2], b[3]]), shifted


def _find_dim(da: Any, names: tuple[str, ...], standard_name: str, units: tuple[str, ...]) -> str:
    for d in da.dims:
        coord = da.coords.get(d)
        attrs = coord.attrs if coord is not None else {}
        if (d.lower() in names or attrs.get("standard_name") == standard_name
                or str(attrs.get("units", "")).lower() in units):
            return d
    return ""


def _parse_time(text: str) -> np.datetime64:
    return np.datetime64(text.strip().rstrip("Z").replace("z", ""), "ns")


def _read_variable(
    ds: Any, variable: str, path: Path, file_time: np.datetime64 | None,
    bbox: tuple[float, float, float, float] | None,
) -> tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """Extract ``(kind, sx, sy, values (nt, ny, nx), times (nt,), units)`` from one dataset."""
    if variable not in ds.data_vars:
        raise DataError(
            f"variable {variable!r} not found in {path}; available data variables: "
            f"{sorted(str(v) for v in ds.data_vars)}"
        )
    da = ds[variable]
    lat = _find_dim(da, _LAT_NAMES, "latitude", ("degrees_north", "degree_north"))
    lon = _find_dim(da, _LON_NAMES, "longitude", ("degrees_east", "degree_east"))
    if lat and lon:
        kind, ydim, xdim = "geographic", lat, lon
    else:
        ydim = _find_dim(da, _Y_NAMES, "projection_y_coordinate", ())
        xdim = _find_dim(da, _X_NAMES, "projection_x_coordinate", ())
        kind = "projected"
        if not (ydim and xdim):
            raise DataError(
                f"variable {variable!r} in {path} has dimensions {tuple(da.dims)}; expected "
                f"(time, lat, lon), (lat, lon), (time, y, x) or (y, x)"
            )
    tdim = ""
    for d in da.dims:
        if d in (ydim, xdim):
            continue
        coord = da.coords.get(d)
        is_time = d.lower() in _TIME_NAMES or (
            coord is not None and np.issubdtype(coord.dtype, np.datetime64))
        if is_time:
            tdim = d
        elif da.sizes[d] == 1:
            da = da.isel({d: 0})
        else:
            raise DataError(
                f"variable {variable!r} in {path} has an extra dimension {d!r} of size "
                f"{da.sizes[d]} (dimensions {tuple(da.dims)}); expected (time, lat, lon) or "
                f"(time, y, x): select one {d!r} first"
            )
    sy = np.asarray(ds[ydim].values if ydim in ds.coords else np.arange(da.sizes[ydim]), float)
    sx = np.asarray(ds[xdim].values if xdim in ds.coords else np.arange(da.sizes[xdim]), float)
    for name, axis in ((ydim, sy), (xdim, sx)):  # poison coordinates (issue 16)
        bad = ~np.isfinite(axis) | ((np.abs(axis) > 360) if kind == "geographic" else False)
        if np.any(bad):
            raise DataError(f"axis {name!r} in {path} holds {int(np.sum(bad))} non-finite or "
                            f"impossible coordinate(s), the first {float(axis[bad][0])!r}")
    scale = 1.0
    if kind == "projected":
        u = str(ds[xdim].attrs.get("units", "")).lower() if xdim in ds.coords else ""
        if u in _M_UNITS:
            scale = 1e-3
        elif u not in _KM_UNITS:
            raise DataError(
                f"projected axis {xdim!r} in {path} has units {u!r}; expected m or km"
            )
        sx, sy = sx * scale, sy * scale
    xsel = np.arange(sx.size)
    ysel = np.arange(sy.size)
    if bbox is not None:
        b = np.asarray(bbox, dtype=float)
        geo = kind == "geographic"
        if (b.shape != (4,) or not np.all(np.isfinite(b)) or b[2] >= b[3]
                or (not geo and b[0] >= b[1])):
            raise ConfigError(
                f"bbox must be (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, got "
                f"{bbox!r}"
            )
        tol = 1e-6 * max(1.0, float(np.abs(b).max()))
        if geo:
            b, sx = _wrap_lon_box(b, sx, bbox, tol)
        else:
            b = b * scale
        xsel = np.flatnonzero((sx >= b[0] - tol) & (sx <= b[1] + tol))
        ysel = np.flatnonzero((sy >= b[2] - tol) & (sy <= b[3] + tol))
        if xsel.size < 2 or ysel.size < 2:
            raise DataError(
                f"bbox {bbox} selects {ysel.size} x {xsel.size} cells of {variable!r} in {path} "
                f"(data covers x {sx.min():g}..{sx.max():g}, y {sy.min():g}..{sy.max():g}); "
                f"need at least 2 x 2"
            )
    da = da.isel({xdim: xsel, ydim: ysel})
    sx, sy = sx[xsel], sy[ysel]
    if kind == "geographic":
        if not (np.all(np.isfinite(sy)) and sy.min() >= -90.0 and sy.max() <= 90.0):
            raise DataError(
                f"latitudes of {variable!r} in {path} must lie in [-90, 90], got "
                f"{np.nanmin(sy):g}..{np.nanmax(sy):g}: check that {ydim!r} is a latitude in "
                f"degrees"
            )
        sx = _unwrap_longitudes(sx)
    da = da.transpose(*([tdim] if tdim else []), ydim, xdim)
    vals = np.asarray(da.values, dtype=float)
    vals[~np.isfinite(vals)] = np.nan  # inf is missing data, as _FillValue is
    if not tdim:
        vals = vals[None]
    xo, yo = np.argsort(sx), np.argsort(sy)
    sx, sy, vals = sx[xo], sy[yo], vals[:, yo][:, :, xo]
    if tdim:
        tvals = np.asarray(ds[tdim].values)
        if not np.issubdtype(tvals.dtype, np.datetime64):
            try:
                tvals = np.array([np.datetime64(str(v), "ns") for v in tvals])
            except ValueError as exc:
                raise DataError(f"cannot decode the time axis {tdim!r} of {path}") from exc
        tvals = tvals.astype("datetime64[ns]")
    elif file_time is not None:
        tvals = np.array([file_time])
    elif "time" in ds.coords and ds["time"].size == 1:
        tvals = np.asarray(ds["time"].values, dtype="datetime64[ns]").reshape(1)
    elif "time_coverage_start" in ds.attrs and "time_coverage_end" in ds.attrs:
        a = _parse_time(str(ds.attrs["time_coverage_start"]))
        e = _parse_time(str(ds.attrs["time_coverage_end"]))
        tvals = np.array([a + (e - a) // 2])
    else:
        raise DataError(
            f"{path} has no time axis, no scalar time coordinate and no time_coverage_start/"
            f"time_coverage_end attributes; pass times=[...] (one per file), or survey it as "
            f"a static field held constant in time (--static DAYS, static_span=)"
        )
    units = str(da.attrs.get("units", ""))
    return kind, sx, sy, vals, tvals, units


def default_ocean_path() -> Path:
    """Path of ``ostia_monthly.nc`` in the installed ``iris-sample-data`` package.

    Raises:
        DataError: If the package is not installed or lacks the file.
    """
    try:
        import iris_sample_data
    except ImportError as exc:
        raise DataError(
            "the default ocean field needs the PyPI package iris-sample-data: "
            "pip install iris-sample-data"
        ) from exc
    path = Path(iris_sample_data.path) / "ostia_monthly.nc"
    if not path.is_file():
        raise DataError(f"{path} is missing from iris-sample-data; reinstall the package")
    return path


def default_ocean_field(standardise: bool = True) -> OceanField:
    """The default ocean ground truth: OSTIA SST over the eastern equatorial Pacific cold tongue.

    Region 94.17 W - 80.83 W, 5.00 S - 4.44 N (cell centres; about 1482 x 1050 km, Galapagos and
    South American coast as land), period 2007-07-16 to 2008-07-14 (2007-08 La Nina), monthly
    means interpolated linearly to 53 weekly rasters; t in days since 2007-07-16, map in km.
    Pair it with a vehicle at :data:`WAVE_GLIDER_SPEED_KM_PER_DAY` (330 km per week).

    Args:
        standardise: Standardise to mean 0, std 1 (``to_physical`` gives kelvin).

    Returns:
        The field.

    Raises:
        DataError: If ``iris-sample-data`` is not installed.
    """
    field = OceanField.from_netcdf(
        default_ocean_path(), "surface_temperature", bbox=DEFAULT_REGION, time_step=7.0,
        start=_DEFAULT_START, end=_DEFAULT_END, time_unit="day", standardise=standardise,
    )
    field.name = "OSTIA sea surface temperature, eastern equatorial Pacific 2007-08"
    return field

