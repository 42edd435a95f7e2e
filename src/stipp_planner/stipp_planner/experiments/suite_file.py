"""Suite files: Table-1-style comparisons on a user's own NetCDF raster, described in YAML.

Booth & Carpin, Sec. IV: each setting (a fixed prior) runs the informed planners for some
episodes and the coverage baseline with their median budget. A suite file names the raster and,
optionally, anything the derived defaults of
:func:`~stipp_planner.simulation.raster_survey.derive_config` should not decide::

    name: oahu-chlorophyll              # the results go to results/<name>
    netcdf:
      path: data/oc-cci-chlor_a-oahu-monthly.nc   # relative to this file (one at the root)
      variable: chlor_a
      bbox: null                        # [lon0, lon1, lat0, lat1]; also start, end,
                                        # time_spacing, resample, static (days)
    scenario: oahu                      # label in the tables (default: the file's stem)
    episodes: 5
    planners: [IIG-ST, IIG, IIG-ST-adaptive]
    coverage: lemniscate                # circle | lemniscate | lawnmower
    seed: 2024
    settings: [[7.0, 1650.0], [20.0, 100.0]]   # [l_s km, l_t days]; default: the fitted pair
    config:                             # planner settings; t_max, sampling_interval and
      max_iterations: 40                # max_speed are derived unless given here
    fit_iterations: 200
    fit_dense_points: 500

Map units are km and time units days, as in the ocean scenario.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.suites import INFORMED, Scenario, Setting, Suite
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import COVERAGE_PATTERNS

__all__ = ["load_suite_file"]

_KEYS = {"name", "netcdf", "scenario", "episodes", "planners", "coverage", "seed", "settings",
         "config", "fit_iterations", "fit_dense_points"}
#: Tree iterations, wall cap [s] and adaptive refit steps of a user suite (as the ocean half).
_BASE = {"max_iterations": 40, "max_wall_time": 1.0, "adaptive_iterations": 10}


def _sig(value: float) -> float:
    """Three significant figures, so derived setting keys read well (``ls6.68-lt1.66e+03``)."""
    return float(f"{value:.3g}")


def load_suite_file(path: str | Path) -> Suite:
    """Read a suite file (see the module docstring) into a :class:`Suite`.

    The raster is loaded and the missing settings derived (a quick length-scale fit when
    ``settings`` is absent) at load time, deterministically (seeded by ``seed``).

    Args:
        path: The YAML file.

    Returns:
        The suite, with one scenario on the raster.

    Raises:
        ConfigError: If the file is unreadable, not a mapping, has unknown keys or bad values.
        DataError: If the raster cannot be read.
    """
    import yaml

    from stipp_field_sim.worlds import RasterSource, WorldSpec, make_world
    from stipp_planner.simulation.raster_survey import derive_config

    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read suite file {p}: {exc}") from exc
    if not isinstance(doc, dict):
        raise ConfigError(f"suite file {p} must be a mapping, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _KEYS)
    if unknown:
        raise ConfigError(f"suite file {p}: unknown keys {unknown}; known: {sorted(_KEYS)}")
    if not isinstance(doc.get("netcdf"), dict):
        raise ConfigError(f"suite file {p}: 'netcdf' must be a mapping with path and variable")
    source = RasterSource.from_mapping(doc["netcdf"], base_dir=p.parent)
    coverage = str(doc.get("coverage", "lemniscate"))
    if coverage not in COVERAGE_PATTERNS:
        raise ConfigError(f"suite file {p}: coverage must be one of {list(COVERAGE_PATTERNS)}, "
                          f"got {coverage!r}")
    seed = int(doc.get("seed", 2024))
    overrides = dict(doc.get("config") or {})
    derived = {k: overrides.pop(k, None) for k in ("t_max", "sampling_interval", "max_speed")}
    base = PlannerConfig(**_BASE).replace(**overrides)
    field_ = make_world(WorldSpec("netcdf", raster=source))
    settings_doc = doc.get("settings")
    cfg, _ = derive_config(
        field_, base, t_max=derived["t_max"], sampling_interval=derived["sampling_interval"],
        speed=derived["max_speed"], seed=seed,
        lengthscales=None if settings_doc is None else (1.0, 1.0))
    if settings_doc is None:
        settings = (Setting(_sig(cfg.spatial_lengthscale), _sig(cfg.temporal_lengthscale)),)
    else:
        try:
            settings = tuple(Setting(float(a), float(b)) for a, b in settings_doc)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"suite file {p}: settings must be a list of [l_s, l_t] pairs, "
                              f"got {settings_doc!r}") from exc
    scenario = Scenario(
        name=str(doc.get("scenario", Path(source.path).stem)), config=cfg, coverage=coverage,
        settings=settings, length_unit="km", time_unit="days", source=source)
    return Suite(
        name=str(doc.get("name", p.stem)), scenarios=(scenario,),
        planners=tuple(doc.get("planners", INFORMED)), episodes=int(doc.get("episodes", 5)),
        seed=seed, fit_iterations=int(doc.get("fit_iterations", 200)),
        fit_dense_points=int(doc.get("fit_dense_points", 500)))


def suite_from_argument(arg: str, protocol: str | None = None) -> Any:
    """A suite name (:data:`~stipp_planner.experiments.suites.SUITE_NAMES`) or a YAML path.

    Args:
        arg: Suite name or YAML path.
        protocol: Protocol of a named suite (``None``: its default); a suite file states its
            own configuration and takes none.

    Raises:
        ConfigError: If the suite is unknown, or a protocol is given with a suite file.
    """
    from stipp_planner.experiments.suites import SUITE_NAMES, get_suite

    if arg in SUITE_NAMES:
        return get_suite(arg, protocol)
    if arg.endswith((".yaml", ".yml")) or Path(arg).is_file():
        if protocol is not None:
            raise ConfigError(f"--protocol applies to the named suites, not to a suite file "
                              f"({arg}); put the settings in the file")
        return load_suite_file(arg)
    raise ConfigError(f"unknown suite {arg!r}; expected one of {list(SUITE_NAMES)} or a suite "
                      f"file (YAML)")
