"""Benchmark: growing real IIG-ST trees at the paper's grid, per node inside the tree.

Booth & Carpin, Sec. "Informative Planning" and Algorithm 1: IIG-ST grows a space-time tree in
every replanning interval, and its value rests on how large a tree that is. This script grows
real trees (:func:`~stipp_planner.planning.iig_tree.grow_tree` with
:class:`~stipp_planner.gp.information.InformationModel`) on the 25 x 25 x 50 grid
(m = 31,250) for n = 21 past observations (the paper's survey size) and n = 100, to 500, 2,000
and 8,000 nodes (``max_nodes``; no iteration, wall-time or variance stop), and reports, all in
one run and side by side:

- **in-tree**: wall time per node of the tree (everything: sampling, steering, near sets,
  the batched model calls, bookkeeping), nodes per second, the median wall time of a
  replanning call that grows 2,000 nodes;
- **batched** (label): the same model's per-candidate cost for 64 candidates of the root in one
  call (``model.gains``), the figure the information-gain benchmark reports, and the ratio
  in-tree / batched;
- **LOVE**: the same tree settings on the LOVE float32 backend (a smaller tree, said in the
  output), per node, and the exact / LOVE ratio;
- the RSS the 8,000-node tree adds, and the largest relative error of tree-node gains against
  the dense float64 reference (``stipp_planner.gp.reference``).

Trees grow with branch-and-bound pruning off: with it on, the bound prunes most candidates once
a good branch exists and the tree stops growing (the paper-settings call is
``bench_planner.py``); a row with pruning on reports candidates evaluated per node. The
instruction set the compiled kernel was built for is printed. The machine is shared: quote
medians and ratios.

Each tree's time is also split (:class:`kernel_clock.KernelClock`) into the compiled kernel's
calls and everything outside them, so the output says how far the in-tree cost could fall
without touching the kernel. Issue 12's targets hold at the paper's prior (30, 20) unless it
names another; the (100, 100) rows are reported beside them.

Measured (``--reps 3``, AVX-512 build, three runs, load average 0.6-1.2, 2026-12-21, in a slow
phase of this shared machine): 2,000-node call 0.28-0.32 s at n = 21, (30, 20) (target 0.5 s:
met), 0.39-0.44 s at n = 100 (target 1.0 s: met); in-tree / batched 1.9-2.5 and 1.7-2.1 (target
1.5: missed), of which the compiled kernel alone is 0.98-1.27x and 1.05-1.32x the batched figure
and everything outside it 65-77 and 79-83 us per node; at (100, 100) 3.1-3.9 and 2.4-2.8 (kernel
alone 1.39-1.75x and 1.22-1.48x); exact / LOVE at n = 100 343-413x (target 250x: met) and
454-489x (target 400x: met); 8,000 nodes +331-346 MB; gains within 6.8e-15 of the dense
reference. (Three runs of the code before this session's changes to the gains' set-up, taken
earlier the same evening in a faster phase: ratios 1.7-2.4 and 1.7-2.0, kernel alone 0.87-1.13x
and 1.05-1.20x, outside 57-70 and 63-81 us per node.) So at (30, 20) the kernel inside a real
tree costs about what it costs batched (a tree's parents are recent and still in the last-level
cache, unlike ``bench_tree_kernel.py``'s pool beyond it); the target is missed by the Python,
numpy and torch work outside it (the tree's sampling, near sets and bookkeeping, the model's
per-call set-up, node stores and states), which would have to fall to about half the batched
figure.

Usage: ``tools/run.sh python benchmarks/bench_tree_growth.py [--quick] [--json PATH]
[--batch-size 16] [--reps 3] [--threads 1]``
"""

from __future__ import annotations

import sys

from blas_threads import pin_blas_threads
from host import load_average, rss_mb
from kernel_clock import KernelClock

# Thread counts must be fixed before numpy / torch load their BLAS.
pin_blas_threads(sys.argv[1:])

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

BOUNDS = (0.0, 500.0, 0.0, 500.0)
T_NOW, HORIZON = 50.0, 30.0
#: Targets of issue 12 (this 2-core machine).
TARGET_OVERHEAD, TARGET_CALL = 1.5, {21: 0.5, 100: 1.0}
TARGET_LOVE = {(30.0, 20.0): 250.0, (100.0, 100.0): 400.0}
TARGET_RSS_MB, TARGET_ERR = 1024.0, 1e-9


