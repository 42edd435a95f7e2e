"""``evaluate``: the final map and metrics of a recorded survey, offline, from its bag.

Booth & Carpin, Section V: the final map is the GP posterior of every sample under the
survey's spatiotemporal kernel (the same kernel whatever planned the path), scored on the
evaluation grid (25 x 25 x 50 over the mission) against the ground truth: RMSE and mean
posterior variance at t_max and over all times, their per-time curves (Figure 3), and NLPD
(:mod:`stipp_planner.evaluation.metrics`).

The bag is ours (``stipp_planner recorder``) or one recorded with ``ros2 bag record -s mcap``;
truncated files (a killed recorder), bags without ``metadata.yaml`` and survey folders of
several splits are read (:mod:`stipp_planner.bag.reader`), each such fallback reported on
stderr. The kernel comes from the recorded ``gp/hyperparameters``, else from ``survey/config``,
and any of its values can be overridden on the command line. The grid is the one the truth
was recorded on (its snapshots' times); without ground truth (a real robot) only the variance
metrics are computed, on the posterior's grid or ``--bounds``.

Usage::

    evaluate bags/demo [--json out.json] [--png out.png] [--spatial-lengthscale 100] ...

Output: JSON (metrics, curves, kernel and its source, the bag's notes) and a PNG report
(truth, estimate and variance at t_max with the path; RMSE and variance over time); with
``--animate`` also a GIF beside the PNG: truth, estimate and standard deviation at every time
of the grid with the path so far, each vehicle of a fleet in its own colour. A bad
input prints one line ``evaluate: error: ...`` on stderr and exits 1 (2 for bad usage).
This module is ROS-free: it runs without a ROS installation.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.bag import BagReader, load_survey, survey_hyperparameters
from stipp_planner.bag.survey import SurveyRecording
from stipp_planner.errors import DataError, InvalidInputError, StippError
from stipp_planner.evaluation import MapMetrics, evaluate_map, evaluate_samples, final_map
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.validation import ValueLimits

__all__ = ["evaluate_bag", "main", "parse_args", "write_animation", "write_report_png"]

_OVERRIDES = ("spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance",
              "spatial_kernel", "spatial_nu", "temporal_kernel", "temporal_nu")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as argparse does
        self.exit(2, f"{self.prog}: error: {message}\n")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = _Parser(prog="evaluate", description="Final map and metrics of a recorded survey.")
    p.add_argument("bags", nargs="+", help="bag directory, survey folder of splits, or .mcap "
                   "file; several are merged as one survey")
    p.add_argument("--namespace", help="namespace of the survey in the bag (if several)")
    p.add_argument("--json", type=Path, help="metrics JSON [default: <bag>.evaluation.json]")
    p.add_argument("--png", type=Path, help="report PNG [default: <bag>.evaluation.png]")
    p.add_argument("--no-png", action="store_true", help="do not draw the report")
    p.add_argument("--animate", action="store_true",
                   help="also write an animated GIF of truth, estimate and std over survey "
                        "time with the path so far, next to the PNG [<bag>.evaluation.gif]")
    for name in _OVERRIDES:
        kind = str if name.endswith("_kernel") else float
        p.add_argument("--" + name.replace("_", "-"), type=kind, dest=name,
                       help="override the recorded kernel's " + name)
    p.add_argument("--prior-mean", type=float,
                   help="constant prior mean [default: the mapper's recorded prior_mean, else 0]")
    p.add_argument("--shared-noise", action="store_true",
                   help="use the kernel's noise_variance for every sample instead of each "
                        "sample's own")
    p.add_argument("--noise-in-nlpd", action="store_true",
                   help="score the NLPD against noisy readings (latent + noise variance)")
    p.add_argument("--bounds", type=float, nargs=4, metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
                   help="evaluation domain when the bag has no ground truth and no posterior")
    p.add_argument("--grid", type=int, nargs=3, metavar=("NX", "NY", "NT"),
                   default=(25, 25, 50), help="evaluation grid without ground truth")
    p.add_argument("--t-max", type=float, help="mission end without ground truth [s] "
                   "[default: the last sample's stamp]")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    return p.parse_args(argv)


def _default_output(bag: str, suffix: str) -> Path:
    path = Path(bag.rstrip(os.sep) or bag)
    if path.suffix == ".mcap":
        path = path.with_suffix("")
    return path.with_name(path.name + suffix)


def evaluate_bag(bags: Sequence[str | os.PathLike[str]], *, namespace: str | None = None,
                 overrides: dict[str, Any] | None = None, prior_mean: float | None = None,
                 shared_noise: bool = False, noise_in_nlpd: bool = False,
                 bounds: Sequence[float] | None = None,
                 grid_shape: Sequence[int] = (25, 25, 50), t_max: float | None = None
                 ) -> tuple[MapMetrics, SurveyRecording, dict[str, Any]]:
    """Read a survey's bag, compute its final map and metrics.

    Args:
        bags: The survey's bag(s) (merged).
        namespace: Its namespace if the bag holds several.
        overrides: Kernel fields replacing the recorded ones.
        prior_mean: Constant prior mean; the mapper's recorded ``prior_mean`` (else 0) if None.
        shared_noise: Use the kernel's noise variance for all samples.
        noise_in_nlpd: NLPD of noisy readings.
        bounds: Domain ``(xmin, xmax, ymin, ymax)`` when there is no truth nor posterior.
        grid_shape: ``(nx, ny, nt)`` of the grid when there is no truth.
        t_max: Mission end when there is no truth [s]; the last sample's time if None.

    Returns:
        ``(metrics, recording, info)``; without ground truth the RMSE and NLPD are NaN.
        ``info`` holds the kernel's source, the grid and the notes.

    Raises:
        DataError: Unreadable bag, no survey in it, no kernel, no grid.
        InvalidInputError: Invalid overrides or data.
    """
    reader = BagReader([str(b) for b in bags])
    rec = load_survey(reader, namespace)
    limits = recorded_limits(rec)
    if limits != ValueLimits():  # the mapper ran with other plausible ranges: use them
        rec = load_survey(reader, namespace, limits)
    hyper, source = survey_hyperparameters(rec, overrides)
    if prior_mean is None:
        recorded = rec.config_value("prior_mean")
        prior_mean = float(recorded) if isinstance(recorded, int | float) else 0.0
    use_sample_noise = rec.config_value("use_sample_noise")
    noise = None if shared_noise or use_sample_noise is False else rec.noise_variance
    notes = [*reader.notes, *rec.notes]
    if rec.truth is not None:
        b = rec.bounds
        ny, nx = rec.grid_shape or (0, 0)  # set together with truth
        xs = b[0] + (np.arange(nx) + 0.5) * (b[1] - b[0]) / nx
        ys = b[2] + (np.arange(ny) + 0.5) * (b[3] - b[2]) / ny
        grid = QueryGrid(xs=xs, ys=ys, ts=rec.truth_times)
        metrics = evaluate_samples(rec.samples, noise, hyper, rec.truth, grid,
                                   prior_mean=prior_mean, noise_in_nlpd=noise_in_nlpd)
    else:
        b = tuple(bounds) if bounds is not None else rec.bounds
        if b is None:
            raise DataError("the bag has no ground_truth and no posterior grid to evaluate "
                            "on; give the domain with --bounds XMIN XMAX YMIN YMAX")
        nx, ny, nt = (int(n) for n in grid_shape)
        if not len(rec.samples):
            raise DataError("the bag has no ground_truth and no valid sample: nothing to map")
        # Without truth the mission spans the samples (their stamps may be wall-clock time).
        start = float(rec.samples[0, 2])
        end = float(rec.samples[-1, 2]) if t_max is None else float(t_max)
        if end <= start:
            raise DataError(f"the mission end {end:g} s is not after its first sample at "
                            f"{start:g} s; give a later one with --t-max")
        grid = QueryGrid.regular(b, (start, end), nx=nx, ny=ny, nt=nt)
        mean, var = final_map(rec.samples, noise, hyper, grid, prior_mean=prior_mean)
        scored = evaluate_map(mean, var, np.zeros(grid.shape), grid.ts,
                              n_samples=len(rec.samples), hyperparameters=hyper)
        nan = np.full(grid.nt, np.nan)
        metrics = dataclasses.replace(  # no truth: the error metrics are undefined
            scored, rmse_t_max=math.nan, rmse_all=math.nan, nlpd_t_max=math.nan,
            nlpd_all=math.nan, rmse_per_time=nan, nlpd_per_time=nan)
        notes.append("the bag has no ground_truth (a real robot?): only the variance metrics "
                     "are computed")
    info = {"bags": [str(b) for b in bags], "namespace": rec.namespace,
            "hyperparameters_source": source, "prior_mean": prior_mean,
            "per_sample_noise": noise is not None, "notes": notes,
            "bounds": None if b is None else [float(v) for v in b],
            # scenario, planner, seed, and every recorded node's parameters (a params file)
            "config": rec.config,
            "bytes_lost": reader.bytes_lost,
            "files": [str(f) for f in reader.files]}
    return metrics, rec, info


def recorded_limits(rec: SurveyRecording) -> ValueLimits:
    """The plausible sample ranges the survey's mapper used (``survey/config``), else defaults."""
    values = {}
    for key in ("max_abs_value", "max_abs_coordinate"):
        v = rec.config_value(key)
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
            values[key] = float(v)
    return ValueLimits(**values)


