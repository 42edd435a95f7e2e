r"""The one world factory: every simulated world and every raster is built here.

Booth & Carpin, Sec. "Experimental setting" (the two-parcel advection-diffusion field) and
Sec. IV-C ("Ocean particulate mapping scenario": weekly ocean rasters), plus a user's own CF
NetCDF raster. A :class:`WorldSpec` names the scenario and its settings; :func:`make_world`
builds its ground truth (a :class:`~stipp_field_sim.field.ScalarField`); :func:`place_start`
places a vehicle in it. ``field_sim`` (:meth:`WorldSpec.from_parameters`), the headless
surveys, the experiments and the planner's land masks (``land_mask: ocean`` /
``netcdf:PATH#VARIABLE[@bbox]``, :func:`land_mask_spec`) all go through these, so a world is
made one way whoever asks for it.

Scenario names (:data:`SCENARIOS`): ``advection_diffusion``, ``ocean``, ``netcdf``. The old
spelling ``advection`` of the experiments is an accepted alias (:data:`SCENARIO_ALIASES`), so
suite files and their results keep their names.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stipp_contract.errors import ConfigError, InvalidInputError, OutOfDomainError
from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig
from stipp_field_sim.field import ScalarField

__all__ = [
    "SCENARIOS",
    "SCENARIO_ALIASES",
    "RasterSource",
    "WorldSpec",
    "land_mask_source",
    "land_mask_spec",
    "make_world",
    "place_fleet_starts",
    "place_start",
    "scenario_name",
]

#: The scenarios :func:`make_world` builds.
SCENARIOS: tuple[str, ...] = ("advection_diffusion", "ocean", "netcdf")
#: Other accepted spellings -> scenario.
SCENARIO_ALIASES: dict[str, str] = {"advection": "advection_diffusion"}

_EPS = 1e-9


def scenario_name(name: str) -> str:
    """The scenario ``name`` spells (an alias resolved).

    Raises:
        ConfigError: If ``name`` is no scenario and no alias.
    """
    name = SCENARIO_ALIASES.get(name, name)
    if name not in SCENARIOS:
        raise ConfigError(f"unknown scenario {name!r}; expected one of {list(SCENARIOS)} "
                          f"(or an alias: {sorted(SCENARIO_ALIASES)})")
    return name


@dataclass(frozen=True)
class RasterSource:
    """Where a raster comes from and how to read its time axis (all hashable).

    Attributes:
        path: The NetCDF file.
        variable: Data variable.
        bbox: ``(lon0, lon1, lat0, lat1)`` [deg] (or projected axis units), None for all.
        start: First time kept / t = 0 (ISO date), None for the first raster.
        end: Last time kept (ISO date), None for the last raster.
        time_spacing: Override of the rasters' spacing [days] (a wrong time axis).
        resample: Resample the rasters onto this step [days].
        static: Hold a single raster constant over this span [days] (also a file with no
            time axis).
        fill_value: One more fill sentinel of the variable (undeclared in the file) [physical
            units]; the common ones (-999, -9999, -32768, 9.96921e36) are missing data anyway.
    """

    path: str
    variable: str
    bbox: tuple[float, float, float, float] | None = None
    start: str | None = None
    end: str | None = None
    time_spacing: float | None = None
    resample: float | None = None
    static: float | None = None
    fill_value: float | None = None

    @classmethod
    def from_mapping(cls, m: dict[str, Any], base_dir: Path | None = None) -> RasterSource:
        """From a suite file's ``netcdf`` mapping (relative paths against ``base_dir``).

        Raises:
            ConfigError: On unknown keys, a missing path or variable, or a bad bbox.
        """
        known = {"path", "variable", "bbox", "start", "end", "time_spacing", "resample",
                 "static", "fill_value"}
        unknown = sorted(set(m) - known)
        if unknown:
            raise ConfigError(f"netcdf: unknown keys {unknown}; known: {sorted(known)}")
        if not m.get("path") or not m.get("variable"):
            raise ConfigError("netcdf: 'path' and 'variable' are required")
        path = Path(str(m["path"]))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        bbox = m.get("bbox")
        if bbox is not None:
            if not isinstance(bbox, (list, tuple)) or len(bbox) != 4:
                raise ConfigError(f"netcdf: bbox must be [lon0, lon1, lat0, lat1], got {bbox!r}")
            bbox = tuple(float(v) for v in bbox)
        opt = {k: (None if m.get(k) is None else float(m[k]))
               for k in ("time_spacing", "resample", "static", "fill_value")}
        return cls(str(path), str(m["variable"]), bbox,  # type: ignore[arg-type]
                   None if m.get("start") is None else str(m["start"]),
                   None if m.get("end") is None else str(m["end"]), **opt)


@dataclass(frozen=True)
class WorldSpec:
    """What world to build (hashable, so callers can cache worlds by it).

    Attributes:
        scenario: One of :data:`SCENARIOS` or an alias.
        advection: Settings of ``advection_diffusion``; ``None``: the paper's defaults.
        raster: The raster of ``netcdf``.
        t_max: Mission length the world must cover [time units]; ``None``: not checked.
        use_cache: ``advection_diffusion``: read and write the simulator's disk cache.
    """

    scenario: str = "advection_diffusion"
    advection: AdvectionDiffusionConfig | None = None
    raster: RasterSource | None = None
    t_max: float | None = None
    use_cache: bool = True

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> WorldSpec:
        """The world of a ``field_sim`` node's parameter values.

        Args:
            values: Parameter name -> value (``scenario``, ``t_max``, the ``ad_*`` settings,
                ``field_seed``, ``use_cache`` and the ``netcdf`` settings).

        Raises:
            ConfigError: If ``scenario`` is unknown, or is ``netcdf`` with an empty ``netcdf``
                or ``variable`` or a ``bbox`` that is not 4 NaNs or 4 numbers.
        """
        scenario = scenario_name(values["scenario"])
        advection = raster = None
        if scenario == "advection_diffusion":
            advection = AdvectionDiffusionConfig(
                domain_size=values["ad_domain_size"], resolution=values["ad_resolution"],
                output_resolution=values["ad_output_resolution"], substeps=values["ad_substeps"],
                dt=values["ad_dt"], t_end=values["t_max"], seed=values["field_seed"],
            )
        elif scenario == "netcdf":
            raster = _raster_of_parameters(values)
        return cls(scenario, advection, raster, float(values["t_max"]),
                   bool(values.get("use_cache", True)))


def _raster_of_parameters(values: Mapping[str, Any]) -> RasterSource:
    if not values["netcdf"] or not values["variable"]:
        raise ConfigError("scenario netcdf needs the parameters netcdf (a file) and variable")
    bbox = [float(v) for v in values["bbox"]]
    if len(bbox) != 4 or (any(math.isnan(v) for v in bbox) and not all(
            math.isnan(v) for v in bbox)):
        raise ConfigError(f"bbox must be [lon0, lon1, lat0, lat1] or four NaNs (the whole "
                          f"raster), got {bbox}")

    def opt(name: str) -> float | None:
        return values[name] if values[name] > 0 else None

    fill = float(values.get("fill_value", math.nan))
    return RasterSource(
        values["netcdf"], values["variable"],
        None if math.isnan(bbox[0]) else tuple(bbox),  # type: ignore[arg-type]
        values["start_date"] or None, values["end_date"] or None,
        opt("time_spacing_days"), opt("resample_days"), opt("static_days"),
        None if math.isnan(fill) else fill)


def make_world(spec: WorldSpec) -> ScalarField:
    """Build the ground truth ``spec`` names.

    Args:
        spec: The world.

    Returns:
        ``advection_diffusion``: the simulated field over ``[0, t_end]`` (from the disk cache
        when ``use_cache``); ``ocean``: the default ocean rasters (km, days); ``netcdf``: the
        user's raster (km, days, standardised).

    Raises:
        ConfigError: If the scenario is unknown, ``netcdf`` has no raster, or ``t_max`` is
            beyond the data.
        DataError: If a raster cannot be read as asked.
        StippError: If the field cannot be built (e.g. missing ocean data).
    """
    scenario = scenario_name(spec.scenario)
    if scenario == "advection_diffusion":
        from stipp_field_sim.advection_diffusion import simulate

        return simulate(spec.advection or AdvectionDiffusionConfig(),
                        cache_dir="default" if spec.use_cache else None)
    if scenario == "ocean":
        from stipp_field_sim.ocean import default_ocean_field

        field = default_ocean_field()
        if spec.t_max is not None and spec.t_max > field.t_range[1] + _EPS:
            raise ConfigError(f"t_max {spec.t_max:g} is beyond the ocean data, which ends at "
                              f"t = {field.t_range[1]:g}")
        return field
    if spec.raster is None:
        raise ConfigError("scenario netcdf needs a raster (the file and its variable)")
    from stipp_field_sim.ocean import OceanField

    r = spec.raster
    field = OceanField.from_netcdf(
        r.path, r.variable, bbox=r.bbox, time_step=r.resample, start=r.start, end=r.end,
        time_spacing=r.time_spacing, static_span=r.static, fill_value=r.fill_value)
    if spec.t_max is not None and spec.t_max > field.t_range[1] + _EPS:
        raise ConfigError(
            f"t_max {spec.t_max:g} days is beyond the data of {r.path}, which end at "
            f"t = {field.t_range[1]:g} days ({field.source.get('end')})")
    return field


def land_mask_spec(source: RasterSource) -> str:
    """The ``land_mask`` node parameter of ``source``: ``netcdf:PATH#VARIABLE[@bbox][!FILL]``.

    ``!FILL`` carries the raster's extra fill sentinel (``--fill-value``), so the planners'
    land is the simulator's.
    """
    spec = f"netcdf:{Path(source.path).resolve()}#{source.variable}"
    if source.bbox is not None:
        spec += "@" + ",".join(f"{v:.12g}" for v in source.bbox)
    if source.fill_value is not None:
        spec += f"!{source.fill_value:.17g}"
    return spec


def land_mask_source(spec: str) -> RasterSource:
    """Parse :func:`land_mask_spec`'s ``netcdf:PATH#VARIABLE[@LON0,LON1,LAT0,LAT1][!FILL]``.

    Only the file, the variable, the bbox and the fill sentinel matter for the land (cells
    NaN at every time).

    Raises:
        InvalidInputError: If the spec is malformed.
    """
    body = spec[len("netcdf:"):] if spec.startswith("netcdf:") else ""
    path, sep, rest = body.rpartition("#")
    rest, bang, fill_text = rest.partition("!")
    var, _, box = rest.partition("@")
    try:
        bbox = tuple(float(v) for v in box.split(",")) if box else None
    except ValueError:
        bbox = ()
    try:
        fill = float(fill_text) if bang else None
    except ValueError:
        fill = math.nan
    if (not (sep and path and var) or (bbox is not None and len(bbox) != 4)
            or (fill is not None and not math.isfinite(fill))):
        raise InvalidInputError(
            f"land_mask {spec!r} must read netcdf:PATH#VARIABLE, "
            f"netcdf:PATH#VARIABLE@LON0,LON1,LAT0,LAT1 and optionally !FILL at the end")
    return RasterSource(path, var, bbox, fill_value=fill)  # type: ignore[arg-type]


def place_start(
    field: ScalarField,
    start: tuple[float, float] | None = None,
    *,
    is_valid: Callable[[float, float], bool] | None = None,
    clearance: float = 0.0,
    default_clearance: float | None = None,
    unit: str = "",
    hint: str = "start_x:={x:.2f} start_y:={y:.2f}",
) -> tuple[tuple[float, float], str]:
    """Where a vehicle starts, and how that was chosen.

    No start (or both coordinates NaN): the domain centre if it is water by ``is_valid``
    (the field's own ``is_valid`` if ``None``), else the water nearest the centre that is
    ``default_clearance`` clear of land. A given start (a NaN coordinate is the centre's) must
    be inside the domain, on water and ``clearance`` clear of land.

    Args:
        field: The world.
        start: Given start ``(x, y)`` [map units], or ``None``.
        is_valid: The planners' water predicate for the default start (e.g. their buffered
            water), or ``None`` for the field's.
        clearance: Distance a given start must keep from land [map units].
        default_clearance: Clearance of a default start moved off land, and of the valid
            start an error suggests [map units]; ``None``: twice ``is_valid.buffer`` (half a
            step for the planners' quarter-step buffer).
        unit: Unit written after coordinates in messages (e.g. ``" km"``).
        hint: How to ask for the nearest valid start, formatted with ``x`` and ``y``.

    Returns:
        ``((x, y), description)``.

    Raises:
        OutOfDomainError: If the given start is outside the domain, on land or closer than
            ``clearance`` to it; the message names the nearest valid start: ``clearance`` and
            ``default_clearance`` clear of land and accepted by ``is_valid``, so a survey
            from it can plan (issue 25: one on the coast was inside the planners' buffer).
    """
    from stipp_field_sim.field import nearest_valid_point

    b = field.bounds
    cx, cy = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
    buffered = (2.0 * float(getattr(is_valid, "buffer", 0.0)) if default_clearance is None
                else float(default_clearance))
    if start is not None and math.isnan(start[0]) and math.isnan(start[1]):
        start = None
    if start is None:
        water = is_valid if is_valid is not None else field.is_valid
        if bool(water(cx, cy)):
            return (cx, cy), f"({cx:.2f}, {cy:.2f}){unit} (derived: the domain centre)"
        clear = buffered
        x, y = nearest_valid_point(field, cx, cy, clearance=clear)
        return (x, y), (f"({x:.2f}, {y:.2f}){unit} (derived: the water nearest the centre "
                        f"({cx:.2f}, {cy:.2f}) that is {clear:.3g}{unit}, half a step, clear "
                        f"of land)")
    x = cx if math.isnan(start[0]) else float(start[0])
    y = cy if math.isnan(start[1]) else float(start[1])
    inside = b[0] <= x <= b[1] and b[2] <= y <= b[3]
    ok = inside and bool(field.is_valid(x, y))
    if ok and clearance > 0:
        nx, ny = nearest_valid_point(field, x, y, clearance=clearance)
        ok = math.hypot(nx - x, ny - y) <= 0.5 * field.cell_size
    if not ok:
        nx, ny = _suggested_start(field, x, y, max(clearance, buffered, 0.0), is_valid)
        what = ("outside the domain " + str(tuple(round(v, 2) for v in b)) if not inside
                else "on land" if not field.is_valid(x, y)
                else f"closer than the clearance {clearance:g}{unit} to land")
        raise OutOfDomainError(
            f"start ({x:g}, {y:g}){unit} is {what}; the nearest valid start is "
            f"({nx:.2f}, {ny:.2f}){unit} ({hint.format(x=nx, y=ny)})")
    return (x, y), f"({x:.2f}, {y:.2f}){unit} (given)"


def _suggested_start(field: ScalarField, x: float, y: float, clearance: float,
                     is_valid: Callable[[float, float], bool] | None) -> tuple[float, float]:
    """The water nearest ``(x, y)`` that is ``clearance`` clear of land and ``is_valid``.

    The clearance grows by half until ``is_valid`` (the planners' buffered water) accepts the
    point, so the start an error names is one the planners can plan from.
    """
    from stipp_field_sim.field import nearest_valid_point

    clear = clearance
    for _ in range(8):
        nx, ny = nearest_valid_point(field, x, y, clearance=clear)
        if is_valid is None or bool(is_valid(nx, ny)):
            return nx, ny
        clear = 1.5 * clear if clear > 0 else 0.5 * field.cell_size
    return nx, ny


def place_fleet_starts(
    field: ScalarField,
    n: int,
    *,
    is_valid: Callable[[float, float], bool] | None = None,
    default_clearance: float | None = None,
) -> list[tuple[float, float]]:
    """Where the ``n`` vehicles of a fleet start: on a circle round the centre, off land.

    Vehicle ``i`` starts at :func:`~stipp_field_sim.fleet_starts.circle_starts`' point ``i``
    if ``is_valid`` (the field's own ``is_valid`` if ``None``) accepts it, else at the water
    nearest it that is ``default_clearance`` clear of land and accepted by ``is_valid`` (as
    :func:`place_start` moves a start). Used by ``field_sim robots:=N`` and ``survey --robots N``
    alike, so a raster with land is surveyed from the same starts by both.

    Args:
        field: The world.
        n: Number of vehicles (``>= 1``).
        is_valid: The planners' water predicate, or ``None``.
        default_clearance: Clearance of a start moved off land [map units]; ``None``: twice
            ``is_valid.buffer``.

    Returns:
        ``n`` starts ``(x, y)`` [map units].

    Raises:
        InvalidInputError: If ``n < 1``.
        OutOfDomainError: If the domain has no water clear enough.
    """
    from stipp_field_sim.fleet_starts import circle_starts

    water = is_valid if is_valid is not None else field.is_valid
    clear = (2.0 * float(getattr(is_valid, "buffer", 0.0)) if default_clearance is None
             else float(default_clearance))
    out = []
    for x, y in circle_starts(field.bounds, n):
        x, y = float(x), float(y)
        if not bool(water(x, y)):
            x, y = _suggested_start(field, x, y, clear, is_valid)
        out.append((x, y))
    return out
