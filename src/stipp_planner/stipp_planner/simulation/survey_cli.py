"""``survey``: a headless receding-horizon survey of the advection-diffusion field or a raster.

Booth & Carpin, Sec. "Experimental setting": one planner (``IIG-ST``, ``IIG``,
``IIG-ST-adaptive`` or a coverage pattern) surveys the two-parcel advection-diffusion field
for ``t_max`` = 100 time units, replanning every 10; the final map is the GP posterior of all
samples under the spatiotemporal kernel (the same kernel for every planner, as in the paper),
and its RMSE against the truth at ``t_max`` is reported with the number of observations and
the path length (paper: 21 observations, about 1,236 map units for the informed planners).

With ``--netcdf FILE --variable NAME`` it surveys the user's own CF NetCDF raster instead
(:mod:`stipp_planner.simulation.raster_survey`): map in km, time in days, every setting not given
derived from the raster and printed with where it came from, land (cells NaN at every time)
kept clear by the tree planners and routed around by the coverage patterns.

With ``--robots N`` a fleet of N vehicles surveys the field on one map
(:mod:`~stipp_planner.simulation.fleet`, :mod:`~stipp_planner.simulation.fleet_survey`): the JSON
has the same metrics for the fleet's pooled samples plus a ``robots`` list with each vehicle's
``n_samples`` and ``path_length``. With ``--netcdf`` too, the fleet surveys the raster with the
settings derived for one vehicle, its starts moved off land.

A survey that ends before ``t_max`` (no plan found, the distance budget) says why on stderr,
in the log and in ``--json`` (``stop``, ``stop_detail``); the command exits 3 when no plan was
found (a ``t_max`` beyond the data is refused up front, exit 2).

Usage::

    survey --planner IIG-ST --seed 0 [--config planner.yaml] [--backend love] [--json out.json]
    survey --robots N [--coordination sequential|independent] [--min-separation D] [--json OUT]
    survey --netcdf FILE --variable NAME [--bbox LON0 LON1 LAT0 LAT1] [--start DATE]
           [--t-max DAYS] [--sampling-interval DAYS] [--speed KM_PER_DAY]
           [--lengthscales LS_KM LT_DAYS | --fit] [--start-xy X Y] [--time-spacing DAYS]
           [--resample DAYS] [--static DAYS] [--fill-value V] [--clearance KM] [--planner P]
           [--robots N] [--json OUT] [--write-params YAML]
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import ConfigError, StippError
from stipp_planner.planning.config import PlannerConfig, load_planner_config
from stipp_planner.planning.planners import (
    INFORMED_PLANNERS,
    PLANNER_NAMES,
    CoveragePlanner,
    make_planner,
)
from stipp_planner.planning.receding_horizon import SurveyResult, describe_stop
from stipp_planner.planning.safe_water import water_predicate
from stipp_planner.simulation.simulated_survey import (
    START_WORDING,
    run_survey,
    simulator_missing,
)
from stipp_planner.simulation.survey_summary import final_map_metrics, summary

__all__ = ["main", "run"]

_LOG = logging.getLogger("stipp.survey")


def run(
    planner_name: str,
    config: PlannerConfig,
    seed: int,
    *,
    field_: Any | None = None,
    is_valid: Any = "auto",
) -> tuple[SurveyResult, dict[str, float]]:
    """Simulate the field (cached), survey it with one planner, compute the final metrics.

    Args:
        planner_name: One of :data:`~stipp_planner.planning.planners.PLANNER_NAMES`.
        config: Planner configuration.
        seed: Seed of the planner's and the sensor's generators.
        field_: Ground truth; the paper's advection-diffusion field if ``None``.
        is_valid: Water predicate of the planners; ``"auto"``: a quarter step clear of the
            field's land (:func:`~stipp_planner.planning.safe_water.water_predicate`),
            none without land.

    Returns:
        The survey result and the final-map metrics.

    Raises:
        OutOfDomainError: If ``config.start`` is on land (the message names the nearest valid
            start).
    """
    from stipp_field_sim.worlds import WorldSpec, make_world, place_start

    if field_ is None:
        field_ = make_world(WorldSpec())
    # The node graph's seeding (field_sim's sensor, the planner's per-replanning generator),
    # so `survey --seed S` repeats a lockstep graph survey with seed S.
    sensor_rng = np.random.default_rng(seed)

    bounds = tuple(float(b) for b in field_.bounds)
    if is_valid == "auto":
        is_valid = water_predicate(field_, config.step_length)
    planner = make_planner(planner_name, config, np.random.default_rng(seed),  # type: ignore[arg-type]
                           bounds=bounds, seed=seed, is_valid=is_valid)
    if isinstance(planner, CoveragePlanner):
        start = planner.start
    else:
        start, _ = place_start(field_, config.start, is_valid=is_valid, **START_WORDING)
    result = run_survey(planner, field_, config, start=start, rng=sensor_rng)
    result.routed = bool(getattr(planner, "routed", False))
    return result, final_map_metrics(result, field_, config)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="survey",
        description="Headless receding-horizon survey of the advection-diffusion field "
        "(Booth & Carpin, Experimental setting) or, with --netcdf, of your own CF NetCDF "
        "raster (km, days; every setting not given is derived from the raster and printed).",
    )
    p.add_argument("--planner", default="IIG-ST", choices=PLANNER_NAMES,
                   help="planner to drive the vehicle (default: IIG-ST)")
    p.add_argument("--seed", type=int, default=0, help="seed of planner and sensor noise")
    p.add_argument("--config", type=Path, default=None,
                   help="planner YAML (default: the packaged planner_defaults.yaml)")
    p.add_argument("--backend", choices=("exact", "love"), default=None,
                   help="information backend (overrides the config)")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="tree iteration cap per plan (overrides the config)")
    p.add_argument("--json", type=Path, default=None, help="write the full summary here")
    p.add_argument("--sensing", choices=("nodes", "along_legs"), default=None,
                   help="along_legs: the vehicle reads every --sample-interval on its legs and "
                   "the planner counts every reading (default: the config's, nodes)")
    p.add_argument("--sample-interval", type=float, default=None, metavar="T",
                   help="with --sensing along_legs: time between readings (default 1)")
    p.add_argument("--quiet", action="store_true", help="print only the final summary line")
    f = p.add_argument_group("a fleet (--robots)")
    f.add_argument("--robots", type=int, default=None, metavar="N",
                   help="survey with N vehicles on one map (the advection field or, with "
                   "--netcdf, your raster)")
    f.add_argument("--coordination", choices=("sequential", "independent"),
                   default="sequential",
                   help="sequential: each planner conditions on the others' plans (default); "
                   "independent: no plans exchanged (the baseline)")
    f.add_argument("--min-separation", type=float, default=None, metavar="D",
                   help="distance the coordinated planners keep from the others' planned "
                   "positions at the same time [map units], default 5%% of the shorter side")
    r = p.add_argument_group("your own raster (--netcdf)")
    r.add_argument("--netcdf", type=Path, default=None, metavar="PATH",
                   help="CF NetCDF file with a time axis (or one raster with --static)")
    r.add_argument("--variable", default=None, metavar="NAME", help="data variable to survey")
    r.add_argument("--bbox", type=float, nargs=4, default=None,
                   metavar=("LON0", "LON1", "LAT0", "LAT1"),
                   help="crop to this box [deg] (-180..180 or 0..360), default: all")
    r.add_argument("--start", default=None, metavar="DATE",
                   help="survey time 0 (ISO date; between rasters is fine), default: first")
    r.add_argument("--end", default=None, metavar="DATE", help="last time kept (ISO date)")
    r.add_argument("--t-max", type=float, default=None, metavar="DAYS",
                   help="mission length, default: the data's span, at most 24 raster steps")
    r.add_argument("--sampling-interval", type=float, default=None, metavar="DAYS",
                   help="time between samples, default: t_max / 24")
    r.add_argument("--speed", type=float, default=None, metavar="KM_PER_DAY",
                   help="vehicle speed, default: a quarter of the shorter side per interval")
    ls = r.add_mutually_exclusive_group()
    ls.add_argument("--lengthscales", type=float, nargs=2, default=None,
                    metavar=("LS_KM", "LT_DAYS"), help="GP length scales (default: --fit)")
    ls.add_argument("--fit", action="store_true",
                    help="fit the length scales to the raster (the default)")
    r.add_argument("--start-xy", type=float, nargs=2, default=None, metavar=("X", "Y"),
                   help="start [km in the map frame], default: the water nearest the centre")
    r.add_argument("--clearance", type=float, default=0.0, metavar="KM",
                   help="a --start-xy closer than this to land is an error naming the nearest "
                        "valid start (default 0: only a start on land is)")
    r.add_argument("--time-spacing", type=float, default=None, metavar="DAYS",
                   help="override the spacing of the file's rasters (a wrong time axis)")
    r.add_argument("--resample", type=float, default=None, metavar="DAYS",
                   help="resample the rasters in time onto this step")
    r.add_argument("--static", type=float, default=None, metavar="DAYS",
                   help="a single raster, or a file with no time axis: hold it constant over "
                   "this span")
    r.add_argument("--fill-value", type=float, default=None, metavar="V",
                   help="one more fill sentinel of the variable, missing data (the file's "
                   "_FillValue / missing_value and -999, -9999, -32768, 9.96921e36 are anyway)")
    r.add_argument("--write-params", type=Path, default=None, metavar="YAML",
                   help="write a ROS 2 params file that runs the node graph on these settings")
    return p


def _raster_setup(args: argparse.Namespace, config: PlannerConfig) -> tuple[Any, Any, Any]:
    """Load the raster and derive the settings; print them. Returns (field, config, source)."""
    from stipp_field_sim.worlds import RasterSource, WorldSpec, make_world, place_start
    from stipp_planner.simulation.raster_survey import derive_config

    if args.variable is None:
        raise ConfigError("--netcdf needs --variable NAME (the data variable to survey)")
    source = RasterSource(
        str(args.netcdf), args.variable, None if args.bbox is None else tuple(args.bbox),
        args.start, args.end, args.time_spacing, args.resample, args.static, args.fill_value)
    tic = time.perf_counter()
    field_ = make_world(WorldSpec("netcdf", raster=source))
    load_s = time.perf_counter() - tic
    tic = time.perf_counter()
    config, how = derive_config(
        field_, config, t_max=args.t_max, sampling_interval=args.sampling_interval,
        speed=args.speed, lengthscales=None if args.lengthscales is None
        else tuple(args.lengthscales), seed=args.seed)
    derive_s = time.perf_counter() - tic
    if args.config is None:
        # Only the iteration cap binds (as in the lockstep graph): the survey of a user's raster
        # does not depend on the machine's load.
        config = config.replace(max_wall_time=max(config.max_wall_time, 30.0))
    is_valid = water_predicate(field_, config.step_length)
    start, how["start"] = place_start(
        field_, None if args.start_xy is None else tuple(args.start_xy), is_valid=is_valid,
        clearance=args.clearance, **START_WORDING)
    if args.planner not in INFORMED_PLANNERS:
        how["start"] = "the coverage pattern's first point (its own start)"
    config = config.replace(start=start)
    print(f"survey of {args.netcdf} :: {args.variable} [{field_.physical_units}] "
          f"(loaded in {load_s:.2f} s, settings derived in {derive_s:.2f} s)")
    for key, text in how.items():
        print(f"  {key:18s} {text}")
    print(f"  {'planner':18s} {args.planner}, seed {args.seed}, grid "
          f"{config.grid_nx}x{config.grid_ny}x{config.grid_nt}, max_iterations "
          f"{config.max_iterations}, max_wall_time {config.max_wall_time:g} s")
    return field_, config, source


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``survey`` console script.

    Returns:
        0 on success (also when the distance budget ended it: the reason is printed), 2 on an
        invalid configuration or input, 3 when no plan was found before ``t_max``: the survey
        did not run as asked.
    """
    args = _parser().parse_args(argv)
    missing = simulator_missing("survey")
    if missing:
        print(f"survey: error: {missing}", file=sys.stderr)
        return 2
    raster_options = [k for k in (
        "variable", "bbox", "start", "end", "t_max", "sampling_interval", "speed",
        "lengthscales", "start_xy", "time_spacing", "resample", "static", "fill_value",
        "write_params")
        if getattr(args, k) is not None] + (["clearance"] if args.clearance else [])
    if args.netcdf is None and raster_options:
        print(f"survey: error: the raster options need --netcdf PATH (got "
              f"{', '.join('--' + k.replace('_', '-') for k in raster_options)})",
              file=sys.stderr)
        return 2
    if args.robots is not None:
        if args.netcdf is not None and args.write_params is not None:
            print("survey: error: --write-params writes one vehicle's node graph; drop it or "
                  "--robots", file=sys.stderr)
            return 2
        return _main_fleet(args)
    field_ = None
    wall = time.perf_counter()
    try:
        config = _planner_config(args)
        if args.netcdf is not None:
            field_, config, source = _raster_setup(args, config)
        tic = time.perf_counter()
        result, metrics = run(args.planner, config, args.seed, field_=field_)
        survey_s = time.perf_counter() - tic
        if field_ is not None:
            from stipp_planner.simulation.raster_survey import map_metrics, node_params

            metrics = {**metrics, **map_metrics(result, field_, config)}
            if args.write_params is not None:
                # The start the survey took (a coverage pattern's own first point).
                start = (float(result.samples_X[0, 0]), float(result.samples_X[0, 1]))
                args.write_params.parent.mkdir(parents=True, exist_ok=True)
                args.write_params.write_text(node_params(source, field_, config, start,
                                                         args.seed, args.planner),
                                             encoding="utf-8")
                print(f"  {'node params':18s} {args.write_params}")
    except StippError as exc:
        print(f"survey: error: {exc}", file=sys.stderr)
        return 2
    info = summary(result, metrics)
    info["survey_wall_s"] = survey_s
    info["wall_s"] = time.perf_counter() - wall
    if field_ is not None:
        info["settings"] = config.to_mapping()
        info["field"] = {k: str(v) for k, v in field_.source.items()}
        info["routed_around_land"] = result.routed
    if not args.quiet:
        print(f"{'t':>6} {'obs':>4} {'wall[s]':>8} {'nodes':>6} {'stop':>18} "
              f"{'gain':>8} {'pred.var':>8}")
        for r in info["replans"]:
            gain = r["gain_nats"]
            var = r["predicted_variance"]
            print(f"{r['t']:6.1f} {r['n_samples']:4d} {r['wall_time_s']:8.3f} "
                  f"{r['tree_size'] if r['tree_size'] is not None else '-':>6} "
                  f"{r['stop_reason'] or '-':>18} "
                  f"{'-' if gain is None else f'{gain:.3f}':>8} "
                  f"{'-' if var is None else f'{var:.4f}':>8}")
        print("samples (x, y, t, value):")
        for (x, y, t), v in zip(result.samples_X, result.samples_y, strict=True):
            print(f"  {x:8.2f} {y:8.2f} {t:6.1f} {v:9.4f}")
    walls = [r["wall_time_s"] for r in info["replans"]] or [math.nan]
    extra = ""
    if "rmse_all" in metrics:
        extra = (f" rmse_all={metrics['rmse_all']:.4f} (prior map: rmse_t_max="
                 f"{metrics['prior_rmse_t_max']:.4f} rmse_all={metrics['prior_rmse_all']:.4f})")
    print(f"planner={result.planner} observations={result.n_observations} "
          f"path_length={result.path_length:.1f} rmse_t_max={metrics['rmse_t_max']:.4f} "
          f"mean_variance_t_max={metrics['mean_variance_t_max']:.4f}{extra} "
          f"median_plan_wall_s={float(np.median(walls)):.3f} stop={result.stop} "
          f"survey_wall_s={survey_s:.1f}")
    _write_json(args.json, info)
    if result.stop != "t_max":
        detail = info["stop_detail"]
        _LOG.warning("survey ended early (%s): %s", result.stop, detail)
        print(f"survey: the survey ended early (stop={result.stop}): {detail}", file=sys.stderr)
        # A distance budget is what was asked for; no plan is not.
        return 0 if result.stop == "distance_budget" else 3
    return 0


