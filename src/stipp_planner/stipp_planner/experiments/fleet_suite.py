"""Fleet experiment: 1, 2 and 4 vehicles, coordinated vs independent IIG-ST vs split coverage.

Multi-robot extension of Booth & Carpin's Sec. "Experimental setting" (issue 17, "Experiments"):
the advection-diffusion scenario under the (30, 20) prior (spatial and temporal length scales
of the packaged defaults), every vehicle with the single vehicle's speed and sampling interval.
Methods per fleet size N:

* ``IIG-ST seq``: sequential greedy coordination (plans as pending observations, 5 % of the
  side as separation; :mod:`~stipp_planner.planning.fleet`);
* ``IIG-ST ind``: independent planners on the shared map (the baseline);
* ``circle split``: the circle pattern with the single vehicle's budgets, vehicle ``i`` started
  ``i / N`` of a tour further along (:mod:`~stipp_planner.planning.fleet_coverage`).

Episodes are paired: episode ``e`` uses seed ``e`` for every method and N. Metrics on the
paper's 25 x 25 x 50 evaluation grid: RMSE at t_max and over all times, mean variance at
t_max, and the duplication measure (mean distance between simultaneous samples of different
vehicles, :mod:`~stipp_planner.evaluation.duplication`).

Usage::

    python -m stipp_planner.experiments.fleet_suite --quick [--out DIR]   # 1 episode, small trees
    python -m stipp_planner.experiments.fleet_suite --episodes 20 [--out DIR]   # the full suite

``--quick`` plans on an 8 x 8 x 11 grid with 20 iterations per tree (a smoke run of the whole
pipeline on a loaded machine, not a result); the full run uses the packaged defaults with the
wall-time cap lifted (only the iteration cap binds, so the results do not depend on the load).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["METHODS", "main", "run_suite"]

#: (label, planner, coordination).
METHODS: tuple[tuple[str, str, str], ...] = (
    ("IIG-ST seq", "IIG-ST", "sequential"),
    ("IIG-ST ind", "IIG-ST", "independent"),
    ("circle split", "circle", "sequential"),
)


def run_suite(episodes: int, robots: Sequence[int], *, quick: bool) -> list[dict[str, Any]]:
    """Run every (N, method, episode) and return one row each."""
    from stipp_field_sim.advection_diffusion import simulate
    from stipp_planner.planning.config import load_planner_config
    from stipp_planner.planning.fleet_survey import run_fleet
    from stipp_planner.planning.raster_survey import map_metrics

    field_ = simulate()
    evaluation = load_planner_config(None)
    plan_cfg = evaluation.replace(max_wall_time=1e6)
    if quick:
        plan_cfg = plan_cfg.replace(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=20,
                                    bound_lattice=4)
    rows = []
    for n in robots:
        for label, planner, coordination in METHODS:
            if n == 1 and coordination == "independent":
                continue  # one vehicle: nothing to coordinate
            for e in range(episodes):
                tic = time.perf_counter()
                res, dup = run_fleet(planner, plan_cfg, e, n, coordination=coordination,
                                     field_=field_)
                m = map_metrics(res.as_survey_result(), field_, evaluation)
                rows.append({
                    "robots": n, "method": label, "episode": e,
                    "rmse_t_max": m["rmse_t_max"], "rmse_all": m["rmse_all"],
                    "mean_variance_t_max": m["mean_variance_t_max"],
                    "duplication": dup["mean_simultaneous_distance"],
                    "n_samples": res.n_observations, "path_length": res.path_length,
                    "wall_s": time.perf_counter() - tic,
                })
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of medians per (N, method)."""
    out = ["| N | method | episodes | RMSE t_max | RMSE t_all | mean var t_max | "
           "duplication [map units] | samples | path length |",
           "|---|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["robots"], r["method"]) for r in rows},
                  key=lambda k: (k[0], [m[0] for m in METHODS].index(k[1])))
    for n, method in keys:
        rs = [r for r in rows if r["robots"] == n and r["method"] == method]

        def med(key: str, rs: list[dict[str, Any]] = rs) -> float:
            vals = [r[key] for r in rs if r[key] is not None and np.isfinite(r[key])]
            return statistics.median(vals) if vals else float("nan")

        out.append(f"| {n} | {method} | {len(rs)} | {med('rmse_t_max'):.4f} | "
                   f"{med('rmse_all'):.4f} | {med('mean_variance_t_max'):.4f} | "
                   f"{med('duplication'):.1f} | {med('n_samples'):.0f} | "
                   f"{med('path_length'):.0f} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; writes ``rows.json`` and ``table.md`` under ``--out``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--robots", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--quick", action="store_true",
                   help="1 episode, 8 x 8 x 11 planning grid, 20 iterations (smoke run)")
    p.add_argument("--out", type=Path, default=Path("results/fleet"))
    args = p.parse_args(argv)
    episodes = 1 if args.quick else args.episodes
    tic = time.perf_counter()
    rows = run_suite(episodes, args.robots, quick=args.quick)
    text = table(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rows.json").write_text(json.dumps(rows, indent=1), encoding="utf-8")
    (args.out / "table.md").write_text(text + "\n", encoding="utf-8")
    sys.stdout.write(text + f"\n\n{len(rows)} surveys in {time.perf_counter() - tic:.0f} s; "
                     f"written to {args.out}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
