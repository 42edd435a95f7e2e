"""Run a suite's episodes on an engine, one CSV row per episode as each returns, resumable.

Booth & Carpin, Sec. IV: for every setting (a fixed prior), each informed planner runs
``episodes`` receding-horizon surveys
(:func:`stipp_planner.simulation.simulated_survey.run_survey`) that differ by the planner's
seed and the sensor noise; the coverage baseline then runs once
with the median observation count and path length of the informed planners of that setting
(Fig. 2 caption). The final map of every survey is the GP posterior of its samples under the
setting's spatiotemporal kernel on the query grid (paper: 25 x 25 x 50), scored with
:func:`stipp_planner.evaluation.metrics.evaluate_samples`. Before the episodes, the
hyperparameters are fitted offline by marginal likelihood (Adam) on the samples of the
coverage pattern with the scenario's default budget ("Optimal parameters were established
offline using the baseline samples"), and, as a reference, on a dense random design of the
noisy truth; both fits are written to ``hyperparameter_fit.json`` and not used for planning.

Layout of an output directory::

    suite.json                  suite definition (resume refuses a different one)
    episodes.csv                one row per finished episode (:data:`COLUMNS`)
    episodes/<scenario>/<setting>/<planner>-<episode>.json   samples, replans, metrics
    hyperparameter_fit.json     the offline fits per scenario
    runs.jsonl                  one line per invocation: wall time, episodes computed
    errors.log                  tracebacks of failed episodes, if any

The episodes run on an engine (:mod:`stipp_planner.experiments.engines`): in this process
(``workers=1``), a local process pool (the default) or a Dask cluster (``engine="dask"``). One
driver loop serves them all: the driver process writes each episode's JSON detail and then its
CSV row as soon as the episode returns, so a restarted run skips every episode already in
``episodes.csv`` (a truncated last line is dropped and recomputed). A task that raises is
logged with its traceback to ``errors.log`` and submitted once more; a second failure counts
as failed. Ctrl-C (SIGINT) ends the run: queued and running episodes are abandoned, everything
written stays, ``runs.jsonl`` records the interruption and :class:`KeyboardInterrupt` is
raised again; the same call resumes exactly (episodes are seeded, so a recomputed one is the
same).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.experiments.engine_factory import check_engine_options, make_engine
from stipp_planner.experiments.engines import Engine
from stipp_planner.experiments.suites import (
    COVERAGE_MATCHED,
    COVERAGE_PLANNER,
    Scenario,
    Setting,
    Suite,
)
from stipp_planner.planning.safe_water import has_land, water_predicate

__all__ = [
    "COLUMNS",
    "EpisodeTask",
    "RunReport",
    "compute_episode",
    "episode_key",
    "episode_truth",
    "episode_rngs",
    "read_episodes",
    "run_episode",
    "run_suite",
]

#: Columns of ``episodes.csv``, in order. Curves are space-separated floats over the grid times.
COLUMNS: tuple[str, ...] = (
    "suite", "scenario", "setting", "spatial_lengthscale", "temporal_lengthscale", "in_table",
    "planner", "pattern", "episode", "seed", "world_seed",
    "n_observations", "path_length", "stop", "budget_observations", "budget_path_length",
    "rmse_t_max", "rmse_all", "variance_t_max", "variance_all", "nlpd_t_max", "nlpd_all",
    "n_replans", "plan_wall_median", "plan_wall_max", "plan_wall_total",
    "tree_size_median", "iterations_median", "stop_reasons",
    "final_spatial_lengthscale", "final_temporal_lengthscale",
    "episode_wall", "grid", "curve_times", "rmse_curve", "variance_curve", "detail",
)

#: Columns of files written before ``world_seed`` (issue 30): read with ``world_seed`` empty.
LEGACY_COLUMNS: tuple[str, ...] = tuple(c for c in COLUMNS if c != "world_seed")

#: Attempts per task: a task that raises is submitted once more.
MAX_ATTEMPTS = 2

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeTask:
    """Everything a worker needs for one episode (picklable).

    Attributes:
        suite: Suite name.
        scenario: The scenario.
        setting: The fixed prior.
        planner: Informed planner name or ``"coverage"``.
        episode: Episode index (0 for coverage).
        seed: Suite seed.
        detail_path: Where to write the episode's JSON detail.
        budget: ``(observations, path_length)`` of a coverage run; ``None`` for the
            scenario config's default budget.
        sample_interval: Time between the vehicle's sensor readings on its legs [time
            units] (:func:`~stipp_planner.simulation.simulated_survey.run_survey`); ``None``:
            the planner config's (one per waypoint unless it senses along legs).
        world_seed: The seeded world this episode runs on (one of the scenario's
            ``world_seeds``); ``None``: the scenario's one unseeded world.
    """

    suite: str
    scenario: Scenario
    setting: Setting
    planner: str
    episode: int
    seed: int
    detail_path: str
    budget: tuple[int, float] | None = None
    sample_interval: float | None = None
    world_seed: int | None = None

    @property
    def key(self) -> tuple[str, str, str, int]:
        """``(scenario, setting, planner, episode)``, the resume key."""
        return (self.scenario.name, self.setting.key, self.planner, self.episode)


@dataclass(frozen=True)
class RunReport:
    """Outcome of :func:`run_suite`.

    Attributes:
        out_dir: Output directory.
        skipped: Episodes found in the CSV and not recomputed.
        computed: Episodes computed now.
        fits: Offline hyperparameter fits computed now.
        failed: Episodes or fits that raised (see ``errors.log``).
        missing: Episodes neither done nor computable (coverage of a setting whose informed
            episodes failed).
        wall_time: Wall time of the run [s].
        workers: Tasks the engine ran at once (worker processes, or a Dask cluster's threads
            when the run started).
        engine: ``"process"`` or ``"dask"``.
        retried: Tasks that raised once and were submitted again.
    """

    out_dir: Path
    skipped: int
    computed: int
    fits: int
    failed: int
    missing: int
    wall_time: float
    workers: int
    engine: str = "process"
    retried: int = 0


def episode_key(row: dict[str, str]) -> tuple[str, str, str, int]:
    """Resume key ``(scenario, setting, planner, episode)`` of a CSV row."""
    return (row["scenario"], row["setting"], row["planner"], int(row["episode"]))


def episode_rngs(seed: int, episode: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The planner's and the sensor's generators of episode ``episode``.

    The same for every planner and setting, so that planners are compared on paired seeds.

    Args:
        seed: Suite seed.
        episode: Episode index.

    Returns:
        ``(planner_rng, sensor_rng)``.
    """
    planner_ss, sensor_ss = np.random.SeedSequence(seed, spawn_key=(episode,)).spawn(2)
    return np.random.default_rng(planner_ss), np.random.default_rng(sensor_ss)


