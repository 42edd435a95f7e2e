"""Benchmark: the paper's advection-diffusion field (500 x 500 units, t = 0..100) end to end.

Booth & Carpin, Sec. IV-A "Experimental setting". Times :func:`simulate`'s float32 fast path
(``_FastStepper``: preallocated buffers, one pass per term, ``scipy.fft``) against the baseline, a
plain straightforward numpy implementation of the same scheme (:func:`step`: float64, ``np.roll``
stencils, ``numpy.fft``, fresh arrays every step), both producing the same stored frames. Runs
alternate (baseline, fast, baseline, ...) so that load on the shared machine hits both alike;
medians of ``--repeats`` runs are quoted, and peak memory is measured in one extra run of each
under ``tracemalloc`` (numpy reports its buffers to it). Everything is single-threaded.

Usage::

    python benchmarks/bench_advection_diffusion.py [--repeats 3] [--resolution 250]

Exit status 1 if the fast path misses the 10 s target.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

# The simulator and the contract it imports (stipp_contract, installed by stipp_msgs).
for _pkg in ("stipp_msgs", "stipp_field_sim"):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / _pkg))

import numpy as np  # noqa: E402

from stipp_field_sim import advection_diffusion as ad  # noqa: E402

TARGET_S = 10.0


def baseline(config: ad.AdvectionDiffusionConfig) -> np.ndarray:
    """Plain numpy run of the same scheme: ``step`` in a loop, block-mean frames."""
    state = ad.initial_state(config)
    h = config.dt / config.substeps
    m = config.output_resolution
    f = config.resolution // m
    frames = [state.c.reshape(m, f, m, f).mean(axis=(1, 3))]
    for _ in range(1, config.n_frames):
        for _ in range(config.substeps):
            state = ad.step(state, h, config)
        frames.append(state.c.reshape(m, f, m, f).mean(axis=(1, 3)))
    return np.array(frames)


def fast(config: ad.AdvectionDiffusionConfig) -> ad.AdvectionDiffusionField:
    """The library path: ``simulate`` without the disk cache (standardised field)."""
    return ad.simulate(config, cache_dir=None, workers=1)


def timed(fn: Callable[[ad.AdvectionDiffusionConfig], object],
          config: ad.AdvectionDiffusionConfig) -> tuple[float, object]:
    tic = time.perf_counter()
    out = fn(config)
    return time.perf_counter() - tic, out


def peak_mb(fn: Callable[[ad.AdvectionDiffusionConfig], object],
            config: ad.AdvectionDiffusionConfig) -> float:
    tracemalloc.start()
    fn(config)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each (default 3)")
    parser.add_argument("--resolution", type=int, default=None,
                        help="simulation cells per side (default: the config default, 250)")
    args = parser.parse_args()
    config = ad.AdvectionDiffusionConfig()
    if args.resolution is not None:
        # Keep the same physics: the stable explicit step shrinks with the cell size.
        scale = args.resolution / config.resolution
        config = dataclasses.replace(
            config, resolution=args.resolution,
            substeps=int(np.ceil(config.substeps * scale)),
            output_resolution=config.output_resolution if args.resolution % 125 == 0 else
            args.resolution,
        )
    n_steps = (config.n_frames - 1) * config.substeps
    cfl = ad.cfl_number(ad.initial_state(config), config.dt / config.substeps, config)
    print(f"advection-diffusion: {config.domain_size:g} x {config.domain_size:g} units, "
          f"{config.resolution} x {config.resolution} cells, t = 0..{config.t_end:g}, "
          f"{n_steps} explicit steps (dt = {config.dt / config.substeps:g}), CFL {cfl:.2f}, "
          f"frames {config.n_frames} x {config.output_resolution}^2; single-threaded")
    t_base, t_fast = [], []
    out_base = out_fast = None
    for _ in range(args.repeats):
        tb, out_base = timed(baseline, config)
        tf, out_fast = timed(fast, config)
        t_base.append(tb)
        t_fast.append(tf)
    m_base, m_fast = peak_mb(baseline, config), peak_mb(fast, config)
    phys_fast = out_fast.to_physical(out_fast.frames)
    diff = float(np.abs(out_base - phys_fast).max() / np.abs(out_base).max())
    mb, mf = statistics.median(t_base), statistics.median(t_fast)
    print(f"{'implementation':<34}{'median [s]':>11}{'min [s]':>9}{'peak mem [MB]':>15}")
    print(f"{'baseline (plain numpy, float64)':<34}{mb:>11.2f}{min(t_base):>9.2f}{m_base:>15.1f}")
    print(f"{'simulate fast path (float32)':<34}{mf:>11.2f}{min(t_fast):>9.2f}{m_fast:>15.1f}")
    print(f"speed-up baseline / fast: {mb / mf:.2f}x (median of {args.repeats}); "
          f"max relative frame difference {diff:.1e}")
    ok = mf <= TARGET_S
    print(f"target <= {TARGET_S:g} s: {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
