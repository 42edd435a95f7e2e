"""Bounded-cost GP policy vs the exact posterior: RMSE cost, memory and per-sample latency.

Booth & Carpin, Methods A-B (the exact posterior) and ``stipp_planner.gp.bounded`` (the policy).
Two workloads, both side by side in one run, one BLAS thread:

1. the standard survey: the paper's IIG-ST survey (headless, advection-diffusion, t_max 100,
   21 samples, seed 0); the final map at t_max and the live map at every sampling instant
   (the posterior the mapper publishes) with the exact GP and with the bounded one;
2. a dense stream: the same field sampled along a lawnmower at 20 units/s at ``--rate`` Hz for
   100 s, fed in blocks of one mapper update period (50 ms) as the mapper does; per-sample
   update latency (the compute time of the block a sample is in), factor memory, live-map RMSE.

Targets (issue 8): RMSE cost <= 1 %, p99 <= 50 ms per sample.

    tools/run.sh python benchmarks/bench_bounded_gp.py [--rate 50] [--seed 0]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from stipp_field_sim.advection_diffusion import simulate  # noqa: E402
from stipp_field_sim.field import evaluation_grid  # noqa: E402
from stipp_planner.gp.bounded import BoundedPolicy, BoundedSpatioTemporalGP  # noqa: E402
from stipp_planner.gp.posterior import SpatioTemporalGP  # noqa: E402
from stipp_planner.planning.config import load_planner_config  # noqa: E402


def live_rmse(gp_factory, X, y, noise, field, times, nx=25, ny=25):  # noqa: ANN001, N803
    """RMSE of the live map (samples up to t) against the truth at each t; and the maps."""
    gx, gy = evaluation_grid(field.bounds, nx, ny)
    out, maps = [], []
    for t in times:
        gp = gp_factory()
        keep = X[:, 2] <= t + 1e-9
        gp.add_observations(X[keep], y[keep], noise if np.isscalar(noise) else noise[keep])
        pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, t)])
        mean, _ = gp.predict(pts)
        truth = np.asarray(field.snapshot(t, nx, ny)).ravel()
        out.append(float(np.sqrt(np.mean((mean - truth) ** 2))))
        maps.append(mean)
    return np.array(out), maps


def standard_survey(seed: int) -> None:
    from stipp_planner.simulation.survey_cli import run

    config = load_planner_config(None)
    tic = time.perf_counter()
    result, metrics = run("IIG-ST", config, seed)
    field = simulate()
    X, y, noise = result.samples_X, result.samples_y, result.noise_variance  # noqa: N806
    hyper = config.hyperparameters()
    policy = BoundedPolicy()
    times = np.unique(X[:, 2])
    exact_rmse, exact_maps = live_rmse(lambda: SpatioTemporalGP(hyper), X, y, noise, field,
                                       times)
    bounded_rmse, bounded_maps = live_rmse(lambda: BoundedSpatioTemporalGP(hyper, policy), X,
                                           y, noise, field, times)
    gp = BoundedSpatioTemporalGP(hyper, policy)
    gp.add_observations(X, y, noise)
    diff = np.array([np.sqrt(np.mean((a - b) ** 2)) for a, b in
                     zip(exact_maps, bounded_maps, strict=True)])
    print(f"standard survey (IIG-ST, seed {seed}, {len(y)} samples, t_max {config.t_max:g}; "
          f"survey {time.perf_counter() - tic:.0f} s; window W = {gp.window:.1f} s, "
          f"kept {gp.n_observations}/{len(y)} at the end)")
    print(f"  final map at t_max: RMSE exact {exact_rmse[-1]:.5f}, bounded {bounded_rmse[-1]:.5f}"
          f", cost {100 * (bounded_rmse[-1] / exact_rmse[-1] - 1):+.3f} % "
          f"(survey metric rmse_t_max {metrics['rmse_t_max']:.5f})")
    print(f"  live map over {len(times)} instants: median RMSE exact {np.median(exact_rmse):.5f}"
          f", bounded {np.median(bounded_rmse):.5f}, worst cost "
          f"{100 * np.max(bounded_rmse / exact_rmse - 1):+.3f} %, max RMS map difference "
          f"{np.max(diff):.2e}")


def lawnmower(rate: float, t_end: float, speed: float = 20.0) -> np.ndarray:
    """(x, y, t) along a boustrophedon over [25, 475]^2 with 50-unit legs spacing."""
    t = np.arange(0.0, t_end, 1.0 / rate)
    s = speed * t
    leg, gap = 450.0, 50.0
    period = leg + gap
    k, r = np.divmod(s, period)
    x = np.where(r < leg, np.where(k % 2 == 0, 25.0 + r, 475.0 - r),
                 np.where(k % 2 == 0, 475.0, 25.0))
    y = 25.0 + gap * k + np.where(r < leg, 0.0, r - leg)
    y = np.abs((y - 25.0) % 900.0 - 450.0) + 25.0
    return np.column_stack([x, y, t])


def dense_stream(rate: float, seed: int) -> None:
    field = simulate()
    config = load_planner_config(None)
    hyper = config.hyperparameters()
    X = lawnmower(rate, 100.0)  # noqa: N806
    rng = np.random.default_rng(seed)
    y = np.asarray(field.value(X[:, 0], X[:, 1], X[:, 2]), dtype=float) \
        + rng.normal(0.0, 0.1, len(X))
    block = max(1, int(round(rate * 0.05)))
    gx, gy = evaluation_grid(field.bounds, 25, 25)
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, X[-1, 2])])
    truth = np.asarray(field.snapshot(X[-1, 2], 25, 25)).ravel()
    rows = {}
    for name, gp in (("exact", SpatioTemporalGP(hyper)),
                     ("bounded", BoundedSpatioTemporalGP(hyper, BoundedPolicy()))):
        lat: list[float] = []
        for i in range(0, len(y), block):
            tic = time.perf_counter()
            gp.add_observations(X[i:i + block], y[i:i + block], 0.01)
            dt = time.perf_counter() - tic
            lat += [dt] * len(y[i:i + block])
        mean, _ = gp.predict(pts)
        mem = gp.factor_bytes if name == "bounded" else gp._chol._buf.nbytes  # noqa: SLF001
        rows[name] = dict(p50=np.percentile(lat, 50) * 1e3, p99=np.percentile(lat, 99) * 1e3,
                          total=float(np.sum(lat[::block])), mem=mem / 2**20,
                          rmse=float(np.sqrt(np.mean((mean - truth) ** 2))), mean=mean,
                          kept=gp.n_observations)
    e, b = rows["exact"], rows["bounded"]
    print(f"dense stream ({rate:g} Hz for 100 s = {len(y)} samples along a lawnmower, blocks of "
          f"{block}):")
    print(f"  {'':8} {'p50 [ms]':>9} {'p99 [ms]':>9} {'total [s]':>10} {'factor [MB]':>12} "
          f"{'kept':>6} {'RMSE@100':>9}")
    for name, r in rows.items():
        print(f"  {name:8} {r['p50']:9.3f} {r['p99']:9.3f} {r['total']:10.2f} {r['mem']:12.1f} "
              f"{r['kept']:6d} {r['rmse']:9.5f}")
    print(f"  ratios bounded/exact: p50 {b['p50'] / e['p50']:.3f}, p99 {b['p99'] / e['p99']:.3f}"
          f", memory {b['mem'] / e['mem']:.4f}; RMSE cost {100 * (b['rmse'] / e['rmse'] - 1):+.3f}"
          f" %, RMS map difference {np.sqrt(np.mean((b['mean'] - e['mean']) ** 2)):.2e}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rate", type=float, default=50.0, help="dense-stream rate [Hz]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--skip-survey", action="store_true")
    args = p.parse_args()
    if not args.skip_survey:
        standard_survey(args.seed)
    dense_stream(args.rate, args.seed)


if __name__ == "__main__":
    main()
