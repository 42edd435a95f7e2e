"""Benchmark: where the compiled kernel's tree form spends a candidate's time (memory vs FMAs).

Booth & Carpin, Algorithm 1, as the planning tree evaluates it (issue 12): every candidate of a
tree batch reads its own parent's normalised grid variance (nt x ns float64, 250 kB at the
paper's m = 31,250, tiled so that it is one sequential stream) and writes its child's, where
the batched figure of ``bench_information_gain.py`` shares one parent that stays in cache and
writes nothing. This
script calls :func:`~stipp_planner.gp.native.exact_gain_products_tree` directly on synthetic
rows of the paper's shapes (16 candidates per call, branch depth 4) and times, per candidate:

- the single-parent batched form (``exact_gain_products``, the root's variance, nothing kept);
- the tree form with one shared parent, nothing written (the arithmetic alone);
- 16 distinct parents drawn from a pool larger than the last-level cache, nothing written;
- one shared parent, children's variances written;
- 16 distinct parents, children's variances written (what a growing tree does);

and the machine's single-thread memory bandwidth (read, write, copy of 256 MB), so the extra
time of a tree candidate can be set against its 500 kB of traffic. Values are arbitrary: the
kernel's time does not depend on them (nor on the layout). The machine is shared: quote
medians and ratios.

Measured (AVX-512 build, quiet machine, 2026-12-21), 16 distinct parents, children written,
three runs alternated with the row-major layout before it: n = 21, r = 19: 61-75 us per
candidate (row-major 94-104); r = 9: 38-63 (83-90); n = 100, r = 19: 106-115 (131-139); r = 9:
69-85 (99-103). One run of the tiled build: batched kernel 40, 21, 73 and 37 us; tree form, 16
distinct parents, children written 64, 41, 105 and 83 us (1.6, 2.0, 1.4 and 2.2x).

The distinct parents here come from a pool beyond the last-level cache, the worst case: inside
real trees (``bench_tree_growth.py``, which times the kernel's calls in the tree) a candidate's
parent is usually a recent node, and at (30, 20) the kernel there cost 0.87-1.32x the batched
figure per node (six runs, 2026-12-21).

Usage: ``tools/run.sh python benchmarks/bench_tree_kernel.py [--ranks 19,9] [--ns 21,100]
[--reps 30]``
"""

from __future__ import annotations

import sys

from blas_threads import pin_blas_threads
from host import load_average

pin_blas_threads(["--threads", "1"])

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

NT, NS, K, DEPTH = 50, 625, 16, 4
#: Parent buffers to draw from: 600 x 250 kB = 150 MB, beyond any last-level cache here.
POOL = 600


def bandwidth() -> dict[str, float]:
    """Single-thread read, write and copy bandwidth of 256 MB arrays [GB/s] (medians of 5)."""
    a = np.ones(32 * 1024 * 1024)
    b = np.empty_like(a)

    def best(f: Callable[[], object]) -> float:
        f()
        ts = []
        for _ in range(5):
            tic = time.perf_counter()
            f()
            ts.append(time.perf_counter() - tic)
        return statistics.median(ts)

    gb = a.nbytes / 1e9
    return {"read": gb / best(a.sum), "write": gb / best(lambda: b.fill(2.0)),
            "copy": 2 * gb / best(lambda: np.copyto(b, a))}


