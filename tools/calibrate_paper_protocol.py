r"""Calibrate the ``paper`` protocol's tree to the paper's stated observables (issue 13, item 1).

Runs IIG and IIG-ST at (l_s, l_t) = (30, 20) on the advection scenario of the ``paper``
protocol with the tree fields given on the command line, and prints the observables the paper
states: mean path length (1,236, SD 36), mean observation count (21.0, SD 0.2) and mean
V t_max (0.686). Nothing else is printed or used: calibrating to the sign of a result (which
planner wins) is what this must not do. Calibration episodes use seed 7, not the suites' 2024.
Each call appends a JSON line to ``calibration.jsonl`` beside this file.

Usage (from the repository root)::

    nice -n 10 tools/run.sh python tools/calibrate_paper_protocol.py \
        --episodes 6 --expand 0.6 --near 0.6 --iterations 200 --batch 16
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from stipp_planner.experiments.engines import THREAD_VARS, worker_init
from stipp_planner.experiments.runner import EpisodeTask, compute_episode
from stipp_planner.experiments.suites import Setting, advection_scenario

#: Where the calibration runs are recorded (beside calibration.md).
HERE = Path(__file__).resolve().parents[1] / "docs" / "results_table1" / "paper-protocol"


def _one(task: EpisodeTask) -> dict[str, str]:
    return compute_episode(task)[0]


def main() -> None:
    """Run the calibration episodes and print the observables."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--expand", type=float, required=True, help="expand distance / step")
    p.add_argument("--near", type=float, required=True, help="near radius / step")
    p.add_argument("--iterations", type=int, required=True,
                   help="max_iterations per planning call (the tree budget)")
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--steer", default="rrt")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    sc = advection_scenario(protocol="paper")
    step = sc.config.step_length
    cfg = sc.config.replace(expand_distance=args.expand * step, near_radius=args.near * step,
                            max_iterations=args.iterations, batch_size=args.batch,
                            steer=args.steer)
    sc = dataclasses.replace(sc, config=cfg)
    setting = Setting(30.0, 20.0)
    tasks = [EpisodeTask("calibration", sc, setting, planner, ep, 7, os.devnull)
             for planner in ("IIG", "IIG-ST") for ep in range(args.episodes)]
    for var in THREAD_VARS:  # as the suites' process engine: one thread per worker
        os.environ[var] = "1"
    tic = time.perf_counter()
    with ProcessPoolExecutor(args.workers, initializer=worker_init) as pool:
        rows = list(pool.map(_one, tasks))
    wall = time.perf_counter() - tic
    out = {"expand": args.expand, "near": args.near, "iterations": args.iterations,
           "batch": args.batch,
           "steer": args.steer, "episodes": args.episodes, "seed": 7,
           "wall_s": round(wall, 1), "load": os.getloadavg()[0]}
    for planner in ("IIG", "IIG-ST"):
        mine = [r for r in rows if r["planner"] == planner]
        stats = {}
        for col in ("path_length", "n_observations", "variance_t_max", "plan_wall_median",
                    "tree_size_median", "iterations_median", "episode_wall"):
            v = np.array([float(r[col]) for r in mine])
            stats[col] = [round(float(v.mean()), 4), round(float(v.std(ddof=1)), 4)]
        out[planner] = stats
    print(json.dumps(out))
    with (HERE / "calibration.jsonl").open("a", encoding="utf-8") as fh:
        fh.write(json.dumps(out) + "\n")


if __name__ == "__main__":
    main()
