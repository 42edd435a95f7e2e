"""Benchmark: information gain per candidate, exact batched Kronecker path vs GPyTorch LOVE.

These are **batched** figures (``--candidates`` per model call, 64 by default) or, with
``--candidates 1``, **single-candidate** ones; what the planner pays per node *inside a growing
tree* is measured by ``benchmarks/bench_tree_growth.py`` (quote that one first).

Booth & Carpin, Methods E and Algorithm 1: IIG-ST evaluates eq. 10 (sum over the 25 x 25 x 50 =
31,250 query points of the marginal log-variance reduction) for every candidate node; the paper
used GPyTorch's LOVE on a CPU. This script measures, side by side in one run and interleaved
repetition by repetition (so both see the same machine load; within a repetition each method
runs twice and its second call is timed, so it does not pay for refilling the caches the other
method just evicted: a planner calls one method back to back):

- exact: ``InformationModel(backend="exact").gains(root, candidates)`` on a batch of candidates
  (rank-one Kronecker updates, float64), time per candidate, with the compiled kernel
  (``stipp_planner.gp.native``, the default when it is built) and, as a second column, with the
  torch-operations fallback (``kernel="torch"``);
- LOVE: ``InformationModel(backend="love")``: per candidate ``set_train_data(X + z)`` then a
  ``fast_pred_var`` prediction at all grid points, in float32 (GPyTorch's default, the paper's
  setting) and float64. LOVE runs in the fixed form that computes only the diagonal of the
  test-test prior covariance (see ``stipp_planner.gp.gpytorch_model``); stock GPyTorch builds the
  31,250 x 31,250 matrix (11.8 GB) and is not measurable here;
- the maximum relative error of each against a dense float64 reference (full Gram matrix and
  full cross-covariance, ``stipp_planner.gp.reference``);
- the memory of a 2,000-node tree at m = 31,250.

Run from the workspace root (``--quick`` for a subset):

    PYTHONPATH=src/stipp_msgs:src/stipp_planner python benchmarks/bench_information_gain.py
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np
import torch
from host import load_average, rss_mb
from threadpoolctl import threadpool_limits

from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain

BOUNDS = (0.0, 500.0, 0.0, 500.0)
T_RANGE = (0.0, 100.0)
TARGET_US, TARGET_RATIO, TARGET_ERR = 120.0, 400.0, 1e-9


def _observations(rng: np.random.Generator, n: int, t: tuple[float, float]) -> np.ndarray:
    return np.column_stack(
        [rng.uniform(0, 500, n), rng.uniform(0, 500, n), rng.uniform(t[0], t[1], n)]
    )


def _time(fn) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_case(
    n: int, ls: float, lt: float, grid: QueryGrid, args: argparse.Namespace, seed: int
) -> dict:
    """Measure one (n, l_s, l_t) configuration."""
    rng = np.random.default_rng(seed)
    # Matern-3/2 in space, RBF (or --temporal-kernel) in time, outputscale 1, noise 0.01
    hyper = GPHyperparameters(ls, lt, temporal_kernel=args.temporal_kernel)
    past = _observations(rng, n, (0.0, 50.0))
    cand = _observations(rng, args.candidates, (50.0, 100.0))
    # At most one reference candidate per candidate: with --candidates 1 the LOVE loop would
    # index past the batch (it crashed with IndexError at the default --reference 3).
    n_ref = max(1, min(args.reference, args.candidates))
    points = grid.points()
    ref = np.array([dense_information_gain(hyper, past, cand[i : i + 1], points)
                    for i in range(n_ref)])

    t_setup = time.perf_counter()
    kw = {} if args.workers is None else {"workers": args.workers}
    exact = InformationModel(hyper, past, grid, **kw)
    t_setup = time.perf_counter() - t_setup
    root = exact.root()
    fallback = InformationModel(hyper, past, grid, kernel="torch", **kw)
    root_fb = fallback.root()
    loves = {dt: InformationModel(hyper, past, grid, backend="love", love_dtype=dt)
             for dt in args.love_dtypes}
    for _ in range(3):  # warm-up: allocator, MKL/OpenMP thread pools, caches
        exact.gains(root, cand)
        fallback.gains(root_fb, cand)
    for model in loves.values():
        model.gains(model.root(), cand[:1])

    t_exact: list[float] = []
    t_fallback: list[float] = []
    t_love: dict[str, list[float]] = {dt: [] for dt in loves}
    g_love: dict[str, np.ndarray] = {dt: np.zeros(n_ref) for dt in loves}
    def warm_time(fn):  # noqa: ANN001, ANN202
        fn()
        t0 = time.perf_counter()
        out = fn()
        return time.perf_counter() - t0, out

    for rep in range(args.reps):
        t_exact.append(warm_time(lambda: exact.gains(root, cand))[0] / cand.shape[0])
        t_fallback.append(warm_time(lambda: fallback.gains(root_fb, cand))[0] / cand.shape[0])
        j = rep % n_ref
        for dt, model in loves.items():
            r = model.root()
            dt_s, g = warm_time(lambda: model.gains(r, cand[j : j + 1]))  # noqa: B023
            t_love[dt].append(dt_s)
            g_love[dt][j] = g[0]
    g_exact = exact.gains(root, cand[:n_ref])
    g_fallback = fallback.gains(root_fb, cand[:n_ref])
    out = {
        "n": n, "ls": ls, "lt": lt, "rank": exact.time_rank, "setup_ms": 1e3 * t_setup,
        "kernel": exact.kernel,
        "exact_us": 1e6 * statistics.median(t_exact),
        "torch_us": 1e6 * statistics.median(t_fallback),
        "err_exact": float(np.max(np.abs(g_exact - ref) / np.abs(ref))),
        "err_torch": float(np.max(np.abs(g_fallback - ref) / np.abs(ref))),
    }
    for dt in loves:
        out[f"love_{dt}_ms"] = 1e3 * statistics.median(t_love[dt])
        out[f"err_{dt}"] = float(np.max(np.abs(g_love[dt] - ref) / np.abs(ref)))
    return out


def tree_memory(grid: QueryGrid, nodes: int, seed: int) -> dict:
    """Grow a random tree of ``nodes`` nodes one extend at a time and measure its memory."""
    rng = np.random.default_rng(seed)
    hyper = GPHyperparameters(30.0, 20.0)
    past = _observations(rng, 100, (0.0, 50.0))
    model = InformationModel(hyper, past, grid)
    model.gains(model.root(), past[:2])  # allocate the fixed buffers before the baseline
    rss0 = rss_mb()
    states = [model.root()]
    t0 = time.perf_counter()
    while len(states) < nodes:
        parent = states[int(rng.integers(len(states)))]
        t = min(100.0, 50.0 + 5.0 * (parent.depth + 1))
        z = np.array([[rng.uniform(0, 500), rng.uniform(0, 500), t]])
        states.extend(model.extend(parent, z))
    t_grow = time.perf_counter() - t0
    rss1 = rss_mb()
    evicted = next(s for s in reversed(states[:200]) if s.depth >= 3)
    t_re = _time(lambda: model.variance(evicted))
    return {"nodes": len(states), "rss_mb": rss1 - rss0, "rss_total_mb": rss1,
            "cache_mb": model.cache_nbytes / 2**20, "cached": model.n_cached,
            "grow_ms_per_node": 1e3 * t_grow / len(states),
            "recompute_ms": 1e3 * t_re, "depth": max(s.depth for s in states)}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="n in {20, 100}, two (ls, lt) pairs")
    p.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    p.add_argument("--workers", type=int, default=None,
                   help="exact path: single-threaded worker threads instead of intra-op threads")
    p.add_argument("--candidates", type=int, default=64, help="candidates per exact batch call")
    p.add_argument("--reps", type=int, default=None, help="interleaved repetitions")
    p.add_argument("--reference", type=int, default=3, help="candidates checked vs dense")
    p.add_argument("--love-dtypes", default="float32,float64")
    p.add_argument("--ns", default=None,
                   help="comma-separated n values (default 20,50,100,200; --quick 20,100)")
    p.add_argument("--pairs", default=None,
                   help="comma-separated ls:lt pairs (default the four of the target)")
    p.add_argument("--temporal-kernel", choices=("rbf", "matern"), default="rbf",
                   help="time kernel (matern: full time rank, the kernel's chunked form)")
    p.add_argument("--tree-nodes", type=int, default=2000)
    p.add_argument("--tree-only", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.tree_only:  # child process: a clean RSS baseline for the tree measurement
        torch.set_num_threads(args.threads)
        grid = QueryGrid.regular(BOUNDS, T_RANGE, nx=25, ny=25, nt=50)
        print(json.dumps(tree_memory(grid, args.tree_nodes, seed=99)))
        return 0
    args.love_dtypes = [d for d in args.love_dtypes.split(",") if d]
    if args.reps is None:
        args.reps = 9 if args.quick else 12
    ns = (20, 100) if args.quick else (20, 50, 100, 200)
    if args.ns:
        ns = tuple(int(v) for v in args.ns.split(",") if v)
    pairs = ((30.0, 20.0), (100.0, 100.0)) if args.quick else (
        (30.0, 20.0), (30.0, 100.0), (100.0, 20.0), (100.0, 100.0))
    if args.pairs:
        pairs = tuple(tuple(float(v) for v in pair.split(":")) for pair in args.pairs.split(","))

    torch.set_num_threads(args.threads)
    grid = QueryGrid.regular(BOUNDS, T_RANGE, nx=25, ny=25, nt=50)
    print(f"# information gain per candidate, m = {grid.size} query points "
          f"({grid.ny} x {grid.nx} x {grid.nt}), Matern-3/2 x {args.temporal_kernel}, "
          "noise 0.01")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cpus; "
          f"python {platform.python_version()}, torch {torch.__version__}, numpy {np.__version__}")
    print(f"# threads: torch intra-op {torch.get_num_threads()} (exact and LOVE); exact-path "
          f"workers {args.workers or 'none (intra-op)'}; OpenBLAS (numpy/scipy) 1, used only "
          "for the untimed dense reference and setup")
    print("# exact: batched gains of", args.candidates, "candidates per call, compiled kernel "
          f"({'built' if native.available() else native.load_error()}; 'torch us' is the "
          "torch-operations fallback); LOVE: one candidate per call (set_train_data + "
          "fast_pred_var, diagonal test covariance); medians of", args.reps,
          "interleaved repetitions, each method's second call of a repetition timed")
    print(f"# load average at start: {load_average()}")
    head = f"{'n':>4} {'ls':>5} {'lt':>5} {'r':>3} {'exact us':>9} {'torch us':>9}"
    for dt in args.love_dtypes:
        head += f" {'LOVE ' + dt[-2:] + ' ms':>11} {'ratio':>7}"
    head += f" {'err exact':>9} {'err torch':>9}"
    head += "".join(f" {'err L' + dt[-2:]:>9}" for dt in args.love_dtypes)
    head += f" {'setup ms':>8}"
    print(head)
    rows = []
    with threadpool_limits(limits=1, user_api="blas"):
        seed = 0
        for n in ns:
            for ls, lt in pairs:
                seed += 1
                r = run_case(n, ls, lt, grid, args, seed)
                rows.append(r)
                line = (f"{n:>4} {ls:>5.0f} {lt:>5.0f} {r['rank']:>3} {r['exact_us']:>9.1f} "
                        f"{r['torch_us']:>9.1f}")
                for dt in args.love_dtypes:
                    ms = r[f"love_{dt}_ms"]
                    line += f" {ms:>11.2f} {1e3 * ms / r['exact_us']:>7.0f}"
                line += f" {r['err_exact']:>9.1e} {r['err_torch']:>9.1e}"
                line += "".join(f" {r[f'err_{dt}']:>9.1e}" for dt in args.love_dtypes)
                line += f" {r['setup_ms']:>8.1f}"
                print(line, flush=True)
    mem = None
    if args.tree_nodes:
        proc = subprocess.run(
            [sys.executable, __file__, "--tree-only", "--tree-nodes", str(args.tree_nodes),
             "--threads", str(args.threads)],
            capture_output=True, text=True, check=True, env=os.environ.copy(),
        )
        mem = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"# load average at end: {load_average()}")
    if mem is not None:
        print(f"# tree of {mem['nodes']} nodes (depth <= {mem['depth']}, n = 100, "
              f"m = {grid.size}): RSS +{mem['rss_mb']:.0f} MB (process "
              f"{mem['rss_total_mb']:.0f} MB), cache {mem['cache_mb']:.0f} MB ({mem['cached']} "
              f"nodes' variances), {mem['grow_ms_per_node']:.2f} ms per node (single extend), "
              f"recompute of an evicted node {mem['recompute_ms']:.1f} ms")
    at100 = [r for r in rows if r["n"] == 100]
    kernels = sorted({r["kernel"] for r in rows})
    print(f"# exact path kernel used: {', '.join(kernels)}")
    if not at100 or not args.love_dtypes or args.pairs or args.temporal_kernel != "rbf":
        # The target is stated at n = 100, for the four (ls, lt) pairs, RBF time, against LOVE.
        print("# target not evaluated: it is stated at n = 100 for the default (ls, lt) pairs, "
              "RBF time, against LOVE")
        return 0
    fast = args.love_dtypes[0]
    worst_us = max(r["exact_us"] for r in at100)
    worst_ratio = min(1e3 * r[f"love_{fast}_ms"] / r["exact_us"] for r in at100)
    worst_err = max(max(r["err_exact"], r["err_torch"]) for r in rows)
    ok = worst_us <= TARGET_US and worst_ratio >= TARGET_RATIO and worst_err <= TARGET_ERR
    mem_ok = mem is None or mem["rss_mb"] <= 512
    print(f"# target at n = 100: <= {TARGET_US:.0f} us/candidate -> worst {worst_us:.1f}; "
          f">= {TARGET_RATIO:.0f}x LOVE {fast} -> worst {worst_ratio:.0f}x; rel. error <= "
          f"{TARGET_ERR:g} -> worst (all n) {worst_err:.1e}; tree <= 512 MB -> "
          f"{'ok' if mem_ok else 'EXCEEDED'}: {'MET' if ok and mem_ok else 'NOT MET'}")
    return 0 if ok and mem_ok else 1


if __name__ == "__main__":
    sys.exit(main())