def _observations(n: int, seed: int) -> np.ndarray:
    """``n`` samples along a random path at 20 map units per time unit, t in [0, 50]."""
    rng = np.random.default_rng(seed)
    ts = np.linspace(0.0, T_NOW, n)
    pos = np.array([250.0, 250.0])
    pts = [[*pos, ts[0]]]
    for k in range(1, n):
        step = min(100.0, 20.0 * (ts[k] - ts[k - 1]) * 5.0)
        heading = rng.uniform(0, 2 * np.pi)
        pos = np.clip(pos + rng.uniform(0.4, 1.0) * step * np.array([np.cos(heading),
                                                                       np.sin(heading)]),
                      0.0, 500.0)
        pts.append([*pos, ts[k]])
    return np.asarray(pts)


def _grow(model, obs: np.ndarray, nodes: int, seed: int, batch: int,  # noqa: ANN001
          pruning: bool = False, iterations: int = 10**9):  # noqa: ANN202
    from stipp_planner.planning.iig_tree import TreeSettings, grow_tree

    settings = TreeSettings(max_iterations=iterations, max_wall_time=1e6,
                            variance_threshold=None, pruning=pruning, max_nodes=nodes,
                            batch_size=batch)
    tic = time.perf_counter()
    tree = grow_tree(model, (obs[-1, 0], obs[-1, 1], T_NOW), bounds=BOUNDS,
                     t_end=T_NOW + HORIZON, rng=np.random.default_rng(seed), settings=settings)
    return tree, time.perf_counter() - tic


def _batched_us(model, seed: int, reps: int) -> float:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    cand = np.column_stack([rng.uniform(0, 500, 64), rng.uniform(0, 500, 64),
                            rng.uniform(T_NOW + 5, T_NOW + HORIZON, 64)])
    model.gains(model.root(), cand)  # warm
    ts = []
    for _ in range(reps):
        tic = time.perf_counter()
        model.gains(model.root(), cand)
        ts.append(time.perf_counter() - tic)
    return statistics.median(ts) / 64 * 1e6


def _max_error(hyper, obs: np.ndarray, grid, tree, picks: int = 4) -> float:  # noqa: ANN001
    from stipp_planner.gp.reference import dense_information_gain

    pts = grid.points()
    worst = 0.0
    deep = np.argsort(-np.asarray([len(tree.path_to(i)) for i in range(tree.size)]))
    for node in deep[:picks]:
        branch = tree.xyt[tree.path_to(int(node))[1:]]
        ref = dense_information_gain(hyper, obs, branch, pts)
        worst = max(worst, abs(float(tree.information[node]) - ref) / abs(ref))
    return worst