def run(r: int, n: int, reps: int) -> dict[str, float]:
    """Median microseconds per candidate of each case, rank ``r``, ``n`` past rows."""
    import torch

    from stipp_planner.gp import native

    g = torch.Generator().manual_seed(0)

    def rnd(*shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=g, dtype=torch.float64) * 0.1

    ks_past, f_past = rnd(n, NS), rnd(n, r)
    tiles = native.pack_columns(ks_past)
    ks_store, f_store = rnd(64, NS), rnd(64, r)
    bidx = np.tile(np.arange(1, DEPTH + 1, dtype=np.int64), (K, 1))
    depth = np.full(K, DEPTH, dtype=np.int64)
    lam, ks_c, f_c, coef = rnd(K, n + DEPTH), rnd(K, NS), rnd(K, r), rnd(K) + 1.0
    basis = torch.linalg.qr(torch.rand(NT, r, generator=g, dtype=torch.float64))[0].contiguous()
    parents = [torch.full((NT, NS), 0.9, dtype=torch.float64) for _ in range(POOL)]
    kids = [torch.full((NT, NS), 0.5, dtype=torch.float64) for _ in range(POOL)]
    vsum = torch.empty(K, NS, dtype=torch.float64)
    vmin = torch.empty(K, NS, dtype=torch.float64)
    rng = np.random.default_rng(0)

    def tree(distinct: bool, write: bool) -> float:
        u_c = ([parents[i] for i in rng.choice(POOL, K, replace=False)] if distinct
               else [parents[0]] * K)
        u_kids = [kids[i] for i in rng.choice(POOL, K, replace=False)] if write else None
        tic = time.perf_counter()
        native.exact_gain_products_tree(
            ks_past=ks_past, ks_past_tiles=tiles, f_past=f_past, ks_store=ks_store,
            f_store=f_store, branch_idx=bidx, depth=depth, lam=lam, ks_c=ks_c, f_c=f_c,
            coef=coef, basis=basis, u_c=u_c, floor=None, group=NT, u_kids=u_kids, vsum=vsum,
            vmin=vmin, threads=1)
        return (time.perf_counter() - tic) / K * 1e6

    def batched() -> float:
        tic = time.perf_counter()
        native.exact_gain_products(
            ks_past=ks_past, ks_past_tiles=tiles, ks_branch=None, f_a=f_past,
            lam=lam[:, :n].contiguous(), ks_c=ks_c, f_c=f_c, coef=coef, basis=basis,
            u=parents[0], floor=None, group=NT, u_kids=None, threads=1)
        return (time.perf_counter() - tic) / K * 1e6

    cases = {
        "batched, one parent in cache, nothing kept": batched,
        "tree, one shared parent, nothing written": lambda: tree(False, False),
        "tree, 16 distinct parents, nothing written": lambda: tree(True, False),
        "tree, one shared parent, children written": lambda: tree(False, True),
        "tree, 16 distinct parents, children written": lambda: tree(True, True),
    }
    out = {}
    for name, fn in cases.items():
        fn()
        out[name] = statistics.median(fn() for _ in range(reps))
    return out


def main() -> int:
    """Print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", default="19,9", help="time ranks (19: l_t = 20, 9: l_t = 100)")
    p.add_argument("--ns", default="21,100", help="past-observation counts")
    p.add_argument("--reps", type=int, default=30)
    args = p.parse_args()
    import torch

    torch.set_num_threads(1)
    from stipp_planner.gp import native

    if not native.usable():
        print(f"compiled kernel not usable: {native.load_error()}")
        return 1
    print(f"compiled kernel built for {native.compiled_for()}; m = {NT * NS}, {K} candidates "
          f"per call, branch depth {DEPTH}, one thread; load average {load_average()}")
    bw = bandwidth()
    print("memory bandwidth, one thread: " + ", ".join(f"{k} {v:.1f} GB/s"
                                                       for k, v in bw.items()))
    mb = NT * NS * 8 / 1e6
    print(f"a tree candidate moves {mb:.2f} MB (parent read) + {mb:.2f} MB (child written, "
          f"plus as much read for ownership): {2 * mb / bw['read'] * 1e3:.0f}-"
          f"{3 * mb / bw['read'] * 1e3:.0f} us at the read bandwidth")
    for n in [int(v) for v in args.ns.split(",")]:
        for r in [int(v) for v in args.ranks.split(",")]:
            res = run(r, n, args.reps)
            print(f"\nn = {n}, time rank {r}: us per candidate (median of {args.reps} calls)")
            for name, us in res.items():
                print(f"  {name:46s} {us:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
