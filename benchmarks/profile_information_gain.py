"""Where the exact information gain spends its time: a per-stage breakdown (issue #3).

Companion of ``bench_information_gain.py`` for whoever works on the exact path's speed. It runs
``InformationModel.gains`` on a batch of candidates at m = 31,250 (25 x 25 x 50) and n past
observations, with timers around the model's internal stages, and prints the median time per
candidate of each stage, with two threads and with one.

- ``--kernel compiled`` (default): ``_new_rows`` (the candidates' kernel rows and new rows of
  ``L^{-1}``, :mod:`~stipp_planner.gp.information.exact`), ``run`` (the evaluator,
  :mod:`~stipp_planner.gp.information.native_adapter`), of which ``exact_gain_products_tree``
  is the compiled kernel (both products, the variance update and the products over time,
  fused), with its flop rate;
- ``--kernel torch``: the stages of the torch fallback
  (:mod:`~stipp_planner.gp.information.torch_kernel`), which nest: ``run_slices`` holds the
  grid products and reductions, ``_chunk_grid_rows`` the two matrix products,
  ``group_products`` the products over time; the remainder of ``run_slices`` is the in-place
  variance update, the copies and the logs.

Run from the workspace root:

    tools/run.sh python benchmarks/profile_information_gain.py [--kernel torch] [--n 100]
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time

import numpy as np
import torch
from host import load_average
from threadpoolctl import threadpool_limits

from stipp_planner.gp import information, native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import torch_kernel

#: Stage name -> where it lives: the exact backend ("backend"), its evaluator ("evaluator"), its
#: torch kernel ("torch"), or a module whose global is called by name.
STAGES = {
    "compiled": (("_new_rows", "backend"), ("run", "evaluator"),
                 ("exact_gain_products_tree", native)),
    "torch": (("_new_rows", "backend"), ("_lefts", "torch"), ("run_slices", torch_kernel),
              ("_chunk_grid_rows", "torch"), ("group_products", torch_kernel)),
}


def _timed(acc: dict[str, float], name: str, fn):  # noqa: ANN001, ANN202
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[name] = acc.get(name, 0.0) + time.perf_counter() - t0
    return wrapper


def main(argv: list[str] | None = None) -> int:
    """Print the per-stage table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=100, help="past observations")
    p.add_argument("--ls", type=float, default=100.0)
    p.add_argument("--lt", type=float, default=20.0)
    p.add_argument("--candidates", type=int, default=64)
    p.add_argument("--reps", type=int, default=30)
    p.add_argument("--kernel", choices=sorted(STAGES), default="compiled")
    args = p.parse_args(argv)
    stage_names = [name for name, _ in STAGES[args.kernel]]
    grid = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (0.0, 100.0), nx=25, ny=25, nt=50)
    rng = np.random.default_rng(1)
    n, k = args.n, args.candidates
    past = np.column_stack([rng.uniform(0, 500, n), rng.uniform(0, 500, n),
                            rng.uniform(0, 50, n)])
    cand = np.column_stack([rng.uniform(0, 500, k), rng.uniform(0, 500, k),
                            rng.uniform(50, 100, k)])
    print(f"# exact information gain, m = {grid.size}, n = {n}, l_s = {args.ls:g}, "
          f"l_t = {args.lt:g}, {k} candidates per call, medians of {args.reps} calls; "
          f"{os.cpu_count()} cpus, load {load_average()}")
    with threadpool_limits(limits=1, user_api="blas"):
        for threads in (2, 1):
            torch.set_num_threads(threads)
            model = information.InformationModel(GPHyperparameters(args.ls, args.lt), past,
                                                 grid, kernel=args.kernel)
            acc: dict[str, float] = {}
            backend = model._backend  # noqa: SLF001 - a profiler of the internals
            owners = {"backend": backend, "evaluator": backend._evaluator,  # noqa: SLF001
                      "torch": backend._torch}  # noqa: SLF001
            patched = []
            for name, where in STAGES[args.kernel]:
                owner = owners.get(where, where) if isinstance(where, str) else where
                patched.append((owner, name, getattr(owner, name)))
                setattr(owner, name, _timed(acc, name, getattr(owner, name)))
            try:
                root = model.root()
                for _ in range(3):
                    model.gains(root, cand)
                totals, stages = [], {s: [] for s in stage_names}
                for _ in range(args.reps):
                    acc.clear()
                    t0 = time.perf_counter()
                    model.gains(root, cand)
                    totals.append(time.perf_counter() - t0)
                    for s in stage_names:
                        stages[s].append(acc.get(s, 0.0))
            finally:
                for owner, name, fn in patched:  # undo the wrappers
                    setattr(owner, name, fn)
            # The torch path pads each batch with its candidates' own rows (block diagonal).
            r, ns, nt = model.time_rank, grid.n_spatial, grid.nt
            nd = n + (backend._torch._batch if args.kernel == "torch" else 1)  # noqa: SLF001
            mflop = (2 * r * nd * ns + 2 * nt * r * ns) / 1e6
            us = 1e6 / k
            print(f"{args.kernel} kernel ({model.kernel}), torch threads {threads}: total "
                  f"{statistics.median(totals) * us:.1f} us/candidate (time rank r = {r}; the "
                  f"two products: {mflop:.2f} Mflop per candidate)")
            for s in stage_names:
                t = statistics.median(stages[s]) * us
                rate = f" ({mflop / t * 1e3:.0f} GF/s)" if s.startswith("exact_gain") else ""
                print(f"  {s:>20} {t:7.1f} us/candidate{rate}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
