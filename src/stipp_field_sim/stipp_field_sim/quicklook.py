r"""Quicklook: render a field as a strip of PNG snapshots, to see what a survey is mapping.

Renders the ground truth of Booth & Carpin, Sec. IV-A (advection-diffusion) or Sec. IV-C (ocean
rasters) on a regular grid of cell centres at a few times, with one shared colour scale; land is
grey. Library use: :func:`render_strip`, :func:`render_frames`. Command line (console script
``quicklook``)::

    quicklook advdiff --out advdiff.png                 # paper setting, cached simulation
    quicklook ocean --out ocean.png --n-frames 8        # OSTIA default (iris-sample-data)
    quicklook ocean --netcdf AQUA_MODIS.*.L3m.*.nc --variable Rrs_443 \
        --bbox -126 -112 30 40 --frames-dir frames/      # MODIS L3m files, one per week
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from stipp_contract.errors import InvalidInputError, StippError
from stipp_field_sim.field import ScalarField

__all__ = ["render_strip", "render_frames", "main"]


def _figure(ncols: int, width: float, height: float) -> tuple[object, object]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, ncols, squeeze=False)[0]


def _panel(ax: object, field: ScalarField, img: np.ndarray, t: float, vmin: float, vmax: float,
           cmap: str) -> object:
    import matplotlib

    cm = matplotlib.colormaps[cmap].with_extremes(bad="0.6")
    xmin, xmax, ymin, ymax = field.bounds
    im = ax.imshow(np.ma.masked_invalid(img), origin="lower", extent=(xmin, xmax, ymin, ymax),
                   vmin=vmin, vmax=vmax, cmap=cm, interpolation="nearest")
    unit = getattr(field, "time_unit", "")
    ax.set_title(f"t = {t:g}{' ' + unit + 's' if unit else ''}", fontsize=9)
    ax.set_xlabel("x [map units]" if not unit else "x [km]", fontsize=8)
    ax.tick_params(labelsize=7)
    return im


def _prepare(field: ScalarField, times: Sequence[float], nx: int, ny: int) -> tuple[
        np.ndarray, np.ndarray, float, float]:
    if not isinstance(field, ScalarField):
        raise InvalidInputError(f"field must be a ScalarField, got {type(field).__name__}")
    ts = np.asarray(times, dtype=float).reshape(-1)
    if ts.size == 0:
        raise InvalidInputError("times must hold at least one time")
    imgs = field.snapshots(ts, nx, ny)
    if not np.any(np.isfinite(imgs)):
        raise InvalidInputError("the field has no valid value at these times (all land?)")
    return ts, imgs, float(np.nanmin(imgs)), float(np.nanmax(imgs))


def render_strip(
    field: ScalarField,
    times: Sequence[float],
    path: str | Path,
    nx: int = 100,
    ny: int = 100,
    cmap: str = "viridis",
    title: str | None = None,
) -> Path:
    """Write one PNG with a row of snapshots sharing one colour scale.

    Args:
        field: Field to render.
        times: Snapshot times, ``(k,)`` [time units], inside ``field.t_range``.
        path: Output PNG; parent directories are created.
        nx: Cells along x of each snapshot.
        ny: Cells along y.
        cmap: Matplotlib colormap name.
        title: Figure title (default: the field's name and units).

    Returns:
        The path written.

    Raises:
        InvalidInputError: For an empty ``times``, a bad grid size or colormap.
        OutOfDomainError: If a time lies outside ``field.t_range``.
    """
    ts, imgs, vmin, vmax = _prepare(field, times, nx, ny)
    _check_cmap(cmap)
    xmin, xmax, ymin, ymax = field.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, axes = _figure(ts.size, 2.6 * ts.size + 1.0, 2.6 * aspect + 1.0)
    im = None
    for ax, t, img in zip(axes, ts, imgs, strict=True):
        im = _panel(ax, field, img, t, vmin, vmax, cmap)
    axes[0].set_ylabel("y", fontsize=8)
    fig.colorbar(im, ax=list(axes), shrink=0.9, label=field.units)
    fig.suptitle(title or field.name, fontsize=10)
    return _save(fig, path)


def render_frames(
    field: ScalarField,
    times: Sequence[float],
    out_dir: str | Path,
    nx: int = 100,
    ny: int = 100,
    cmap: str = "viridis",
) -> list[Path]:
    """Write one PNG per time (``frame_000.png``, ...) with a shared colour scale.

    Args:
        field: Field to render.
        times: Frame times, ``(k,)`` [time units], inside ``field.t_range``.
        out_dir: Output directory (created if needed).
        nx: Cells along x.
        ny: Cells along y.
        cmap: Matplotlib colormap name.

    Returns:
        The paths written, in time order.

    Raises:
        InvalidInputError: For an empty ``times``, a bad grid size or colormap.
        OutOfDomainError: If a time lies outside ``field.t_range``.
    """
    ts, imgs, vmin, vmax = _prepare(field, times, nx, ny)
    _check_cmap(cmap)
    xmin, xmax, ymin, ymax = field.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    out = []
    for k, (t, img) in enumerate(zip(ts, imgs, strict=True)):
        fig, axes = _figure(1, 4.5, 4.0 * aspect + 0.8)
        im = _panel(axes[0], field, img, t, vmin, vmax, cmap)
        fig.colorbar(im, ax=axes[0], label=field.units)
        out.append(_save(fig, Path(out_dir) / f"frame_{k:03d}.png"))
    return out


def _check_cmap(cmap: str) -> None:
    import matplotlib

    if cmap not in matplotlib.colormaps:
        raise InvalidInputError(f"unknown matplotlib colormap {cmap!r} (try viridis, magma)")


def _save(fig: object, path: str | Path) -> Path:
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, format="png")
    except OSError as exc:
        raise InvalidInputError(f"cannot write {p}: {exc.strerror or exc}") from exc
    return p


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="quicklook",
        description="Render a stipp ground-truth field (advection-diffusion or ocean raster) "
                    "as a strip of PNG snapshots.",
    )
    sub = parser.add_subparsers(dest="field", required=True, metavar="{advdiff,ocean}")
    ad = sub.add_parser("advdiff", help="two-parcel advection-diffusion (paper Sec. IV-A)")
    ad.add_argument("--seed", type=int, default=0, help="perturbation seed (default 0)")
    ad.add_argument("--cache-dir", type=Path, default=None,
                    help="simulation cache root (default $STIPP_CACHE_DIR or ~/.cache/stipp)")
    ad.add_argument("--no-cache", action="store_true", help="do not read or write the cache")
    oc = sub.add_parser("ocean", help="ocean rasters (default: OSTIA SST from iris-sample-data)")
    oc.add_argument("--netcdf", nargs="+", type=Path, default=None, metavar="PATH",
                    help="NetCDF file(s): one with a time axis, or one per time step (MODIS L3m)")
    oc.add_argument("--variable", default=None, help="data variable, e.g. Rrs_443")
    oc.add_argument("--bbox", nargs=4, type=float, default=None,
                    metavar=("LON_MIN", "LON_MAX", "LAT_MIN", "LAT_MAX"),
                    help="region [deg] (or projected axis units)")
    oc.add_argument("--time-step", type=float, default=None,
                    help="resample to this step [days] (default: native times)")
    for p in (ad, oc):
        g = p.add_mutually_exclusive_group()
        g.add_argument("--times", nargs="+", type=float, default=None, metavar="T",
                       help="snapshot times [time units]")
        g.add_argument("--n-frames", type=int, default=6,
                       help="number of snapshots evenly spread over the time range (default 6)")
        p.add_argument("--nx", type=int, default=100, help="cells along x (default 100)")
        p.add_argument("--ny", type=int, default=100, help="cells along y (default 100)")
        p.add_argument("--cmap", default="viridis", help="matplotlib colormap (default viridis)")
        p.add_argument("--out", type=Path, default=Path("quicklook.png"),
                       help="strip PNG to write (default quicklook.png)")
        p.add_argument("--frames-dir", type=Path, default=None,
                       help="also write one PNG per snapshot into this directory")
    return parser


def _load(args: argparse.Namespace) -> ScalarField:
    if args.field == "advdiff":
        from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig, simulate

        cache = None if args.no_cache else (args.cache_dir or "default")
        return simulate(AdvectionDiffusionConfig(seed=args.seed), cache_dir=cache)
    from stipp_field_sim.ocean import OceanField, default_ocean_field

    if args.netcdf is None:
        if args.variable or args.bbox or args.time_step:
            raise InvalidInputError("--variable, --bbox and --time-step need --netcdf")
        return default_ocean_field()
    if not args.variable:
        raise InvalidInputError("--netcdf needs --variable (e.g. --variable Rrs_443)")
    return OceanField.from_netcdf(args.netcdf, args.variable,
                                  bbox=tuple(args.bbox) if args.bbox else None,
                                  time_step=args.time_step)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (console script ``quicklook``).

    Args:
        argv: Arguments without the program name (default ``sys.argv[1:]``).

    Returns:
        0 on success; usage errors exit with status 2 and a one-line message.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.n_frames is not None and args.times is None and args.n_frames < 1:
            raise InvalidInputError(f"--n-frames must be >= 1, got {args.n_frames}")
        field = _load(args)
        t0, t1 = field.t_range
        times = args.times if args.times is not None else np.linspace(t0, t1, args.n_frames)
        out = render_strip(field, times, args.out, args.nx, args.ny, args.cmap)
        written = [out]
        if args.frames_dir is not None:
            written += render_frames(field, times, args.frames_dir, args.nx, args.ny, args.cmap)
    except StippError as exc:
        parser.exit(2, f"quicklook: error: {exc}\n")
    for p in written:
        sys.stdout.write(f"wrote {p}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
