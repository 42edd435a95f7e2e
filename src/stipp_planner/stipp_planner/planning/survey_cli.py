"""``survey``: a headless receding-horizon survey of the advection-diffusion field.

Booth & Carpin, Sec. "Experimental setting": one planner (``IIG-ST``, ``IIG``,
``IIG-ST-adaptive`` or a coverage pattern) surveys the two-parcel advection-diffusion field
for ``t_max`` = 100 time units, replanning every 10; the final map is the GP posterior of all
samples under the spatiotemporal kernel (the same kernel for every planner, as in the paper),
and its RMSE against the truth at ``t_max`` is reported with the number of observations and
the path length (paper: 21 observations, about 1,236 map units for the informed planners).

Usage::

    survey --planner IIG-ST --seed 0 [--config planner.yaml] [--backend love] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import StippError
from stipp_planner.planning.config import PlannerConfig, load_planner_config
from stipp_planner.planning.planners import PLANNER_NAMES, CoveragePlanner, make_planner
from stipp_planner.planning.receding_horizon import SurveyResult, run_survey

__all__ = ["final_map_metrics", "main", "run", "summary"]


def final_map_metrics(
    result: SurveyResult, field_: Any, config: PlannerConfig
) -> dict[str, float]:
    """RMSE and mean posterior variance of the final map at ``t_max``.

    The map is the GP posterior of all samples with the config's spatiotemporal kernel,
    evaluated on the ``grid_nx x grid_ny`` cell centres at ``t_max`` and compared with the
    field's snapshot there.

    Returns:
        ``{"rmse_t_max": ..., "mean_variance_t_max": ...}``.
    """
    from stipp_field_sim.field import evaluation_grid
    from stipp_planner.gp.posterior import SpatioTemporalGP

    gp = SpatioTemporalGP(config.hyperparameters(), mean=0.0)
    gp.add_observations(result.samples_X, result.samples_y, noise_variance=result.noise_variance)
    gx, gy = evaluation_grid(field_.bounds, config.grid_nx, config.grid_ny)
    t_eval = min(config.t_max, field_.t_range[1])
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, t_eval)])
    mean, var = gp.predict(pts)
    truth = np.asarray(field_.snapshot(t_eval, config.grid_nx, config.grid_ny)).ravel()
    return {
        "rmse_t_max": float(np.sqrt(np.mean((np.asarray(mean) - truth) ** 2))),
        "mean_variance_t_max": float(np.mean(var)),
    }


def summary(result: SurveyResult, metrics: dict[str, float]) -> dict[str, Any]:
    """JSON-serialisable summary of a survey and its metrics."""
    replans = []
    for r in result.replans:
        rep = r.report
        replans.append({
            "t": r.t, "n_samples": r.n_samples, "wall_time_s": r.wall_time,
            "n_waypoints": int(r.waypoints.shape[0]),
            "tree_size": None if rep is None else rep.tree_size,
            "iterations": None if rep is None else rep.iterations,
            "stop_reason": None if rep is None else rep.stop_reason,
            "gain_nats": None if rep is None else rep.gain,
            "predicted_variance": None if rep is None else rep.predicted_variance,
            "pruned": None if rep is None else rep.pruned,
            "hyperparameters": None if rep is None else rep.hyperparameters,
        })
    return {
        "planner": result.planner,
        "observations": result.n_observations,
        "path_length": result.path_length,
        "stop": result.stop,
        **metrics,
        "samples": result.samples_X.tolist(),
        "values": result.samples_y.tolist(),
        "replans": replans,
    }


def run(
    planner_name: str,
    config: PlannerConfig,
    seed: int,
    *,
    field_: Any | None = None,
) -> tuple[SurveyResult, dict[str, float]]:
    """Simulate the field (cached), survey it with one planner, compute the final metrics.

    Args:
        planner_name: One of :data:`~stipp_planner.planning.planners.PLANNER_NAMES`.
        config: Planner configuration.
        seed: Seed of the planner's and the sensor's generators.
        field_: Ground truth; the paper's advection-diffusion field if ``None``.

    Returns:
        The survey result and the final-map metrics.
    """
    if field_ is None:
        from stipp_field_sim.advection_diffusion import simulate

        field_ = simulate()
    # The node graph's seeding (field_sim's sensor, the planner's per-replanning generator),
    # so `survey --seed S` repeats a lockstep graph survey with seed S.
    sensor_rng = np.random.default_rng(seed)
    bounds = tuple(float(b) for b in field_.bounds)
    planner = make_planner(planner_name, config, np.random.default_rng(seed),  # type: ignore[arg-type]
                           bounds=bounds, seed=seed)
    if isinstance(planner, CoveragePlanner):
        start = planner.start
    elif config.start is not None:
        start = config.start
    else:
        start = (0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]))
    result = run_survey(planner, field_, config, start=start, rng=sensor_rng)
    return result, final_map_metrics(result, field_, config)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="survey",
        description="Headless receding-horizon survey of the advection-diffusion field "
        "(Booth & Carpin, Experimental setting).",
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
    p.add_argument("--quiet", action="store_true", help="print only the final summary line")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``survey`` console script.

    Returns:
        0 on success, 2 on an invalid configuration or input.
    """
    args = _parser().parse_args(argv)
    try:
        config = load_planner_config(args.config)
        overrides: dict[str, Any] = {}
        if args.backend is not None:
            overrides["backend"] = args.backend
        if args.max_iterations is not None:
            overrides["max_iterations"] = args.max_iterations
        if overrides:
            config = config.replace(**overrides)
        result, metrics = run(args.planner, config, args.seed)
    except StippError as exc:
        print(f"survey: error: {exc}", file=sys.stderr)
        return 2
    info = summary(result, metrics)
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
    print(f"planner={result.planner} observations={result.n_observations} "
          f"path_length={result.path_length:.1f} rmse_t_max={metrics['rmse_t_max']:.4f} "
          f"mean_variance_t_max={metrics['mean_variance_t_max']:.4f} "
          f"median_plan_wall_s={float(np.median(walls)):.3f} stop={result.stop}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(info, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
