"""Benchmark: one IIG-ST replanning call with ``sensing: along_legs`` against ``nodes``.

Issue 29, item 2. The paper's grid (25 x 25 x 50, m = 31,250, over t in [0, 100]) and packaged
planner defaults (Booth & Carpin, Sec. "Experimental setting"), the vehicle at t = 50 after a
random path of legs up to 100 map units per 5 time units; its ``n`` past readings (``--n``,
default 21 and 500) evenly spread in time along that path. ``along_legs`` counts one reading
per survey time unit (``sample_interval = 1``: five per tree edge, each an exact sequential
update, :mod:`stipp_planner.planning.leg_sensing`); ``nodes`` is the paper's tree. Both run in
the same process on the same state and seeds, alternated, one planner per mode kept across
calls (as the planner node does). Printed per mode and ``n``: median wall time of
``TreePlanner.plan``, tree nodes, readings evaluated, stop reasons, and the ratio along_legs /
nodes. Target: along_legs median <= 10 s at both ``n``.

``--max-wall-time`` replaces the packaged tree wall-time cap (2 s): with the cap the trees of
both modes stop on the clock at about the same wall time, and the tree sizes say what along_legs
costs; with the cap lifted (e.g. 60) both grow to the packaged 120-iteration budget and the wall
times say it.

Measured (2026-12-25, this 2-core machine shared with five other sessions' work, load
average about 5, ``--repeats 3``, one thread; medians, tree nodes, readings evaluated):

- wall-time cap lifted, ``tools/run.sh python benchmarks/bench_leg_sensing.py --repeats 3
  --max-wall-time 60`` (both modes grow the 120-iteration tree):
  n = 21: nodes 0.242 s (159 nodes, 379 readings), along_legs 1.068 s (198 nodes, 1,890
  readings), ratio 4.41; n = 500: nodes 1.119 s (159 nodes), along_legs 4.109 s (198 nodes,
  1,890 readings; max 6.10 s), ratio 3.67. Target <= 10 s met at both n.
- packaged caps, ``tools/run.sh python benchmarks/bench_leg_sensing.py --repeats 3``: n = 21:
  nodes 0.272 s (159 nodes), along_legs 1.408 s (190 nodes, 1,800 readings; 1 of 3 calls
  stopped on the 2 s cap), ratio 5.17; n = 500: nodes 0.904 s (159 nodes), along_legs 2.316 s
  (82 nodes after 54 iterations, 645 readings: the 2 s cap binds in every call), ratio 2.56.

The along_legs tree evaluates 5 readings per edge (4.4-5.0x the readings of nodes), and its
pruning bound, summed over 5 reading instants per step, prunes less (181 vs 219 pruned at
n = 21), so its 120 iterations leave more nodes.

Usage: ``tools/run.sh python benchmarks/bench_leg_sensing.py [--n 21 500] [--repeats 3]
[--threads 1] [--max-wall-time S]``
"""

from __future__ import annotations

import argparse
import sys

from blas_threads import pin_blas_threads

# Thread counts must be fixed before numpy / torch load their BLAS.
pin_blas_threads(sys.argv[1:])

import statistics  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

TARGET_S = 10.0


def survey_state(n: int, seed: int = 0):  # noqa: ANN201 - SurveyState, imported lazily
    """``n`` readings evenly in time over [0, 50] along a random path (legs <= 100 per 5)."""
    from stipp_planner.planning.receding_horizon import SurveyState

    rng = np.random.default_rng(seed)
    pos = np.array([250.0, 250.0])
    nodes = [[*pos, 0.0]]
    for k in range(1, 11):
        heading = rng.uniform(0, 2 * np.pi)
        step = rng.uniform(40.0, 100.0)
        pos = np.clip(pos + step * np.array([np.cos(heading), np.sin(heading)]), 0.0, 500.0)
        nodes.append([*pos, 5.0 * k])
    path = np.asarray(nodes)
    t = np.linspace(0.0, 50.0, n)
    X = np.column_stack([np.interp(t, path[:, 2], path[:, 0]),
                         np.interp(t, path[:, 2], path[:, 1]), t])
    y = np.sin(X[:, 0] / 80.0) * np.cos(X[:, 1] / 90.0)
    length = float(np.sum(np.hypot(*np.diff(path[:, :2], axis=0).T)))
    return SurveyState(
        x=float(X[-1, 0]), y=float(X[-1, 1]), t=50.0, samples_X=X, samples_y=y,
        path_length=length, remaining_distance=float("inf"), t_max=100.0,
        bounds=(0.0, 500.0, 0.0, 500.0),
    )