@functools.lru_cache(maxsize=8)
def scenario_world(scenario: str, source: Any = None, world: Any = None,
                   world_seed: int | None = None) -> Any:
    """The ground truth of a suite's scenario, built once per process by the world factory.

    Args:
        scenario: A scenario of :func:`stipp_field_sim.worlds.make_world` (``"advection"``:
            the paper's simulator defaults, cached on disk; ``"ocean"``); any name with a
            ``source``.
        source: A user's raster (:class:`stipp_field_sim.worlds.RasterSource`).
        world: The advection world's settings
            (:class:`~stipp_field_sim.advection_diffusion.AdvectionDiffusionConfig`, e.g. a
            calibrated one); ``None``: the paper's defaults.
        world_seed: Seed of the advection world's layout (``world_seed`` of the config);
            ``None``: the config's own.

    Returns:
        The :class:`~stipp_field_sim.field.ScalarField`.

    Raises:
        ConfigError: If the scenario is unknown, or a world or seed is given for a scenario
            other than the advection one.
    """
    from stipp_field_sim.worlds import WorldSpec, make_world, scenario_name

    if source is not None:
        return make_world(WorldSpec("netcdf", raster=source))
    if world is None and world_seed is None:
        return make_world(WorldSpec(scenario))
    if scenario_name(scenario) != "advection_diffusion":
        raise ConfigError(f"world settings and world seeds are for the advection scenario, "
                          f"not {scenario!r}")
    from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig

    config = world if world is not None else AdvectionDiffusionConfig()
    if world_seed is not None:
        config = dataclasses.replace(config, world_seed=int(world_seed))
    return make_world(WorldSpec(scenario, advection=config))


