r"""Surveys of a user's own CF NetCDF raster: derived defaults, metrics, node parameters.

Booth & Carpin, Sec. IV-C ("Ocean particulate mapping scenario") surveys weekly ocean rasters
with a Wave Glider; this module sets up the same kind of survey on any raster time series a user
brings (MODIS or OC-CCI ocean colour, NOAA SST, model output), deriving from the raster itself
every setting the user does not give, by the ratios of the paper's two scenarios:

* **mission** ``t_max``: the data's span from the start, at most 24 raster intervals (paper:
  26 weekly rasters of the ocean year; a 25-year monthly record gives two years);
* **sampling interval** ``t_max / 24`` (25 samples, the paper's 21 and 27), replanning every two
  samples, planning horizon six samples (paper: 10 / 5 and 30; 14 / 7 and 42);
* **speed** a quarter of the domain's shorter side per sampling interval (paper: 100 per 5 on
  500; 330 km per week on 1,050 km), the tree's near radius one step and its minimum child
  separation 5 % of a step (ocean scenario);
* **length scales** from a quick marginal-likelihood fit (Adam) to noisy readings of the raster
  at random water points of ``[0, t_max]``, unless given;
* **coverage budget** one observation per sampling instant over 80 % of the reachable length
  (ocean scenario);
* **start** (:func:`stipp_field_sim.worlds.place_start`, the raster itself is built by
  :func:`stipp_field_sim.worlds.make_world`) the domain centre if it is water clear of the
  planners' buffer, else the water
  point nearest it that is half a step clear of land.

Land is the set of cells that are NaN at every time step (:class:`~stipp_field_sim.ocean.
OceanField`); the tree planners and the coverage patterns keep the runner's buffer of a quarter
step from it (:class:`~stipp_planner.planning.safe_water.SafeWater`). A start on land is an
error that names the nearest valid start.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from stipp_field_sim.worlds import RasterSource, land_mask_spec
from stipp_planner.errors import ConfigError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import INFORMED_PLANNERS

__all__ = ["derive_config", "map_metrics", "node_params", "quick_fit"]

#: Samples of a derived survey (paper: 21 and 27).
DEFAULT_SAMPLES = 25
#: Most raster intervals a derived mission spans.
MAX_RASTER_INTERVALS = 24


def _median_spacing(field_: Any) -> float:
    return float(np.median(np.diff(np.asarray(field_.times, dtype=float))))


def quick_fit(field_: Any, t_max: float, noise_variance: float, seed: int,
              n_points: int = 300, iterations: int = 60) -> Any:
    """Hyperparameters fitted to ``n_points`` noisy raster readings at random water points.

    Returns:
        :class:`~stipp_planner.gp.gpytorch_model.FitResult`.
    """
    from stipp_planner.gp.gpytorch_model import fit_gp

    rng = np.random.default_rng([seed, 15])
    b = field_.bounds
    pts: list[np.ndarray] = []
    while sum(p.shape[0] for p in pts) < n_points:
        cand = np.column_stack([rng.uniform(b[0], b[1], 4 * n_points),
                                rng.uniform(b[2], b[3], 4 * n_points),
                                rng.uniform(0.0, t_max, 4 * n_points)])
        pts.append(cand[np.asarray(field_.is_valid(cand[:, 0], cand[:, 1]), dtype=bool)])
    X = np.vstack(pts)[:n_points]  # noqa: N806
    y = np.asarray(field_.value(X[:, 0], X[:, 1], X[:, 2]), dtype=float)
    y = y + rng.normal(0.0, math.sqrt(noise_variance), y.shape)
    import torch

    # One thread: a 300-point fit is too small to share, and on a loaded 2-core machine two
    # threads took 51 s against 4 s for one, with the same result (notes/issue-15.md).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return fit_gp(X, y, init=None, iterations=iterations)
    finally:
        torch.set_num_threads(threads)


def derive_config(
    field_: Any,
    base: PlannerConfig,
    *,
    t_max: float | None = None,
    sampling_interval: float | None = None,
    speed: float | None = None,
    lengthscales: tuple[float, float] | None = None,
    seed: int = 0,
) -> tuple[PlannerConfig, dict[str, str]]:
    """A planner configuration for surveying ``field_``, derived where not given.

    Args:
        field_: The raster field (km, days).
        base: Configuration whose other settings are kept (grid, iteration caps, noise).
        t_max: Mission length [days]; default: the data's span, at most 24 raster intervals.
        sampling_interval: [days]; default ``t_max / 24``.
        speed: Vehicle speed [km / day]; default a quarter of the shorter side per interval.
        lengthscales: ``(l_s [km], l_t [days])``; default: a quick fit to the raster.
        seed: Seed of the fit's design.

    Returns:
        The configuration and, per setting, a line saying its value and where it came from.

    Raises:
        ConfigError: If ``t_max`` is beyond the data or a value is not positive.
    """
    b = field_.bounds
    span = float(field_.t_range[1] - field_.t_range[0])
    dt = _median_spacing(field_)
    how: dict[str, str] = {}
    origin = getattr(field_, "time_origin", None)
    how["domain"] = (f"{b[1] - b[0]:.1f} x {b[3] - b[2]:.1f} km, {field_.x.size} x "
                     f"{field_.y.size} cells of {field_.cell_size:.2f} km, "
                     f"{int(np.sum(field_.land))} land cells")
    how["data"] = (f"{field_.times.size} rasters {dt:.4g} days apart (median), span "
                   f"{span:.4g} days from {origin}")
    for name, value in (("t_max", t_max), ("sampling_interval", sampling_interval),
                        ("speed", speed)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    if t_max is None:
        t_max = min(span, MAX_RASTER_INTERVALS * dt)
        how["t_max"] = (f"{t_max:.4g} days (derived: the data's span, at most "
                        f"{MAX_RASTER_INTERVALS} raster intervals)")
    else:
        if t_max > span * (1 + 1e-9):
            raise ConfigError(
                f"t_max {t_max:g} days is beyond the data, which end at t = {span:g} days "
                f"({field_.source.get('end', '')}); lower --t-max or pick an earlier --start")
        how["t_max"] = f"{t_max:.4g} days (given)"
    if sampling_interval is None:
        sampling_interval = t_max / (DEFAULT_SAMPLES - 1)
        how["sampling_interval"] = (f"{sampling_interval:.4g} days (derived: t_max / "
                                    f"{DEFAULT_SAMPLES - 1}, {DEFAULT_SAMPLES} samples)")
    else:
        how["sampling_interval"] = f"{sampling_interval:.4g} days (given)"
    if sampling_interval > t_max:
        raise ConfigError(f"sampling_interval {sampling_interval:g} days exceeds t_max "
                          f"{t_max:g} days: the survey would take one sample")
    side = min(b[1] - b[0], b[3] - b[2])
    if speed is None:
        speed = 0.25 * side / sampling_interval
        how["speed"] = (f"{speed:.4g} km/day (derived: a quarter of the {side:.1f} km side per "
                        f"sampling interval)")
    else:
        how["speed"] = f"{speed:.4g} km/day (given)"
    step = speed * sampling_interval
    n_obs = int(math.floor(t_max / sampling_interval + 1e-9)) + 1
    cfg = base.replace(
        t_max=float(t_max), sampling_interval=float(sampling_interval),
        replanning_interval=2.0 * sampling_interval if n_obs > 2 else float(sampling_interval),
        planning_horizon=6.0 * sampling_interval, max_speed=float(speed),
        near_radius=float(step), min_child_separation=0.05 * step,
        coverage_observations=n_obs, coverage_path_length=0.8 * (n_obs - 1) * step,
    )
    how["replanning"] = (f"every {cfg.replanning_interval:.4g} days, horizon "
                         f"{cfg.planning_horizon:.4g} days, near radius {step:.4g} km")
    how["coverage_budget"] = (f"{n_obs} observations over {cfg.coverage_path_length:.4g} km "
                              f"(80 % of reachable)")
    if lengthscales is None:
        fit = quick_fit(field_, t_max, cfg.noise_variance, seed)
        ls = float(fit.hyper.spatial_lengthscale)
        lt = float(fit.hyper.temporal_lengthscale)
        how["lengthscales"] = (f"l_s {ls:.4g} km, l_t {lt:.4g} days (derived: quick fit to "
                               f"{fit.n_points} raster readings, {fit.iterations} Adam steps; "
                               f"outputscale {fit.hyper.outputscale:.3g}, noise "
                               f"{fit.hyper.noise_variance:.3g})")
    else:
        ls, lt = (float(v) for v in lengthscales)
        how["lengthscales"] = f"l_s {ls:.4g} km, l_t {lt:.4g} days (given)"
    cfg = cfg.replace(spatial_lengthscale=ls, temporal_lengthscale=lt)
    return cfg, how


def map_metrics(result: Any, field_: Any, config: PlannerConfig) -> dict[str, float]:
    """Final-map metrics over ``[0, t_max]`` and those of the all-prior map, for comparison.

    The map is the GP posterior of every sample under the config's kernel on the
    ``grid_nx x grid_ny x grid_nt`` grid; land cells are left out.

    Returns:
        ``rmse_t_max``, ``rmse_all``, ``mean_variance_t_max``, ``nlpd_all`` and the same RMSEs
        of the prior map (no samples) as ``prior_rmse_t_max``, ``prior_rmse_all``.
    """
    from stipp_planner.evaluation.metrics import evaluate_samples
    from stipp_planner.gp.grid import QueryGrid

    grid = QueryGrid.regular(tuple(field_.bounds), (0.0, config.t_max), config.grid_nx,
                             config.grid_ny, config.grid_nt)
    truth = np.asarray(field_.snapshots(np.linspace(0.0, config.t_max, config.grid_nt),
                                        config.grid_nx, config.grid_ny), dtype=float)
    hyper = config.hyperparameters()
    samples = np.column_stack([result.samples_X, result.samples_y])
    m = evaluate_samples(samples, result.noise_variance, hyper, truth, grid)
    prior = evaluate_samples(np.zeros((0, 4)), None, hyper, truth, grid)
    return {"rmse_t_max": float(m.rmse_t_max), "rmse_all": float(m.rmse_all),
            "mean_variance_t_max": float(m.mean_variance_t_max),
            "nlpd_all": float(m.nlpd_all),
            "prior_rmse_t_max": float(prior.rmse_t_max),
            "prior_rmse_all": float(prior.rmse_all)}


def node_params(source: RasterSource, field_: Any, config: PlannerConfig,
                start: tuple[float, float], seed: int, planner: str = "IIG-ST") -> str:
    """A ROS 2 params file that runs the node graph on this raster with these settings.

    ``field_sim`` reads the raster itself; ``planner``, ``mapper`` and ``coverage`` get its land
    through ``land_mask: netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]`` (issue 14's latched
    ``map`` topic supersedes this). The planner gets every setting of ``config``, so a lockstep
    graph survey repeats the headless one sample for sample.

    Args:
        source: The raster.
        field_: Its field.
        config: The survey's settings.
        start: The vehicle's start [km].
        seed: Sensor and planner seed.
        planner: Planner name (recorded by field_sim; the planner's or coverage's own).

    Returns:
        The YAML text.
    """
    import yaml

    b = [float(v) for v in field_.bounds]
    mask = land_mask_spec(source)
    nan = float("nan")
    common = {"t_max": config.t_max, "sampling_interval": config.sampling_interval,
              "replanning_interval": config.replanning_interval, "max_speed": config.max_speed}
    fs = {"scenario": "netcdf", "netcdf": str(Path(source.path).resolve()),
          "variable": source.variable,
          "bbox": list(source.bbox) if source.bbox is not None else [nan] * 4,
          "start_date": source.start or "", "end_date": source.end or "",
          "time_spacing_days": source.time_spacing or 0.0,
          "resample_days": source.resample or 0.0, "static_days": source.static or 0.0,
          "fill_value": nan if source.fill_value is None else source.fill_value,
          "seed": seed, "planner": planner, "start_x": start[0], "start_y": start[1],
          "noise_variance": config.noise_variance,
          "clock_step": config.sampling_interval / 4.0,
          "grid_nx": config.grid_nx, "grid_ny": config.grid_ny, "grid_nt": config.grid_nt,
          **common}
    planner_cfg = {k: v for k, v in config.to_mapping().items()
                   if k not in ("start", "coverage_observations", "coverage_path_length")}
    kernel = {k: planner_cfg[k] for k in (
        "spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance",
        "spatial_kernel", "spatial_nu", "temporal_kernel", "grid_nx", "grid_ny")}
    doc = {
        "/**/field_sim": {"ros__parameters": fs},
        "/**/mapper": {"ros__parameters": {"bounds": b, "land_mask": mask, **kernel}},
        "/**/planner": {"ros__parameters": {
            "bounds": b, "land_mask": mask, "seed": seed, **planner_cfg,
            **({"planner": planner} if planner in INFORMED_PLANNERS else {})}},
        "/**/coverage": {"ros__parameters": {
            "bounds": b, "land_mask": mask, **common,
            "coverage_observations": config.coverage_observations,
            "coverage_path_length": config.coverage_path_length,
            **({"pattern": planner} if planner in ("circle", "lemniscate", "lawnmower")
               else {})}},
    }
    head = (f"# Node-graph parameters for {source.path} ({source.variable}), written by "
            f"`survey --netcdf ... --write-params` (km, days).\n")

    class NoAliases(yaml.SafeDumper):
        """rcl's params-file parser refuses YAML anchors and aliases."""

        def ignore_aliases(self, data: Any) -> bool:
            return True

    return head + yaml.dump(doc, Dumper=NoAliases, sort_keys=False, default_flow_style=None)