def run_pair(n: int, ls: float, lt: float, args: argparse.Namespace, grid) -> dict:  # noqa: ANN001
    """Every figure of one (n, l_s, l_t)."""
    from stipp_planner.gp.hyperparameters import GPHyperparameters
    from stipp_planner.gp.information import InformationModel, VariancePool

    hyper = GPHyperparameters(ls, lt)
    obs = _observations(n, seed=n)
    full = (ls, lt) == (30.0, 20.0)
    sizes = [500, 2000] + ([8000] if full and not args.quick else [])
    reps = 1 if args.quick else args.reps
    model = InformationModel(hyper, obs, grid)
    # 20 calls of 64 candidates (a few ms each): a median of 3 moved by up to 1.7x between
    # runs on this shared machine, and the in-tree ratio with it.
    batched = _batched_us(model, 1, max(20, reps))
    out: dict = {"kernel": model.kernel, "time_rank": model.time_rank}
    walls: dict[int, list[float]] = {s: [] for s in sizes}
    trees = {}
    # As the planner does (TreePlanner.plan): one pool of grid buffers per tree size across
    # the repetitions, each tree released after its call, so a repetition after the first
    # reuses the pages of the last (the planner's second and later replanning calls). The
    # 8,000-node tree grows once, on a fresh pool: its RSS is what such a tree adds.
    pools = {size: VariancePool(grid.nt, grid.n_spatial) for size in sizes}
    faults: dict[int, list[int]] = {s: [] for s in sizes}
    # Each tree's time inside the compiled kernel (what no change outside it can remove).
    kernel_s: dict[int, list[float]] = {s: [] for s in sizes}
    clock = KernelClock()
    for rep in range(reps):
        for size in sizes:
            if size == 8000 and rep > 0:
                continue
            gc.collect()
            m = InformationModel(hyper, obs, grid, variance_pool=pools[size])
            rss0 = rss_mb()
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            with clock:
                clock.reset()
                tree, wall = _grow(m, obs, size, seed=rep, batch=args.batch_size)
            kernel_s[size].append(clock.seconds)
            faults[size].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
            if size == 8000:
                out["rss_8000_mb"] = rss_mb() - rss0
                out["cached_8000"] = m.n_cached
            walls[size].append(wall)
            tree.release(m)
            trees[size] = (tree, m)
            if tree.size != size:
                print(f"  note: the {size}-node tree stopped at {tree.size} ({tree.stop_reason})")
    out["page_faults_2000"] = faults[2000]
    del pools
    for size in sizes:
        tree, _ = trees[size]
        w = statistics.median(walls[size])
        out[f"per_node_us_{size}"] = w / tree.size * 1e6
        out[f"evaluated_{size}"] = tree.evaluated
        out[f"nodes_per_s_{size}"] = tree.size / w
    out["per_node_us"] = out["per_node_us_2000"]
    out["call_2000_s"] = statistics.median(walls[2000])
    out["call_2000_walls_s"] = walls[2000]  # in order: the first call faults in its pages
    out["batched_us"] = batched
    out["overhead_ratio"] = out["per_node_us"] / batched
    # The kernel's share of the same trees (median over the repetitions, like the wall time).
    out["kernel_per_node_us"] = statistics.median(kernel_s[2000]) / trees[2000][0].size * 1e6
    out["outside_per_node_us"] = out["per_node_us"] - out["kernel_per_node_us"]
    out["kernel_ratio"] = out["kernel_per_node_us"] / batched
    tree, m = trees[2000]
    out["max_rel_err"] = _max_error(hyper, obs, grid, tree)
    del trees
    gc.collect()
    # The LOVE backend on the same settings, a smaller tree.
    love_nodes = args.love_nodes
    love = InformationModel(hyper, obs, grid, backend="love", love_dtype="float32")
    _grow(love, obs, 3, seed=99, batch=args.batch_size)  # warm-up
    ltree, lwall = _grow(love, obs, love_nodes, seed=0, batch=args.batch_size)
    exact_small, ewall = _grow(InformationModel(hyper, obs, grid), obs, love_nodes, seed=0,
                               batch=args.batch_size)
    out["love_nodes"] = ltree.size
    out["love_per_node_ms"] = lwall / ltree.size * 1e3
    out["exact_small_per_node_us"] = ewall / exact_small.size * 1e6
    out["ratio_vs_love"] = out["love_per_node_ms"] * 1e3 / out["per_node_us"]
    out["ratio_vs_love_same_tree"] = out["love_per_node_ms"] * 1e3 / out[
        "exact_small_per_node_us"]
    if full:  # pruning on: how many candidates a node costs once branch and bound bites
        with clock:
            clock.reset()
            ptree, pwall = _grow(InformationModel(hyper, obs, grid), obs, 2000, seed=0,
                                 batch=args.batch_size, pruning=True, iterations=300)
        out["pruned_tree"] = {"nodes": ptree.size, "iterations": ptree.iterations,
                              "evaluated": ptree.evaluated, "pruned": ptree.pruned,
                              "wall_s": pwall, "per_node_us": pwall / ptree.size * 1e6,
                              "per_evaluated_us": pwall / max(ptree.evaluated, 1) * 1e6,
                              "kernel_per_evaluated_us":
                                  clock.seconds / max(clock.candidates, 1) * 1e6}
    if "rss_8000_mb" not in out:
        out["rss_8000_mb"] = None
    return out


KEYS = ("per_node_us", "batched_us", "overhead_ratio", "call_2000_s", "love_per_node_ms",
        "ratio_vs_love", "rss_8000_mb", "kernel_per_node_us", "outside_per_node_us",
        "kernel_ratio")