def _grid(field_: Any, config: Any) -> Any:
    from stipp_planner.gp.grid import QueryGrid

    return QueryGrid.regular(tuple(field_.bounds), (0.0, config.t_max),
                             config.grid_nx, config.grid_ny, config.grid_nt)


@functools.lru_cache(maxsize=8)
def _truth(scenario: str, t_max: float, nx: int, ny: int, nt: int,
           source: Any = None, world: Any = None, world_seed: int | None = None) -> np.ndarray:
    field_ = scenario_world(scenario, source, world, world_seed)
    ts = np.linspace(0.0, t_max, nt)
    return np.asarray(field_.snapshots(ts, nx, ny), dtype=float)


@functools.lru_cache(maxsize=4)
def _validity(scenario: str, step_length: float, source: Any = None,
              land_check: str = "buffer") -> Callable[[float, float], bool] | None:
    field_ = scenario_world(scenario, source)
    if not has_land(field_):
        return None
    if land_check == "segment":
        # The vehicle's own check (stipp_field_sim.vehicle), so planner and vehicle agree.
        from stipp_field_sim.field import field_region

        return field_region(field_)
    return water_predicate(field_, step_length)


def episode_truth(sc: Scenario, setting: Setting, world_seed: int | None) -> tuple[Any, Any]:
    """``(truth, grid)`` an episode of ``sc`` at ``setting`` on ``world_seed`` is scored on.

    The same cube and grid :func:`compute_episode` uses (cached per process), for analyses
    that rescore an episode's samples (e.g. :mod:`~stipp_planner.experiments.gain_vs_error`).
    """
    cfg = sc.config_for(setting)
    field_ = scenario_world(sc.name, sc.source, sc.world, world_seed)
    truth = _truth(sc.name, cfg.t_max, cfg.grid_nx, cfg.grid_ny, cfg.grid_nt, sc.source,
                   sc.world, world_seed)
    return truth, _grid(field_, cfg)


def _is_coverage(planner: str) -> bool:
    return planner in (COVERAGE_PLANNER, COVERAGE_MATCHED)


def _floats(values: Iterable[float]) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else math.nan


def run_episode(task: EpisodeTask) -> dict[str, Any]:
    """Run one survey, score its final map, write its JSON detail and return its CSV row.

    Args:
        task: The episode.

    Returns:
        The row, keyed by :data:`COLUMNS`.

    Raises:
        StippError: From the planner, the survey or the metrics.
    """
    row, detail = compute_episode(task)
    _write_detail(Path(task.detail_path), detail)
    return row


def _write_detail(path: Path, detail: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(detail), encoding="utf-8")
    os.replace(tmp, path)


