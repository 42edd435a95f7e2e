"""Profile: where one IIG-ST replanning call spends its time (cProfile, not a benchmark).

The state and settings of ``bench_planner.py`` (paper grid, mid-survey, packaged defaults), one
thread. Prints each call's wall time, tree size and minor page faults, then the functions with
the most own time over all calls. Under cProfile every Python call costs more, so the shares
matter, not the totals.

Usage: ``tools/run.sh python benchmarks/profile_planner.py [--calls 5] [--top 25]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy / torch load their BLAS

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402


def main() -> int:
    """Profile ``--calls`` replanning calls after one warm-up call."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=5)
    p.add_argument("--top", type=int, default=25, help="functions listed")
    args = p.parse_args()

    import torch

    torch.set_num_threads(1)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_planner import mid_survey_state

    from stipp_planner.gp import native
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.planning.config import load_planner_config
    from stipp_planner.planning.planners import TreePlanner

    cfg = load_planner_config(None)
    state = mid_survey_state()
    grid = QueryGrid.regular(bounds=state.bounds, t_range=(0.0, cfg.t_max), nx=cfg.grid_nx,
                             ny=cfg.grid_ny, nt=cfg.grid_nt)

    def call(seed: int) -> None:
        planner = TreePlanner("IIG-ST", cfg.hyperparameters(), cfg,
                              np.random.default_rng(seed), grid=grid)
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        tic = time.perf_counter()
        planner.plan(state)
        wall = time.perf_counter() - tic
        # Minor page faults: fresh memory for the nodes' variances (250 kB each at m = 31,250).
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
        rep = planner.last_report
        print(f"  call {seed}: {wall:.3f} s, {rep.tree_size} nodes, stop {rep.stop_reason}, "
              f"{faults} minor page faults")

    print(f"information gain: {native.describe()}")
    call(999)  # warm-up: imports, caches
    prof = cProfile.Profile()
    prof.enable()
    for seed in range(args.calls):
        call(seed)
    prof.disable()
    pstats.Stats(prof).sort_stats("tottime").print_stats(args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