def _write_json(path: Path | None, info: dict[str, Any]) -> None:
    """``--json``: the full summary, written where asked (nothing when not asked)."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(info, indent=1), encoding="utf-8")


def _planner_config(args: argparse.Namespace) -> PlannerConfig:
    """The ``--config`` planner configuration with ``--backend`` and ``--max-iterations``."""
    config = load_planner_config(args.config)
    overrides: dict[str, Any] = {}
    if args.backend is not None:
        overrides["backend"] = args.backend
    if args.max_iterations is not None:
        overrides["max_iterations"] = args.max_iterations
    if args.sensing == "along_legs":
        overrides.update(sensing="along_legs", sample_spacing=0.0, sample_interval=(
            1.0 if args.sample_interval is None else args.sample_interval))
    elif args.sensing == "nodes":
        overrides.update(sensing="nodes", sample_spacing=0.0, sample_interval=0.0)
    elif args.sample_interval is not None:
        raise ConfigError("--sample-interval needs --sensing along_legs")
    return config.replace(**overrides) if overrides else config


def _main_fleet(args: argparse.Namespace) -> int:
    """``survey --robots N``: the fleet survey, its summary line and its JSON."""
    from stipp_planner.simulation.fleet_survey import fleet_summary, run_fleet

    wall = time.perf_counter()
    field_ = None
    try:
        config = _planner_config(args)
        if args.netcdf is not None:
            field_, config, _ = _raster_setup(args, config)
        tic = time.perf_counter()
        result, metrics = run_fleet(args.planner, config, args.seed, args.robots,
                                    coordination=args.coordination,
                                    min_separation=args.min_separation, field_=field_)
        survey_s = time.perf_counter() - tic
        if field_ is not None:
            from stipp_planner.simulation.raster_survey import map_metrics

            metrics = {**metrics, **map_metrics(result.as_survey_result(), field_, config)}
    except StippError as exc:
        print(f"survey: error: {exc}", file=sys.stderr)
        return 2
    info = fleet_summary(result, metrics)
    info["survey_wall_s"] = survey_s
    info["wall_s"] = time.perf_counter() - wall
    if not args.quiet:
        print(f"{'t':>6} {'round wall[s]':>13}  per vehicle [s]")
        for r in info["rounds"]:
            per = " ".join("-" if w is None else f"{w:.3f}" for w in r["vehicle_wall_times_s"])
            print(f"{r['t']:6.1f} {r['wall_time_s']:13.3f}  {per}")
        for rob in info["robots"]:
            print(f"robot_{rob['robot']}: start=({rob['start'][0]:.1f}, {rob['start'][1]:.1f}) "
                  f"n_samples={rob['n_samples']} path_length={rob['path_length']:.1f} "
                  f"stop={rob['stop']}")
    rounds = [r["wall_time_s"] for r in info["rounds"]] or [math.nan]
    print(f"planner={result.planner} robots={len(result.vehicles)} "
          f"coordination={result.coordination} observations={result.n_observations} "
          f"path_length={result.path_length:.1f} rmse_t_max={metrics['rmse_t_max']:.4f} "
          f"mean_variance_t_max={metrics['mean_variance_t_max']:.4f} "
          f"mean_simultaneous_distance={metrics['mean_simultaneous_distance']:.1f} "
          f"median_round_wall_s={float(np.median(rounds)):.3f} stop={result.stop} "
          f"survey_wall_s={survey_s:.1f}")
    _write_json(args.json, info)
    stopped = [r for r in result.vehicles if r.stop == "no_plan"]
    if stopped:
        for i, r in enumerate(result.vehicles):
            if r.stop != "t_max":
                print(f"survey: robot_{i} ended early (stop={r.stop}): {describe_stop(r)}",
                      file=sys.stderr)
    return 3 if result.stop == "no_plan" else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
