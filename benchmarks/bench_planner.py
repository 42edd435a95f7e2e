"""Benchmark: wall time of one IIG-ST replanning call at paper settings, exact vs LOVE.

Booth & Carpin, Sec. "Experimental setting": a 25 x 25 x 50 query grid (m = 31,250), the
vehicle at t = 50 with the 11 samples of a typical mid-survey state (one every 5 time units
along a path of legs up to 100 map units), planning horizon and stopping rules from the
packaged defaults, except the tree budget: the packaged defaults stop at 120 iterations (about
160 nodes, one candidate per call before issue 12); here the tree grows to ``--max-nodes``
(default 2,000) with ``--batch-size`` iterations per model call (default 16), the iteration cap
lifted and the wall-time cap at the packaged 2 s. Each repetition runs the exact and the LOVE
backend back to back on the same state and seed (side by side; LOVE under the same caps, so
its wall-time cap binds), and the script reports medians, their ratio, tree sizes and stop
reasons. Target: exact median <= 0.5 s with >= 1,600 nodes (10x the packaged-budget tree).
``--max-nodes 0`` runs the packaged budget as is; ``--max-wall-time`` and
``--pruning/--no-pruning`` change those two settings (stated in the output). Per backend it
prints the tree's own wall time, the candidates the model evaluated per node and the nodes
pruned, which say why a tree stops short.

The exact calls' time inside the compiled kernel (:class:`kernel_clock.KernelClock`) is
printed with what it implies for the target: the kernel's cost per evaluated candidate times
the evaluations per node, for 1,600 nodes.

Why the target is not met at paper settings (issue 12; AVX-512 build, 2026-12-21,
``--repeats 3 --no-love``, six runs): branch and bound prunes about 90 % of the evaluated
candidates, more as the tree grows and its best branch improves, so at the 2 s cap the tree has
1,204-1,314 nodes that cost 9.2-11.8 evaluations each. The compiled kernel alone takes 52-77 us
per evaluated candidate there in four runs since it prefers the rank-19 time basis for this
11-sample state (79-84 in two runs before, the same session), so a pruned tree of 1,600 nodes
needs 0.98-1.14 s in the kernel alone (1.19-1.23 before), twice the 0.5 s target before any
Python. With ``--no-pruning`` (the one setting changed) the same call grows 2,000 nodes, one
evaluation each, in 0.25-0.33 s (three runs; 0.26-0.35 s before).

Usage: ``tools/run.sh python benchmarks/bench_planner.py [--repeats 7] [--threads 1]
[--max-nodes 2000] [--batch-size 16]``
"""

from __future__ import annotations

import argparse
import sys

from blas_threads import pin_blas_threads
from kernel_clock import KernelClock

# Thread counts must be fixed before numpy / torch load their BLAS.
pin_blas_threads(sys.argv[1:])

import statistics  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402


def mid_survey_state(seed: int = 0):  # noqa: ANN201 - SurveyState, imported lazily
    """Samples every 5 time units from t = 0 to 50 along a random path with legs <= 100."""
    from stipp_planner.planning.receding_horizon import SurveyState

    rng = np.random.default_rng(seed)
    pos = np.array([250.0, 250.0])
    pts = [[*pos, 0.0]]
    for k in range(1, 11):
        heading = rng.uniform(0, 2 * np.pi)
        step = rng.uniform(40.0, 100.0)
        pos = np.clip(pos + step * np.array([np.cos(heading), np.sin(heading)]), 0.0, 500.0)
        pts.append([*pos, 5.0 * k])
    X = np.asarray(pts)
    y = np.sin(X[:, 0] / 80.0) * np.cos(X[:, 1] / 90.0)
    length = float(np.sum(np.hypot(*np.diff(X[:, :2], axis=0).T)))
    return SurveyState(
        x=float(X[-1, 0]), y=float(X[-1, 1]), t=50.0, samples_X=X, samples_y=y,
        path_length=length, remaining_distance=float("inf"), t_max=100.0,
        bounds=(0.0, 500.0, 0.0, 500.0),
    )