def _json_ready(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_ready(v) for v in obj]
    return obj


def write_report_png(path: Path, metrics: MapMetrics, rec: SurveyRecording,
                     bounds: Sequence[float], title: str) -> None:
    """Truth, estimate and variance at t_max with the path; RMSE and variance over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    extent = (bounds[0], bounds[1], bounds[2], bounds[3])
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.5), constrained_layout=True)
    truth = rec.truth[-1] if rec.truth is not None else None
    est, var = metrics.mean[-1], metrics.variance[-1]
    if truth is not None:  # land cells blank in every panel
        est = np.where(np.isfinite(truth), est, np.nan)
        var = np.where(np.isfinite(truth), var, np.nan)
    finite = [a[np.isfinite(a)] for a in (truth, est) if a is not None]
    lo, hi = min(f.min() for f in finite), max(f.max() for f in finite)
    panels = [("ground truth", truth, "viridis", (lo, hi)),
              ("estimate", est, "viridis", (lo, hi)),
              ("posterior variance", var, "magma", (None, None))]
    for ax, (name, img, cmap, (vmin, vmax)) in zip(axes[0], panels, strict=True):
        ax.set_title(f"{name} at t = {metrics.t_max:g} s")
        if img is None:
            ax.text(0.5, 0.5, "not recorded", ha="center", va="center", transform=ax.transAxes)
        else:
            im = ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax)
            fig.colorbar(im, ax=ax, shrink=0.8)
        if len(rec.poses):
            ax.plot(rec.poses[:, 0], rec.poses[:, 1], "-", color="w", lw=1.2, alpha=0.9)
        if len(rec.samples):
            ax.plot(rec.samples[:, 0], rec.samples[:, 1], "o", ms=4, mfc="r", mec="k")
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_xlabel("x [map units]")
        ax.set_ylabel("y [map units]")
    axes[1, 0].plot(metrics.times, metrics.rmse_per_time, "-o", ms=2)
    axes[1, 0].set_title(f"RMSE over time (t_max {metrics.rmse_t_max:.4g}, "
                         f"all {metrics.rmse_all:.4g})")
    axes[1, 1].plot(metrics.times, metrics.variance_per_time, "-o", ms=2, color="C3")
    axes[1, 1].set_title(f"mean posterior variance (t_max {metrics.mean_variance_t_max:.4g}, "
                         f"all {metrics.mean_variance_all:.4g})")
    axes[1, 2].plot(metrics.times, metrics.nlpd_per_time, "-o", ms=2, color="C2")
    axes[1, 2].set_title(f"NLPD (t_max {metrics.nlpd_t_max:.4g}, all {metrics.nlpd_all:.4g})")
    for ax in axes[1]:
        ax.set_xlabel("survey time [s]")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_animation(path: Path, metrics: MapMetrics, rec: SurveyRecording,
                    bounds: Sequence[float], title: str) -> int:
    """The animated report (:func:`~stipp_planner.evaluation.animation.write_survey_gif`).

    Returns:
        The number of frames: one per time of the evaluation grid.
    """
    from stipp_planner.evaluation.animation import write_survey_gif

    return write_survey_gif(path, metrics.times, metrics.mean, metrics.variance, rec.truth,
                            rec.poses, rec.samples, bounds, title)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns (and exits with) 0 on success, 1 on bad input, 2 on bad usage."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    start = time.perf_counter()
    try:
        overrides = {k: getattr(args, k) for k in _OVERRIDES}
        metrics, rec, info = evaluate_bag(
            args.bags, namespace=args.namespace, overrides=overrides,
            prior_mean=args.prior_mean, shared_noise=args.shared_noise,
            noise_in_nlpd=args.noise_in_nlpd, bounds=args.bounds, grid_shape=args.grid,
            t_max=args.t_max)
        for note in info["notes"]:
            sys.stderr.write(f"evaluate: note: {note}\n")
        json_path = args.json or _default_output(args.bags[0], ".evaluation.json")
        png_path = None if args.no_png else (args.png or _default_output(args.bags[0],
                                                                         ".evaluation.png"))
        doc = {"metrics": metrics.to_dict(), **info, "n_samples": int(len(rec.samples)),
               "wall_time_s": None}
        if png_path is not None:
            title = f"{Path(args.bags[0]).name}: {len(rec.samples)} samples"
            if rec.config:
                title += f", {rec.config.get('planner')} ({rec.config.get('scenario')})"
            write_report_png(png_path, metrics, rec, info["bounds"], title)
        gif_path = None
        if args.animate:
            gif_path = (png_path or _default_output(args.bags[0], ".evaluation.png")
                        ).with_suffix(".gif")
            write_animation(gif_path, metrics, rec, info["bounds"],
                            f"{Path(args.bags[0]).name}: {len(rec.samples)} samples")
        doc["wall_time_s"] = time.perf_counter() - start
        doc["png"] = None if png_path is None else str(png_path)
        doc["gif"] = None if gif_path is None else str(gif_path)
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(_json_ready(doc), indent=2, allow_nan=False) + "\n")
    except (StippError, InvalidInputError, DataError) as exc:
        sys.stderr.write(f"evaluate: error: {exc}\n")
        return 1
    except OSError as exc:
        sys.stderr.write(f"evaluate: error: {exc.filename or ''}: {exc.strerror}\n")
        return 1
    except Exception as exc:  # an internal bug: still one line, unless --debug
        if args.debug:
            raise
        sys.stderr.write(f"evaluate: internal error: {type(exc).__name__}: {exc} "
                         "(rerun with --debug for the traceback)\n")
        return 3
    if not args.quiet:
        m = metrics
        print(f"samples {len(rec.samples)}, kernel from {info['hyperparameters_source']}")
        print(f"RMSE t_max {m.rmse_t_max:.6g}  all {m.rmse_all:.6g}")
        print(f"mean variance t_max {m.mean_variance_t_max:.6g}  all {m.mean_variance_all:.6g}")
        print(f"NLPD t_max {m.nlpd_t_max:.6g}  all {m.nlpd_all:.6g}")
        print(f"wrote {json_path}" + (f" and {png_path}" if png_path else "")
              + (f" and {gif_path}" if gif_path else "")
              + f" in {doc['wall_time_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