def compute_episode(task: EpisodeTask) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run one survey and score its final map; write nothing (runs on any engine's worker).

    Args:
        task: The episode.

    Returns:
        ``(row, detail)``: the CSV row keyed by :data:`COLUMNS` (its ``detail`` column is
        ``task.detail_path``) and the JSON detail (samples, replans, metrics) that belongs at
        that path.

    Raises:
        StippError: From the planner, the survey or the metrics.
    """
    from stipp_planner.evaluation.metrics import evaluate_samples
    from stipp_planner.planning.planners import CoveragePlanner, make_planner
    from stipp_planner.planning.receding_horizon import describe_stop
    from stipp_planner.simulation.simulated_survey import run_survey

    tic = time.perf_counter()
    sc, setting = task.scenario, task.setting
    cfg = sc.config_for(setting)
    field_ = scenario_world(sc.name, sc.source, sc.world, task.world_seed)
    bounds = tuple(float(b) for b in field_.bounds)
    truth, grid = episode_truth(sc, setting, task.world_seed)
    planner_rng, sensor_rng = episode_rngs(task.seed, task.episode)
    if _is_coverage(task.planner):
        n_obs, length = (cfg.coverage_observations, cfg.coverage_path_length) if (
            task.budget is None) else task.budget
        # User rasters: a pattern that would cross land is routed around it.
        planner: Any = CoveragePlanner.from_budget(
            sc.coverage, bounds, cfg, n_observations=int(n_obs), path_length=float(length),
            is_valid=None if sc.source is None else _validity(sc.name, cfg.step_length,
                                                              sc.source))
        start = planner.start
        budget = (int(n_obs), float(length))
    else:
        planner = make_planner(task.planner, cfg, planner_rng, bounds=bounds,  # type: ignore[arg-type]
                               grid=grid, is_valid=_validity(sc.name, cfg.step_length,
                                                             sc.source, sc.land_check))
        from stipp_field_sim.worlds import place_start

        start, _ = place_start(field_, cfg.start,
                               is_valid=_validity(sc.name, cfg.step_length, sc.source))
        budget = None
    result = run_survey(planner, field_, cfg, start=start, rng=sensor_rng,
                        sample_interval=task.sample_interval)
    if result.stop not in ("t_max", "distance_budget"):
        import logging

        logging.getLogger("stipp.experiments").warning(
            "episode %s ended early (%s): %s", task.key, result.stop, describe_stop(result))
    samples = np.column_stack([result.samples_X, result.samples_y])
    metrics = evaluate_samples(samples, result.noise_variance, cfg.hyperparameters(), truth,
                               grid)

    walls = [r.wall_time for r in result.replans]
    reports = [r.report for r in result.replans if r.report is not None]
    sizes = [float(r.tree_size) for r in reports if r.tree_size is not None]
    iters = [float(r.iterations) for r in reports if r.iterations is not None]
    reasons: dict[str, int] = {}
    for r in reports:
        if r.stop_reason is not None:
            reasons[r.stop_reason] = reasons.get(r.stop_reason, 0) + 1
    final_hyper = next((r.hyperparameters for r in reversed(reports)
                        if r.hyperparameters), None)
    detail = {
        "key": list(task.key),
        "samples": samples.tolist(),
        "noise_variance": result.noise_variance,
        "start": list(start),
        "stop": result.stop,
        "stop_detail": describe_stop(result),
        "metrics": metrics.to_dict(),
        "replans": [
            {"t": r.t, "n_samples": r.n_samples, "wall_time": r.wall_time,
             "waypoints": r.waypoints.tolist(),
             "report": None if r.report is None else dataclasses.asdict(r.report)}
            for r in result.replans
        ],
    }
    path = Path(task.detail_path)
    return {
        "suite": task.suite, "scenario": sc.name, "setting": setting.key,
        "spatial_lengthscale": setting.spatial_lengthscale,
        "temporal_lengthscale": setting.temporal_lengthscale,
        "in_table": int(setting.in_table), "planner": task.planner,
        "pattern": sc.coverage if _is_coverage(task.planner) else "",
        "episode": task.episode, "seed": task.seed,
        "world_seed": "" if task.world_seed is None else task.world_seed,
        "n_observations": result.n_observations, "path_length": f"{result.path_length:.6g}",
        "stop": result.stop,
        "budget_observations": "" if budget is None else budget[0],
        "budget_path_length": "" if budget is None else f"{budget[1]:.6g}",
        "rmse_t_max": f"{metrics.rmse_t_max:.6g}", "rmse_all": f"{metrics.rmse_all:.6g}",
        "variance_t_max": f"{metrics.mean_variance_t_max:.6g}",
        "variance_all": f"{metrics.mean_variance_all:.6g}",
        "nlpd_t_max": f"{metrics.nlpd_t_max:.6g}", "nlpd_all": f"{metrics.nlpd_all:.6g}",
        "n_replans": len(result.replans),
        "plan_wall_median": f"{_median(walls):.4g}",
        "plan_wall_max": f"{max(walls) if walls else math.nan:.4g}",
        "plan_wall_total": f"{sum(walls):.4g}",
        "tree_size_median": f"{_median(sizes):.4g}" if sizes else "",
        "iterations_median": f"{_median(iters):.4g}" if iters else "",
        "stop_reasons": ";".join(f"{k}:{v}" for k, v in sorted(reasons.items())),
        "final_spatial_lengthscale": (
            "" if final_hyper is None else f"{final_hyper['spatial_lengthscale']:.6g}"),
        "final_temporal_lengthscale": (
            "" if final_hyper is None else f"{final_hyper['temporal_lengthscale']:.6g}"),
        "episode_wall": f"{time.perf_counter() - tic:.4g}",
        "grid": f"{cfg.grid_nx}x{cfg.grid_ny}x{cfg.grid_nt}",
        "curve_times": _floats(metrics.times), "rmse_curve": _floats(metrics.rmse_per_time),
        "variance_curve": _floats(metrics.variance_per_time),
        "detail": path.as_posix(),
    }, detail


def run_fit(scenario: Scenario, seed: int, iterations: int,
            n_dense: int = 500) -> dict[str, Any]:
    """Offline hyperparameter fits of a scenario (reported, not used for planning).

    ``coverage``: the paper's protocol, exact marginal likelihood maximised with Adam on the
    samples of the coverage pattern with the scenario's default budget. ``dense``: the same on
    ``n_dense`` noisy readings of the truth at random points of the space-time volume, a
    reference of what the field's length scales are.

    Args:
        scenario: The scenario.
        seed: Suite seed.
        iterations: Adam steps.
        n_dense: Points of the dense reference design.

    Returns:
        ``{"scenario", "coverage": {...}, "dense": {...}}`` with the fitted values, the loss
        and the number of points.
    """
    from stipp_planner.gp.gpytorch_model import fit_gp
    from stipp_planner.planning.planners import CoveragePlanner
    from stipp_planner.simulation.simulated_survey import run_survey

    tic = time.perf_counter()
    cfg = scenario.config_for(scenario.settings[0])
    field_ = scenario_world(scenario.name, scenario.source, scenario.world,
                            scenario.world_seeds[0] if scenario.world_seeds else None)
    bounds = tuple(float(b) for b in field_.bounds)
    fit_rng, sensor_rng = episode_rngs(seed, 10**6)
    cov = CoveragePlanner.from_budget(
        scenario.coverage, bounds, cfg, is_valid=None if scenario.source is None else
        _validity(scenario.name, cfg.step_length, scenario.source))
    result = run_survey(cov, field_, cfg, start=cov.start, rng=sensor_rng)
    out: dict[str, Any] = {"scenario": scenario.name, "iterations": iterations,
                           "length_unit": scenario.length_unit,
                           "time_unit": scenario.time_unit}
    designs: dict[str, tuple[np.ndarray, np.ndarray]] = {
        "coverage": (result.samples_X, result.samples_y)}
    pts: list[np.ndarray] = []
    while sum(p.shape[0] for p in pts) < n_dense:
        cand = np.column_stack([fit_rng.uniform(bounds[0], bounds[1], 4 * n_dense),
                                fit_rng.uniform(bounds[2], bounds[3], 4 * n_dense),
                                fit_rng.uniform(0.0, cfg.t_max, 4 * n_dense)])
        ok = np.asarray(field_.is_valid(cand[:, 0], cand[:, 1]), dtype=bool)
        pts.append(cand[ok])
    X = np.vstack(pts)[:n_dense]
    y = np.asarray(field_.value(X[:, 0], X[:, 1], X[:, 2]), dtype=float)
    y = y + fit_rng.normal(0.0, math.sqrt(cfg.noise_variance), y.shape)
    designs["dense"] = (X, y)
    for name, (Xd, yd) in designs.items():
        fit = fit_gp(Xd, yd, init=None, iterations=iterations)
        out[name] = {**fit.hyper.to_dict(), "mean": fit.mean, "loss": fit.loss,
                     "n_points": fit.n_points}
    out["wall_time"] = time.perf_counter() - tic
    return out


def read_episodes(csv_path: Path | str, *, repair: bool = False) -> list[dict[str, str]]:
    """Rows of an ``episodes.csv``, dropping incomplete ones (a run killed mid-write).

    Args:
        csv_path: The CSV.
        repair: Rewrite the file without the dropped rows.

    A file written before the ``world_seed`` column (:data:`LEGACY_COLUMNS`) is read with
    ``world_seed`` empty (its one unseeded world); ``repair`` then rewrites it with the column.

    Returns:
        The complete rows (empty if the file does not exist).

    Raises:
        InvalidInputError: If the header is neither :data:`COLUMNS` nor
            :data:`LEGACY_COLUMNS`.
    """
    path = Path(csv_path)
    if not path.is_file():
        return []
    text = path.read_text(encoding="utf-8")
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None:
        return []
    legacy = tuple(reader.fieldnames) == LEGACY_COLUMNS
    if tuple(reader.fieldnames) != COLUMNS and not legacy:
        raise InvalidInputError(
            f"{path}: expected the columns {list(COLUMNS)}, found {reader.fieldnames}"
        )
    rows, dropped, last_ok = [], 0, False
    for row in reader:
        last_ok = False
        if legacy and None not in row:
            row = {c: ("" if c == "world_seed" else row.get(c)) for c in COLUMNS}
        if None in row or any(row.get(c) is None for c in COLUMNS) or not row["detail"]:
            dropped += 1
            continue
        try:
            episode_key(row)
        except ValueError:
            dropped += 1
            continue
        rows.append(row)
        last_ok = True
    if last_ok and not text.endswith("\n"):
        # The last line lacks its newline: it may be cut inside its final field.
        rows.pop()
        dropped += 1
    if (dropped or legacy) and repair:
        _write_rows(path, rows)
    return rows


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


def _append_row(path: Path, row: dict[str, Any]) -> None:
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        writer.writerow(row)
        fh.flush()
        os.fsync(fh.fileno())


def _check_suite_file(out: Path, suite: Suite) -> None:
    path = out / "suite.json"
    want = suite.fingerprint()
    if path.is_file():
        have = json.loads(path.read_text(encoding="utf-8"))
        if have.get("fingerprint") != want:
            raise ConfigError(
                f"{out} holds results of a different suite definition ({path}); use another "
                "--out directory or delete it"
            )
    doc = {"fingerprint": want, "episodes": suite.episodes}
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")


def _detail_path(out: Path, sc: Scenario, setting: Setting, planner: str, ep: int) -> str:
    return (out / "episodes" / sc.name / setting.key / f"{planner}-{ep:03d}.json").as_posix()


def _label(item: EpisodeTask | Scenario) -> str:
    if isinstance(item, EpisodeTask):
        return "episode " + "/".join(str(k) for k in item.key)
    return f"fit {item.name}"


def _task_key(item: EpisodeTask | Scenario, attempt: int) -> str:
    name = "-".join(str(k) for k in item.key) if isinstance(item, EpisodeTask) else item.name
    kind = "episode" if isinstance(item, EpisodeTask) else "fit"
    return f"{kind}-{name}-attempt{attempt}"


def run_suite(
    suite: Suite,
    out_dir: Path | str,
    *,
    workers: int | None = None,
    progress: bool = True,
    engine: str = "process",
    address: str | None = None,
) -> RunReport:
    """Run (or resume) every episode of ``suite`` into ``out_dir``.

    Informed episodes and the offline fits are submitted first; the coverage run of a setting
    is submitted as soon as all informed episodes of that setting are in the CSV. Each result
    is written as it returns, whatever the engine.

    Args:
        suite: The suite.
        out_dir: Output directory (created).
        workers: Process engine: worker processes; ``None`` for the available cores, 1 runs
            in this process. Must be ``None`` with ``engine="dask"``.
        progress: Show a tqdm progress bar (stderr).
        engine: ``"process"`` (this machine) or ``"dask"`` (a running Dask scheduler).
        address: The Dask scheduler's address (``engine="dask"`` only).

    Returns:
        Counts of skipped, computed, retried, failed and missing episodes, and the wall time.

    Raises:
        ConfigError: If ``out_dir`` holds results of another suite definition, ``workers``
            is not positive, or the engine's options are wrong or its scheduler unreachable.
        KeyboardInterrupt: On Ctrl-C, after abandoning the queued and running tasks and
            recording the interruption; what was written stays and a rerun resumes.
    """
    from tqdm import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    from stipp_planner.experiments.provenance import run_metadata

    tic = time.perf_counter()
    check_engine_options(engine, workers=workers, address=address)  # before any output
    started = {**run_metadata(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _check_suite_file(out, suite)
    csv_path = out / "episodes.csv"
    rows = read_episodes(csv_path, repair=True)
    done = {episode_key(r) for r in rows}
    informed_rows: dict[tuple[str, str], list[dict[str, str]]] = {}
    for r in rows:
        if not _is_coverage(r["planner"]):
            informed_rows.setdefault((r["scenario"], r["setting"]), []).append(r)

    tasks: list[EpisodeTask] = []
    # Coverage runs at the informed median, keyed (scenario, setting, label, world index):
    # they wait for every informed episode of their setting.
    waiting: dict[tuple[str, str, str, int], EpisodeTask] = {}
    need: dict[tuple[str, str], set[tuple[str, str, str, int]]] = {}
    for sc in suite.scenarios:
        for setting in sc.settings:
            sk = (sc.name, setting.key)
            need[sk] = set()
            for planner in suite.planners:
                for ep in range(suite.episodes):
                    task = EpisodeTask(suite.name, sc, setting, planner, ep, suite.seed,
                                       _detail_path(out, sc, setting, planner, ep),
                                       world_seed=sc.episode_world_seed(ep))
                    need[sk].add(task.key)
                    if task.key not in done:
                        tasks.append(task)
            # One coverage run per world (its path is deterministic, its world is not).
            for label, budget in sc.coverage_planners.items():
                for k, ws in enumerate(sc.world_seeds or (None,)):
                    cov = EpisodeTask(suite.name, sc, setting, label, k, suite.seed,
                                      _detail_path(out, sc, setting, label, k), world_seed=ws)
                    if cov.key in done:
                        continue
                    if budget == "stated":  # the config's budget: no need to wait
                        tasks.append(cov)
                    else:
                        waiting[(*sk, label, k)] = cov
    fit_path = out / "hyperparameter_fit.json"
    fits: dict[str, Any] = (json.loads(fit_path.read_text(encoding="utf-8"))
                            if fit_path.is_file() else {})
    fit_todo = [sc for sc in suite.scenarios if sc.name not in fits]

    total = len(tasks) + len(waiting) + len(fit_todo)
    counts = {"computed": 0, "fits": 0, "failed": 0, "retried": 0}
    runner: Engine = make_engine(engine, workers=workers, address=address)
    bar = tqdm(total=total, desc=suite.name, unit="ep", disable=not progress, smoothing=0.05)
    pending: dict[Any, tuple[EpisodeTask | Scenario, int]] = {}

    def submit(item: EpisodeTask | Scenario, attempt: int) -> None:
        key = _task_key(item, attempt)
        if isinstance(item, Scenario):
            handle = runner.submit(key, run_fit, item, suite.seed, suite.fit_iterations,
                                   suite.fit_dense_points)
        else:
            handle = runner.submit(key, compute_episode, item)
        pending[handle] = (item, attempt)

    def submit_ready() -> None:
        for wk in list(waiting):
            sk = wk[:2]
            have = {episode_key(r) for r in informed_rows.get(sk, [])}
            if need[sk] <= have:
                cov = waiting.pop(wk)
                group = informed_rows[sk]
                n_obs = int(round(float(np.median([int(r["n_observations"]) for r in group]))))
                length = float(np.median([float(r["path_length"]) for r in group]))
                submit(dataclasses.replace(cov, budget=(n_obs, length)), 1)

    def record(item: EpisodeTask | Scenario, value: Any) -> None:
        if isinstance(item, Scenario):
            counts["fits"] += 1
            fits[item.name] = value
            fit_path.write_text(json.dumps(fits, indent=1), encoding="utf-8")
            return
        row, detail = value
        _write_detail(Path(item.detail_path), detail)  # before the row that points to it
        row["detail"] = Path(os.path.relpath(row["detail"], out)).as_posix()
        _append_row(csv_path, row)
        counts["computed"] += 1
        if not _is_coverage(item.planner):
            informed_rows.setdefault((item.scenario.name, item.setting.key),
                                     []).append({k: str(v) for k, v in row.items()})

    def failure(item: EpisodeTask | Scenario, attempt: int, error: str, trace: str) -> None:
        label = _label(item)
        with (out / "errors.log").open("a", encoding="utf-8") as fh:
            fh.write(f"--- {label}: attempt {attempt} of {MAX_ATTEMPTS}: {error}\n{trace}\n")
        if attempt < MAX_ATTEMPTS:
            counts["retried"] += 1
            _LOG.warning("%s failed (%s); retrying it once", label, error)
            submit(item, attempt + 1)
            return
        counts["failed"] += 1
        bar.update(1)
        _LOG.warning("%s failed again (%s); traceback in %s", label, error, out / "errors.log")

    interrupted = False
    try:
        with logging_redirect_tqdm():
            for sc in fit_todo:
                submit(sc, 1)
            for task in tasks:
                submit(task, 1)
            submit_ready()
            while pending:
                for outcome in runner.wait(list(pending)):
                    item, attempt = pending.pop(outcome.handle)
                    if outcome.error is not None:
                        failure(item, attempt, outcome.error, outcome.traceback)
                        continue
                    bar.update(1)
                    record(item, outcome.value)
                submit_ready()
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        bar.close()
        runner.close(abandon=bool(pending))
        wall = time.perf_counter() - tic
        if interrupted:  # Ctrl-C may land between a row's write and its count
            counts["computed"] = len(read_episodes(csv_path)) - len(done)
        report = RunReport(out_dir=out, skipped=len(done), computed=counts["computed"],
                           fits=counts["fits"], failed=counts["failed"], missing=len(waiting),
                           wall_time=wall, workers=runner.workers, engine=runner.name,
                           retried=counts["retried"])
        if interrupted or not pending:
            _record_run(out, suite, report, started, interrupted=interrupted)
    return report


def _record_run(out: Path, suite: Suite, report: RunReport, started: dict[str, Any], *,
                interrupted: bool) -> None:
    # The code of the run is the code at its start (commit, dirty flag, kernel build).
    with (out / "runs.jsonl").open("a", encoding="utf-8") as fh:
        fh.write(json.dumps({
            **started,
            "suite": suite.name, "episodes": suite.episodes, "engine": report.engine,
            "workers": report.workers, "cpu_count": os.cpu_count(), "skipped": report.skipped,
            "computed": report.computed, "fits": report.fits, "retried": report.retried,
            "failed": report.failed, "missing": report.missing,
            "interrupted": interrupted, "wall_time_s": round(report.wall_time, 2),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }) + "\n")