def main() -> int:
    """Run the benchmark and print the table; exit 1 if the exact median misses 0.5 s."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--threads", type=int, default=1, help="BLAS/torch threads (default 1)")
    p.add_argument("--config", default=None, help="planner YAML (default: packaged defaults)")
    p.add_argument("--max-nodes", type=int, default=2000,
                   help="tree node budget (0: the packaged iteration budget)")
    p.add_argument("--batch-size", type=int, default=16, help="tree iterations per model call")
    p.add_argument("--max-wall-time", type=float, default=None,
                   help="wall-time cap of the tree [s] (default: the packaged one)")
    p.add_argument("--pruning", action=argparse.BooleanOptionalAction, default=None,
                   help="branch-and-bound pruning (default: the packaged setting, on)")
    p.add_argument("--love", action=argparse.BooleanOptionalAction, default=True,
                   help="also run the LOVE backend")
    args = p.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.planning.config import load_planner_config
    from stipp_planner.planning.planners import TreePlanner

    base = load_planner_config(args.config)
    if args.max_nodes > 0:
        base = base.replace(max_nodes=args.max_nodes, max_iterations=10**8,
                            batch_size=args.batch_size)
    if args.max_wall_time is not None:
        base = base.replace(max_wall_time=args.max_wall_time)
    if args.pruning is not None:
        base = base.replace(pruning=args.pruning)
    state = mid_survey_state()
    grid = QueryGrid.regular(bounds=state.bounds, t_range=(0.0, base.t_max),
                             nx=base.grid_nx, ny=base.grid_ny, nt=base.grid_nt)
    m = grid.points().shape[0]
    # "love" runs under the same caps as exact (its wall-time cap binds).
    backends = ("exact", "love") if args.love else ("exact",)
    times: dict[str, list[float]] = {b: [] for b in backends}
    sizes: dict[str, list[int]] = {b: [] for b in backends}
    reasons: dict[str, Counter[str]] = {b: Counter() for b in backends}
    gains: dict[str, list[float]] = {b: [] for b in backends}
    # Why a tree stops short: candidates the model evaluated, nodes pruned, tree wall time.
    evaluated: dict[str, list[int]] = {b: [] for b in backends}
    pruned: dict[str, list[int]] = {b: [] for b in backends}
    tree_s: dict[str, list[float]] = {b: [] for b in backends}
    # The exact calls' time inside the compiled kernel, and the candidates it evaluated.
    kernel_s: list[float] = []
    kernel_cands: list[int] = []
    clock = KernelClock()

    # One planner per backend for all calls, as the planner node keeps one: from its second
    # call on, a tree reuses the grid buffers of the last one (a fresh planner per call
    # faulted in 250 kB of new pages per node every call, as a process's first call does).
    planners = {
        b: TreePlanner("IIG-ST", base.replace(backend=b).hyperparameters(),
                       base.replace(backend=b), np.random.default_rng(0), grid=grid)
        for b in backends
    }

    def call(backend: str, seed: int) -> None:
        planner = planners[backend]
        planner.rng = np.random.default_rng(seed)
        with clock:
            clock.reset()
            tic = time.perf_counter()
            planner.plan(state)
            times[backend].append(time.perf_counter() - tic)
        if backend == "exact":
            kernel_s.append(clock.seconds)
            kernel_cands.append(clock.candidates)
        rep = planner.last_report
        sizes[backend].append(int(rep.tree_size))
        reasons[backend][str(rep.stop_reason)] += 1
        gains[backend].append(float(rep.gain))
        evaluated[backend].append(int(planner.last_tree.evaluated))
        pruned[backend].append(int(rep.pruned))
        tree_s[backend].append(float(rep.tree_wall_time))

    for b in backends:  # warm-up (imports, caches, the planner's grid buffers); not timed
        call(b, 999)
        for d in (times, sizes, gains, evaluated, pruned, tree_s):
            d[b].clear()
        reasons[b].clear()
    kernel_s.clear()
    kernel_cands.clear()
    for rep in range(args.repeats):
        order = backends if rep % 2 == 0 else backends[::-1]  # alternate to cancel drift
        for b in order:
            call(b, rep)

    print(f"IIG-ST replanning call: m = {m} query points, {state.samples_y.size} observations, "
          f"t = {state.t}, horizon {base.planning_horizon}, max_iterations "
          f"{base.max_iterations}, max_nodes {base.max_nodes}, batch_size {base.batch_size}, "
          f"max_wall_time {base.max_wall_time:g} s, pruning {'on' if base.pruning else 'off'}, "
          f"threads {args.threads}, repeats {args.repeats}")
    print(f"{'backend':>10} {'median[s]':>10} {'min[s]':>8} {'max[s]':>8} {'nodes(med)':>10} "
          f"{'gain(med)':>10}  stop reasons")
    for b in backends:
        print(f"{b:>10} {statistics.median(times[b]):10.3f} {min(times[b]):8.3f} "
              f"{max(times[b]):8.3f} {statistics.median(sizes[b]):10.0f} "
              f"{statistics.median(gains[b]):10.3f}  {dict(reasons[b])}")
    for b in backends:
        med = statistics.median
        print(f"{b:>10} tree growth median {med(tree_s[b]):.3f} s (the rest of the call: path "
              f"selection, model set-up); candidates evaluated {med(evaluated[b]):.0f} "
              f"({med(evaluated[b]) / max(med(sizes[b]), 1):.1f} per node), pruned "
              f"{med(pruned[b]):.0f}")
    med = statistics.median
    per_eval = med(kernel_s) / max(med(kernel_cands), 1)
    evals_per_node = med(evaluated["exact"]) / max(med(sizes["exact"]), 1)
    print(f"     exact compiled kernel alone: median {med(kernel_s):.3f} s per call, "
          f"{per_eval * 1e6:.0f} us per evaluated candidate; at that cost and "
          f"{evals_per_node:.1f} evaluations per node, 1,600 nodes take >= "
          f"{1600 * evals_per_node * per_eval:.2f} s in the kernel alone")
    for b in backends[1:]:
        ratio = statistics.median(times[b]) / statistics.median(times["exact"])
        print(f"median ratio {b} / exact = {ratio:.2f}")
    ok = statistics.median(times["exact"]) <= 0.5
    print(f"target median <= 0.5 s (exact): {'met' if ok else 'MISSED'}")
    if args.max_nodes > 0:
        big = statistics.median(sizes["exact"]) >= 1600
        print(f"target >= 1,600 nodes (exact): {'met' if big else 'MISSED'}")
        ok &= big
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
