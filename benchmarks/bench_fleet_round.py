"""Benchmark: wall time of one fleet replanning round, N = 4 coordinated IIG-ST planners.

Multi-robot extension of Booth & Carpin (issue 17, "Speed"): four vehicles on the paper's
500 x 500 domain, 25 x 25 x 50 query grid, at t = 50 with 11 samples each along random paths
(44 in the shared map), each holding the plan it made at the previous instant; one round is all
four planners in order (sequential greedy coordination, each conditioning on the others' plans
as pending observations, 25 map units of separation), timed by
:func:`~stipp_planner.simulation.fleet.plan_round`, the function the fleet survey runs.

Settings (the wall-time cap is lifted so the tree budget, not the load, sets the work):

* ``today``: the packaged defaults' tree budget (``max_iterations``, one candidate per call);
* ``2000 nodes``: ``max_nodes = 2000`` with the iteration cap lifted, ``batch_size`` from
  ``--batch-size`` and branch-and-bound pruning off. With pruning on, the bound prunes most
  candidates once a good branch exists and a tree stops growing well short of 2,000 nodes
  (it then runs on until the lifted iteration cap: hours), so, as in ``bench_tree_growth.py``,
  the trees grow to their node count with every candidate evaluated. The sizes reached are
  printed; a tree short of 2,000 nodes is reported.

Target: a round <= 4 s at 2,000-node trees on this 2-core machine. Prints medians, the target
and the ratio.

Usage: ``tools/run.sh python benchmarks/bench_fleet_round.py [--repeats 3] [--threads 1]
[--batch-size 16]``
"""

from __future__ import annotations

import argparse
import sys

from blas_threads import pin_blas_threads

# Thread counts must be fixed before numpy / torch load their BLAS.
pin_blas_threads(sys.argv[1:])

import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

N_ROBOTS = 4
TARGET_S = 4.0
SEPARATION = 25.0


def fleet_states(seed: int = 0):  # noqa: ANN201 - list[SurveyState], imported lazily
    """Four vehicles from the circle starts, 11 samples each (t = 0..50), one shared map."""
    from stipp_planner.planning.receding_horizon import SurveyState
    from stipp_planner.simulation.fleet import circle_starts

    bounds = (0.0, 500.0, 0.0, 500.0)
    rng = np.random.default_rng(seed)
    tracks = []
    for x0, y0 in circle_starts(bounds, N_ROBOTS):
        pos = np.array([x0, y0])
        pts = [[*pos, 0.0]]
        for k in range(1, 11):
            h = rng.uniform(0, 2 * np.pi)
            pos = np.clip(pos + rng.uniform(40.0, 100.0) * np.array([np.cos(h), np.sin(h)]),
                          0.0, 500.0)
            pts.append([*pos, 5.0 * k])
        tracks.append(np.asarray(pts))
    X = np.vstack(tracks)  # noqa: N806
    y = np.sin(X[:, 0] / 80.0) * np.cos(X[:, 1] / 90.0)
    states = []
    for tr in tracks:
        length = float(np.sum(np.hypot(*np.diff(tr[:, :2], axis=0).T)))
        states.append(SurveyState(
            x=float(tr[-1, 0]), y=float(tr[-1, 1]), t=50.0, samples_X=X, samples_y=y,
            path_length=length, remaining_distance=float("inf"), t_max=100.0, bounds=bounds))
    return states


def main() -> int:
    """Run the benchmark; exit 1 if the 2,000-node round misses the target (when it ran)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=1, help="BLAS/torch threads (default 1)")
    p.add_argument("--batch-size", type=int, default=16,
                   help="batch_size of the 2,000-node row (default 16, as bench_tree_growth)")
    p.add_argument("--config", default=None, help="planner YAML (default: packaged defaults)")
    args = p.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.planning.config import PlannerConfig, load_planner_config
    from stipp_planner.planning.planners import TreePlanner
    from stipp_planner.simulation.fleet import plan_round

    base = load_planner_config(args.config).replace(max_wall_time=1e6)
    settings: dict[str, PlannerConfig] = {"today": base}
    settings["2000 nodes"] = base.replace(max_nodes=2000, max_iterations=10**6,
                                          batch_size=args.batch_size, pruning=False)
    states = fleet_states()
    grid = QueryGrid.regular(bounds=states[0].bounds, t_range=(0.0, base.t_max),
                             nx=base.grid_nx, ny=base.grid_ny, nt=base.grid_nt)

    def one_round(cfg: PlannerConfig, seed: int) -> tuple[float, list[int]]:
        planners = [TreePlanner("IIG-ST", cfg.hyperparameters(), cfg,
                                np.random.default_rng([seed, i]), grid=grid)
                    for i in range(N_ROBOTS)]
        # The previous instant's plans: an uncoordinated round, not timed.
        plans = [np.zeros((0, 3)) for _ in range(N_ROBOTS)]
        plan_round(planners, states, plans, cfg.max_speed, coordination="independent")
        tic = time.perf_counter()
        recs = plan_round(planners, states, plans, cfg.max_speed, coordination="sequential",
                          min_separation=SEPARATION)
        wall = time.perf_counter() - tic
        return wall, [int(r.report.tree_size) for r in recs if r is not None]

    print(f"fleet round: N = {N_ROBOTS}, m = {grid.size} query points, "
          f"{states[0].samples_y.size} shared samples, t = 50, threads {args.threads}, "
          f"repeats {args.repeats} (+1 warm-up), wall-time cap lifted", flush=True)
    print(f"{'setting':>11} {'median[s]':>10} {'min[s]':>8} {'max[s]':>8} "
          f"{'nodes per tree (median round)':>30}")
    medians: dict[str, float] = {}
    for name, cfg in settings.items():
        one_round(cfg, 999)  # warm-up (imports, compiled kernel, caches)
        runs = [one_round(cfg, r) for r in range(args.repeats)]
        walls = [w for w, _ in runs]
        med = statistics.median(walls)
        medians[name] = med
        sizes = runs[walls.index(sorted(walls)[len(walls) // 2])][1]
        label = name if name != "today" else f"today({cfg.max_iterations} it)"
        print(f"{label:>11} {med:10.3f} {min(walls):8.3f} {max(walls):8.3f} "
              f"{str(sizes):>30}", flush=True)
        if name == "2000 nodes" and any(size != 2000 for _, sz in runs for size in sz):
            print(f"  note: trees short of 2,000 nodes: {[sz for _, sz in runs]}", flush=True)
    for name, med in medians.items():
        print(f"{name}: median round {med:.3f} s, target <= {TARGET_S:g} s, "
              f"ratio {med / TARGET_S:.2f}")
    ok = medians["2000 nodes"] <= TARGET_S
    print(f"target round <= {TARGET_S:g} s at 2,000 nodes: {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