def main() -> int:
    """Run the benchmark, print the tables and the targets; exit 1 if a target is missed."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="no 8,000-node tree, one repetition")
    p.add_argument("--json", default=None, help="write the figures to this file")
    p.add_argument("--batch-size", type=int, default=16, help="tree iterations per model call")
    p.add_argument("--reps", type=int, default=3, help="repetitions (median)")
    p.add_argument("--love-nodes", type=int, default=None, help="LOVE tree size")
    p.add_argument("--threads", type=int, default=1, help="BLAS/torch threads (default 1)")
    p.add_argument("--ns", default="21,100", help="past-observation counts")
    args = p.parse_args()
    if args.love_nodes is None:
        args.love_nodes = 12 if args.quick else 40
    start = time.perf_counter()

    import torch

    torch.set_num_threads(args.threads)
    from stipp_planner.gp import native
    from stipp_planner.gp.grid import QueryGrid

    grid = QueryGrid.regular(bounds=BOUNDS, t_range=(0.0, 100.0), nx=25, ny=25, nt=50)
    print(f"IIG-ST tree growth, m = {grid.size}, horizon {HORIZON} from t = {T_NOW}, "
          f"batch_size {args.batch_size}, threads {args.threads}, pruning off unless said")
    print(f"information gain: {native.describe()}")
    print(f"kernel built for: {native.compiled_for() or 'none (torch operations)'}; "
          f"load average {load_average()}")
    results: dict[str, dict] = {}
    ok = True
    for n in [int(v) for v in args.ns.split(",")]:
        results[str(n)] = {}
        for ls, lt in ((30.0, 20.0), (100.0, 100.0)):
            r = run_pair(n, ls, lt, args, grid)
            sub = {k: r[k] for k in KEYS}
            if (ls, lt) == (30.0, 20.0):
                results[str(n)].update(sub)
            else:
                results[str(n)]["ls100_lt100"] = sub
            sizes = [s for s in (500, 2000, 8000) if f"per_node_us_{s}" in r]
            print(f"\nn = {n}, (l_s, l_t) = ({ls:g}, {lt:g}), {r['kernel']} kernel, "
                  f"time rank {r['time_rank']}")
            for s in sizes:
                print(f"  in-tree, {s:5d} nodes: {r[f'per_node_us_{s}']:8.1f} us/node, "
                      f"{r[f'nodes_per_s_{s}']:7.0f} nodes/s, "
                      f"{r[f'evaluated_{s}']} candidates evaluated")
            print(f"  replanning call of 2,000 nodes: median {r['call_2000_s']:.3f} s "
                  f"(calls on one buffer pool, as the planner's: "
                  + ", ".join(f"{w:.3f} s / {f} page faults"
                              for w, f in zip(r["call_2000_walls_s"], r["page_faults_2000"],
                                              strict=True)) + ")")
            print(f"  batched (64 candidates of the root per call): {r['batched_us']:.1f} us/"
                  f"candidate; in-tree / batched = {r['overhead_ratio']:.2f}")
            print(f"  of the 2,000-node tree's {r['per_node_us']:.1f} us/node: compiled kernel "
                  f"{r['kernel_per_node_us']:.1f} (alone {r['kernel_ratio']:.2f}x batched), "
                  f"outside it {r['outside_per_node_us']:.1f}")
            print(f"  LOVE float32 ({r['love_nodes']}-node tree): "
                  f"{r['love_per_node_ms']:.1f} ms/node; exact (2,000-node tree) / LOVE = "
                  f"{r['ratio_vs_love']:.0f}x; same {r['love_nodes']}-node tree exact "
                  f"{r['exact_small_per_node_us']:.0f} us/node, "
                  f"{r['ratio_vs_love_same_tree']:.0f}x")
            if r["rss_8000_mb"] is not None:
                print(f"  8,000-node tree: +{r['rss_8000_mb']:.0f} MB RSS "
                      f"({r['cached_8000']} node variances cached)")
            print(f"  gains vs dense float64 reference: max rel. error {r['max_rel_err']:.1e}")
            if "pruned_tree" in r:
                q = r["pruned_tree"]
                print(f"  pruning on (300 iterations): {q['nodes']} nodes, {q['evaluated']} "
                      f"candidates evaluated ({q['pruned']} pruned), {q['per_node_us']:.0f} "
                      f"us/node, {q['per_evaluated_us']:.0f} us/evaluated candidate "
                      f"({q['kernel_per_evaluated_us']:.0f} in the compiled kernel)")
            # Issue 12's targets hold at the paper's prior (30, 20) unless it says otherwise
            # (only exact / LOVE names (100, 100)); the other rows are reported, not judged.
            checks = [("gains <= 1e-9 of dense", r["max_rel_err"] <= TARGET_ERR)]
            if (ls, lt) == (30.0, 20.0):
                checks += [
                    ("in-tree <= 1.5x batched", r["overhead_ratio"] <= TARGET_OVERHEAD),
                    (f"2,000-node call <= {TARGET_CALL.get(n, 1.0)} s",
                     r["call_2000_s"] <= TARGET_CALL.get(n, 1.0)),
                ]
            if n == 100:
                checks.append((f"exact/LOVE >= {TARGET_LOVE[(ls, lt)]:g}x",
                               r["ratio_vs_love"] >= TARGET_LOVE[(ls, lt)]))
            if r["rss_8000_mb"] is not None:
                checks.append(("8,000 nodes add <= 1 GiB", r["rss_8000_mb"] <= TARGET_RSS_MB))
            for name, met in checks:
                ok &= met
                print(f"  target {name}: {'met' if met else 'MISSED'}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    print(f"\ntotal {time.perf_counter() - start:.1f} s; load average {load_average()} "
          "(shared machine)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