def main() -> int:
    """Run the benchmark and print the table; exit 1 if an along_legs median misses 10 s."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[21, 500], help="past readings")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=1, help="BLAS/torch threads (default 1)")
    p.add_argument("--sample-interval", type=float, default=1.0,
                   help="time between readings of along_legs [time units]")
    p.add_argument("--max-wall-time", type=float, default=None,
                   help="tree wall-time cap [s] (default: the packaged one)")
    args = p.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.planning.config import load_planner_config
    from stipp_planner.planning.planners import TreePlanner

    base = load_planner_config()
    if args.max_wall_time is not None:
        base = base.replace(max_wall_time=args.max_wall_time)
    configs = {"nodes": base,
               "along_legs": base.replace(sensing="along_legs",
                                          sample_interval=args.sample_interval)}
    grid = QueryGrid.regular(bounds=(0.0, 500.0, 0.0, 500.0), t_range=(0.0, base.t_max),
                             nx=base.grid_nx, ny=base.grid_ny, nt=base.grid_nt)
    print(f"IIG-ST replanning call: m = {grid.points().shape[0]} query points, t = 50, horizon "
          f"{base.planning_horizon:g}, max_iterations {base.max_iterations}, max_wall_time "
          f"{base.max_wall_time:g} s, batch_size {base.batch_size}, along_legs "
          f"sample_interval {args.sample_interval:g} ({configs['along_legs'].readings_per_leg} "
          f"readings per edge), threads {args.threads}, repeats {args.repeats}")
    print(f"{'n':>5} {'mode':>10} {'median[s]':>9} {'min[s]':>7} {'max[s]':>7} "
          f"{'nodes':>6} {'iters':>5} {'pruned':>6} {'readings':>8} {'gain':>7}  stop reasons")
    ok = True
    for n in args.n:
        state = survey_state(n)
        planners = {mode: TreePlanner("IIG-ST", cfg.hyperparameters(), cfg,
                                      np.random.default_rng(0), grid=grid)
                    for mode, cfg in configs.items()}
        rows: dict[str, dict[str, list]] = {
            m: {"t": [], "nodes": [], "iters": [], "pruned": [], "readings": [], "gain": [],
                "stop": []} for m in configs}

        def call(mode: str, seed: int, keep: bool = True,
                 planners: dict = planners, rows: dict = rows, state: object = state) -> None:
            planner = planners[mode]
            planner.rng = np.random.default_rng(seed)
            tic = time.perf_counter()
            planner.plan(state)
            wall = time.perf_counter() - tic
            if keep:
                r = rows[mode]
                r["t"].append(wall)
                r["nodes"].append(planner.last_report.tree_size)
                r["iters"].append(planner.last_report.iterations)
                r["pruned"].append(planner.last_report.pruned)
                r["readings"].append(planner.last_tree.readings)
                r["gain"].append(planner.last_report.gain)
                r["stop"].append(planner.last_report.stop_reason)

        for mode in configs:  # warm-up (imports, grid buffers); not timed
            call(mode, 999, keep=False)
        for rep in range(args.repeats):
            order = list(configs) if rep % 2 == 0 else list(configs)[::-1]
            for mode in order:
                call(mode, rep)
        med = statistics.median
        for mode, r in rows.items():
            print(f"{n:>5} {mode:>10} {med(r['t']):9.3f} {min(r['t']):7.3f} {max(r['t']):7.3f} "
                  f"{med(r['nodes']):6.0f} {med(r['iters']):5.0f} {med(r['pruned']):6.0f} "
                  f"{med(r['readings']):8.0f} {med(r['gain']):7.2f}  "
                  f"{dict(Counter(r['stop']))}")
        legs, nodes = rows["along_legs"], rows["nodes"]
        print(f"{n:>5} ratio along_legs / nodes: wall {med(legs['t']) / med(nodes['t']):.2f}, "
              f"nodes {med(legs['nodes']) / med(nodes['nodes']):.2f}, readings "
              f"{med(legs['readings']) / med(nodes['readings']):.2f}")
        met = med(legs["t"]) <= TARGET_S
        ok &= met
        print(f"{n:>5} target along_legs median <= {TARGET_S:g} s: {'met' if met else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
