"""An animated report of a survey: truth, estimate and standard deviation over survey time.

Booth & Carpin, Section V (Figures 2-3) show the map at ``t_max`` and its scores over time; a
person watching a survey wants the map as it evolves. This writes a GIF (matplotlib's
``PillowWriter``) with one frame per time of the survey's evaluation grid (the ground truth's
snapshot times, 50 in the paper): the truth at that time, the final map's estimate and
posterior standard deviation at that time, and each vehicle's path up to that time, every
vehicle of a fleet in its own colour, with the samples taken so far. ROS-free (``evaluate``
runs without ROS).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["vehicle_tracks", "write_survey_gif"]


def vehicle_tracks(poses: np.ndarray) -> list[np.ndarray]:
    """A recording's poses split into one track per vehicle.

    Args:
        poses: ``(k, 3)`` rows ``x, y, t``; a fleet's vehicles one after the other, separated
            by a row of NaN (:func:`stipp_planner.bag.survey.load_survey`).

    Returns:
        One ``(k_i, 3)`` array per vehicle (empty tracks dropped).
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    breaks = np.flatnonzero(np.all(np.isnan(poses), axis=1))
    parts = np.split(poses, breaks)
    return [p[~np.all(np.isnan(p), axis=1)] for p in parts
            if np.any(~np.all(np.isnan(p), axis=1))]


def write_survey_gif(path: Path, times: np.ndarray, mean: np.ndarray, variance: np.ndarray,
                     truth: np.ndarray | None, poses: np.ndarray, samples: np.ndarray,
                     bounds: Sequence[float], title: str, fps: float = 5.0) -> int:
    """Write the animated report; one frame per time of ``times``.

    Args:
        path: Output ``.gif``.
        times: ``(nt,)`` survey times of the frames [s].
        mean: ``(nt, ny, nx)`` map mean at those times [field units].
        variance: ``(nt, ny, nx)`` map variance [field units^2].
        truth: ``(nt, ny, nx)`` ground truth (NaN = land), or None (a real robot).
        poses: ``(k, 3)`` vehicle poses ``x, y, t`` (a fleet's separated by NaN rows).
        samples: ``(n, 4)`` samples ``x, y, t, value``.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        title: Figure title (the frame's time is appended).
        fps: Frames per second of the GIF.

    Returns:
        The number of frames written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    times = np.asarray(times, dtype=float)
    std = np.sqrt(np.maximum(variance, 0.0))
    if truth is not None:  # land blank in every panel
        mean = np.where(np.isfinite(truth), mean, np.nan)
        std = np.where(np.isfinite(truth), std, np.nan)
    finite = [a[np.isfinite(a)] for a in (truth, mean) if a is not None]
    lo, hi = min(float(f.min()) for f in finite), max(float(f.max()) for f in finite)
    std_hi = float(np.nanmax(std)) if np.any(np.isfinite(std)) else 1.0
    extent = (bounds[0], bounds[1], bounds[2], bounds[3])
    tracks = vehicle_tracks(poses)
    colours = [f"C{i % 10}" for i in range(len(tracks))]

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6), constrained_layout=True)
    panels: list[tuple[str, np.ndarray | None, str, tuple[float, float]]] = [
        ("ground truth", truth, "viridis", (lo, hi)),
        ("estimate", mean, "viridis", (lo, hi)),
        ("posterior std", std, "magma", (0.0, std_hi))]
    images: list[Any] = []
    lines: list[list[Any]] = []
    dots = []
    for ax, (name, cube, cmap, (vmin, vmax)) in zip(axes, panels, strict=True):
        ax.set_title(name)
        if cube is None:
            ax.text(0.5, 0.5, "not recorded", ha="center", va="center", transform=ax.transAxes)
            images.append(None)
        else:
            im = ax.imshow(cube[0], origin="lower", extent=extent, cmap=cmap, vmin=vmin,
                           vmax=vmax)
            fig.colorbar(im, ax=ax, shrink=0.8)
            images.append(im)
        lines.append([ax.plot([], [], "-", color=c, lw=1.6, label=f"vehicle {i}")[0]
                      for i, c in enumerate(colours)])
        dots.append(ax.plot([], [], "o", ms=3.5, mfc="r", mec="k", mew=0.5)[0])
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_xlabel("x [map units]")
        ax.set_ylabel("y [map units]")
    if len(tracks) > 1:
        axes[1].legend(loc="upper right", fontsize=7)
    suptitle = fig.suptitle(title)

    def frame(k: int) -> list[Any]:
        t = times[k]
        for im, (_, cube, _, _) in zip(images, panels, strict=True):
            if im is not None:
                im.set_data(cube[k])
        for ax_lines, ax_dots in zip(lines, dots, strict=True):
            for line, track in zip(ax_lines, tracks, strict=True):
                so_far = track[track[:, 2] <= t + 1e-9]
                line.set_data(so_far[:, 0], so_far[:, 1])
            taken = samples[samples[:, 2] <= t + 1e-9]
            ax_dots.set_data(taken[:, 0], taken[:, 1])
        suptitle.set_text(f"{title}: t = {t:.4g} s")
        return []

    path.parent.mkdir(parents=True, exist_ok=True)
    animation = FuncAnimation(fig, frame, frames=len(times), blit=False)
    animation.save(str(path), writer=PillowWriter(fps=fps), dpi=70)
    plt.close(fig)
    return len(times)
