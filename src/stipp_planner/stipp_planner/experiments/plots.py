"""Figures 2-4 of Booth & Carpin as PNGs (matplotlib, Agg, object-oriented: no pyplot state).

* Figure 2 style (:func:`plot_coverage_maps`): the coverage baseline's samples and path over
  the final map's posterior variance and posterior mean (a row per scenario).
* Figure 3 style (:func:`plot_error_curves`): RMSE and mean posterior variance against mission
  time, a panel per prior, a line per planner (mean over episodes, band of +-1 standard
  deviation); the y axes are shared along each row, as in the paper.
* Figure 4 style (:func:`plot_ocean_summary`): ocean map error over mission time per prior,
  an example IIG-ST trajectory over the field at ``t = 0``, and the aggregated RMSE per
  planner and prior.
* :func:`plot_paths`: one example path per planner over the field at ``t_max``.

Every function reads the episode rows (``episodes.csv``) and, for paths and maps, the episode
JSON details written by :mod:`.runner`; the final maps are recomputed from the samples with the
setting's kernel (the same kernel as in the metrics).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from stipp_planner.errors import InvalidInputError

__all__ = [
    "PLANNER_STYLE",
    "make_figures",
    "mean_curves",
    "plot_coverage_maps",
    "plot_error_curves",
    "plot_ocean_summary",
    "plot_paths",
]

#: Colour and line style per planner.
PLANNER_STYLE: dict[str, dict[str, Any]] = {
    "IIG-ST": {"color": "tab:blue", "linestyle": "-"},
    "IIG": {"color": "tab:orange", "linestyle": "-"},
    "IIG-ST-adaptive": {"color": "tab:green", "linestyle": "-."},
    "IIG-adaptive": {"color": "tab:red", "linestyle": "-."},
    "coverage": {"color": "0.25", "linestyle": "--"},
    "coverage-matched": {"color": "0.55", "linestyle": ":"},
}
_ORDER = ("IIG-ST", "IIG", "IIG-ST-adaptive", "IIG-adaptive", "coverage", "coverage-matched")


def _floats(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()], dtype=float)


def _settings(rows: Sequence[dict[str, str]], scenario: str) -> list[tuple[float, float, str]]:
    found = {(float(r["spatial_lengthscale"]), float(r["temporal_lengthscale"]), r["setting"])
             for r in rows if r["scenario"] == scenario}
    # Paper layout: the optimal (smallest) priors first, l_t varying fastest within l_s.
    return sorted(found, key=lambda s: (s[0], s[1]))


def _reference_setting(base: Path, rows: Sequence[dict[str, str]],
                       scenario: str) -> tuple[float, float, str]:
    """The prior closest (log scale) to the dense offline fit; the first prior without one."""
    settings = _settings(rows, scenario)
    path = base / "hyperparameter_fit.json"
    if path.is_file():
        fit = json.loads(path.read_text(encoding="utf-8")).get(scenario, {}).get("dense")
        if fit:
            ls, lt = fit["spatial_lengthscale"], fit["temporal_lengthscale"]
            return min(settings, key=lambda s: (np.log(s[0] / ls) ** 2
                                                + np.log(s[1] / lt) ** 2))
    return settings[0]


def _planners(rows: Sequence[dict[str, str]]) -> list[str]:
    present = {r["planner"] for r in rows}
    return [p for p in _ORDER if p in present] + sorted(present - set(_ORDER))


def mean_curves(
    rows: Sequence[dict[str, str]], scenario: str, setting: str, planner: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Per-time RMSE and variance curves averaged over a planner's episodes.

    Args:
        rows: Episode rows.
        scenario: Scenario name.
        setting: Setting key.
        planner: Planner name.

    Returns:
        ``(times, rmse_mean, rmse_std, var_mean, var_std, n)``; the std are zero for one run.

    Raises:
        InvalidInputError: If there is no episode or the curves' lengths differ.
    """
    sel = [r for r in rows if r["scenario"] == scenario and r["setting"] == setting
           and r["planner"] == planner]
    if not sel:
        raise InvalidInputError(f"no episodes of {planner} in {scenario}/{setting}")
    times = _floats(sel[0]["curve_times"])
    rmse = np.array([_floats(r["rmse_curve"]) for r in sel])
    var = np.array([_floats(r["variance_curve"]) for r in sel])
    if rmse.shape != (len(sel), times.size) or var.shape != rmse.shape:
        raise InvalidInputError(
            f"{scenario}/{setting}/{planner}: curves of different lengths "
            f"({rmse.shape}, {var.shape}, {times.size} times)"
        )
    ddof = 1 if len(sel) > 1 else 0
    return (times, rmse.mean(axis=0), rmse.std(axis=0, ddof=ddof), var.mean(axis=0),
            var.std(axis=0, ddof=ddof), len(sel))


def plot_error_curves(rows: Sequence[dict[str, str]], scenario: str, path: Path | str, *,
                      time_unit: str = "time units", title: str | None = None) -> Path:
    """Figure 3 style: RMSE and mean posterior variance vs mission time, a panel per prior.

    Columns are the temporal length scales; each spatial length scale gets a pair of rows
    (RMSE above, variance below), y axes shared along each row.

    Args:
        rows: Episode rows.
        scenario: Scenario name.
        path: PNG to write.
        time_unit: Label of the time axis.
        title: Figure title.

    Returns:
        The PNG path.

    Raises:
        InvalidInputError: If the scenario has no episodes.
    """
    settings = _settings(rows, scenario)
    if not settings:
        raise InvalidInputError(f"no episodes of scenario {scenario!r}")
    planners = _planners([r for r in rows if r["scenario"] == scenario])
    ls_values = sorted({s[0] for s in settings})
    lt_values = sorted({s[1] for s in settings})
    if len(lt_values) == 1:  # one temporal prior (ocean): the spatial priors side by side
        blocks, cols = [None], [(ls, lt_values[0]) for ls in ls_values]
    else:
        blocks, cols = ls_values, [(None, lt) for lt in lt_values]
    ncol = len(cols)
    fig = Figure(figsize=(max(6.0, 3.4 * ncol + 1.0), 2.8 * 2 * len(blocks) + 0.6),
                 layout="constrained")
    axes = fig.subplots(2 * len(blocks), ncol, sharey="row", squeeze=False, sharex=True)
    keys = {(s[0], s[1]): s[2] for s in settings}
    for b, block in enumerate(blocks):
        for j, (ls_c, lt) in enumerate(cols):
            ls = block if block is not None else ls_c
            top, bottom = axes[2 * b, j], axes[2 * b + 1, j]
            key = keys.get((ls, lt))
            top.set_title(f"l_s = {ls:g}, l_t = {lt:g}", fontsize=10)
            for ax in (top, bottom):
                ax.grid(alpha=0.3)
            if key is None:
                top.text(0.5, 0.5, "not run", ha="center", transform=top.transAxes)
                continue
            for planner in planners:
                try:
                    t, rm, rs, vm, vs, n = mean_curves(rows, scenario, key, planner)
                except InvalidInputError:
                    continue
                style = PLANNER_STYLE.get(planner, {})
                label = planner if n == 1 else f"{planner} (n={n})"
                for ax, m, sd in ((top, rm, rs), (bottom, vm, vs)):
                    ax.plot(t, m, label=label, lw=1.6, **style)
                    if n > 1:
                        ax.fill_between(t, m - sd, m + sd, color=style.get("color"),
                                        alpha=0.15, lw=0)
        axes[2 * b, 0].set_ylabel("RMSE at that time")
        axes[2 * b + 1, 0].set_ylabel("mean posterior variance")
    for j in range(ncol):
        axes[-1, j].set_xlabel(f"mission time [{time_unit}]")
    axes[0, 0].legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def _load_detail(row: dict[str, str], base: Path) -> dict[str, Any]:
    p = Path(row["detail"])
    if not p.is_absolute() and not p.is_file():
        p = base / p
    if not p.is_file():
        raise InvalidInputError(f"episode detail {row['detail']} is missing")
    return json.loads(p.read_text(encoding="utf-8"))


def _source(suite_doc: dict[str, Any], scenario: str) -> Any:
    """The user raster of a suite-file scenario (None for the built-in fields)."""
    from stipp_field_sim.worlds import RasterSource

    for sc in suite_doc["fingerprint"]["scenarios"]:
        if sc["name"] == scenario and sc.get("source"):
            src = dict(sc["source"])
            if src.get("bbox") is not None:
                src["bbox"] = tuple(src["bbox"])
            return RasterSource(**src)
    return None


def _config(suite_doc: dict[str, Any], scenario: str, ls: float, lt: float) -> Any:
    from stipp_planner.planning.config import planner_config_from_mapping

    for sc in suite_doc["fingerprint"]["scenarios"]:
        if sc["name"] == scenario:
            cfg = planner_config_from_mapping(sc["config"])
            return cfg.replace(spatial_lengthscale=ls, temporal_lengthscale=lt)
    raise InvalidInputError(f"suite.json has no scenario {scenario!r}")


def _final_map(detail: dict[str, Any], cfg: Any, field_: Any) -> tuple[Any, np.ndarray,
                                                                         np.ndarray, np.ndarray]:
    from stipp_planner.evaluation.metrics import final_map
    from stipp_planner.gp.grid import QueryGrid

    grid = QueryGrid.regular(tuple(field_.bounds), (0.0, cfg.t_max), cfg.grid_nx, cfg.grid_ny,
                             cfg.grid_nt)
    samples = np.asarray(detail["samples"], dtype=float).reshape(-1, 4)
    mean, var = final_map(samples, detail["noise_variance"], cfg.hyperparameters(), grid)
    truth = np.asarray(field_.snapshots(grid.ts, cfg.grid_nx, cfg.grid_ny), dtype=float)
    land = ~np.isfinite(truth)
    return grid, np.where(land, np.nan, mean), np.where(land, np.nan, var), truth


def _extent(field_: Any) -> list[float]:
    b = field_.bounds
    return [b[0], b[1], b[2], b[3]]


def _draw_path(ax: Any, samples: np.ndarray, color: str = "k", label: str | None = None) -> None:
    ax.plot(samples[:, 0], samples[:, 1], "-", color=color, lw=1.2, label=label)
    ax.scatter(samples[:, 0], samples[:, 1], s=10, color=color, zorder=3)
    ax.scatter(samples[:1, 0], samples[:1, 1], s=40, marker="*", color=color, zorder=4)


def plot_coverage_maps(out_dir: Path | str, rows: Sequence[dict[str, str]],
                       path: Path | str) -> Path:
    """Figure 2 style: per scenario, coverage samples over the truth, the variance and the mean.

    Uses the coverage run under the prior closest to the dense offline fit (see
    ``hyperparameter_fit.json``; the first prior without one), maps at ``t_max``.

    Args:
        out_dir: The run directory (``suite.json``, episode details).
        rows: Episode rows.
        path: PNG to write.

    Returns:
        The PNG path.
    """
    from stipp_planner.experiments.runner import scenario_world

    base = Path(out_dir)
    suite_doc = json.loads((base / "suite.json").read_text(encoding="utf-8"))
    scenarios = sorted({r["scenario"] for r in rows if r["planner"] == "coverage"})
    if not scenarios:
        raise InvalidInputError("no coverage episodes to plot")
    fig = Figure(figsize=(13.0, 4.0 * len(scenarios)), layout="constrained")
    axes = fig.subplots(len(scenarios), 3, squeeze=False)
    for i, scenario in enumerate(scenarios):
        ls, lt, key = _reference_setting(base, rows, scenario)
        row = next(r for r in rows if r["scenario"] == scenario and r["setting"] == key
                   and r["planner"] == "coverage")
        detail = _load_detail(row, base)
        field_ = scenario_world(scenario, _source(suite_doc, scenario))
        cfg = _config(suite_doc, scenario, ls, lt)
        grid, mean, var, truth = _final_map(detail, cfg, field_)
        samples = np.asarray(detail["samples"], dtype=float).reshape(-1, 4)
        panels = ((truth[-1], "ground truth", "viridis"),
                  (var[-1], "posterior variance", "magma"),
                  (mean[-1], "posterior mean", "viridis"))
        vmin = np.nanmin(truth[-1])
        vmax = np.nanmax(truth[-1])
        for j, (img, name, cmap) in enumerate(panels):
            ax = axes[i, j]
            kw = {"vmin": vmin, "vmax": vmax} if j != 1 else {"vmin": 0.0}
            im = ax.imshow(img, origin="lower", extent=_extent(field_), cmap=cmap,
                           aspect="equal", **kw)
            _draw_path(ax, samples, color="w" if j == 1 else "k")
            ax.set_title(f"{scenario} {row['pattern']}: {name} at t = {grid.ts[-1]:g}\n"
                         f"l_s = {ls:g}, l_t = {lt:g}; {samples.shape[0]} obs, "
                         f"{float(row['path_length']):.0f} length", fontsize=9)
            fig.colorbar(im, ax=ax, shrink=0.8)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def plot_paths(out_dir: Path | str, rows: Sequence[dict[str, str]], scenario: str,
               path: Path | str) -> Path:
    """Episode 0 of each planner over the truth at ``t_max`` (prior as in Figure 2).

    Args:
        out_dir: Run directory.
        rows: Episode rows.
        scenario: Scenario name.
        path: PNG to write.

    Returns:
        The PNG path.
    """
    from stipp_planner.experiments.runner import scenario_world

    base = Path(out_dir)
    ls, lt, key = _reference_setting(base, rows, scenario)
    planners = _planners([r for r in rows if r["scenario"] == scenario])
    suite_doc = json.loads((base / "suite.json").read_text(encoding="utf-8"))
    field_ = scenario_world(scenario, _source(suite_doc, scenario))
    cfg = _config(suite_doc, scenario, ls, lt)
    ts = np.linspace(0.0, cfg.t_max, cfg.grid_nt)
    truth = np.asarray(field_.snapshots(ts[-1:], cfg.grid_nx, cfg.grid_ny), dtype=float)[0]
    fig = Figure(figsize=(3.6 * len(planners), 3.8), layout="constrained")
    axes = fig.subplots(1, len(planners), squeeze=False)[0]
    for ax, planner in zip(axes, planners, strict=True):
        sel = [r for r in rows if r["scenario"] == scenario and r["setting"] == key
               and r["planner"] == planner]
        ax.imshow(truth, origin="lower", extent=_extent(field_), cmap="viridis", aspect="equal")
        if sel:
            row = min(sel, key=lambda r: int(r["episode"]))
            samples = np.asarray(_load_detail(row, base)["samples"], dtype=float).reshape(-1, 4)
            _draw_path(ax, samples, color=PLANNER_STYLE.get(planner, {}).get("color", "k"))
            ax.set_title(f"{planner} ep {row['episode']}: RMSE(t_max) "
                         f"{float(row['rmse_t_max']):.3f}", fontsize=9)
    fig.suptitle(f"{scenario}: example paths over the truth at t = {ts[-1]:g} "
                 f"(l_s = {ls:g}, l_t = {lt:g})", fontsize=10)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def plot_ocean_summary(out_dir: Path | str, rows: Sequence[dict[str, str]], path: Path | str,
                       *, scenario: str = "ocean", time_unit: str = "days") -> Path:
    """Figure 4 style: error over mission time per prior, a trajectory, aggregated RMSE.

    Args:
        out_dir: Run directory.
        rows: Episode rows.
        path: PNG to write.
        scenario: The ocean scenario's name.
        time_unit: Label of the time axis.

    Returns:
        The PNG path.
    """
    from stipp_planner.experiments.aggregate import aggregate
    from stipp_planner.experiments.runner import scenario_world

    base = Path(out_dir)
    settings = _settings(rows, scenario)
    if not settings:
        raise InvalidInputError(f"no episodes of scenario {scenario!r}")
    planners = _planners([r for r in rows if r["scenario"] == scenario])
    ncol = len(settings)
    fig = Figure(figsize=(max(12.0, 3.6 * ncol), 8.5), layout="constrained")
    grid_spec = fig.add_gridspec(2, 2 * ncol)
    top = [fig.add_subplot(grid_spec[0, 2 * j:2 * j + 2]) for j in range(ncol)]
    for ax in top[1:]:
        ax.sharey(top[0])
    for ax, (ls, lt, key) in zip(top, settings, strict=True):
        for planner in planners:
            try:
                t, rm, rs, _, _, n = mean_curves(rows, scenario, key, planner)
            except InvalidInputError:
                continue
            style = PLANNER_STYLE.get(planner, {})
            ax.plot(t, rm, label=planner, lw=1.6, **style)
            if n > 1:
                ax.fill_between(t, rm - rs, rm + rs, color=style.get("color"), alpha=0.15, lw=0)
        ax.set_title(f"l_s = {ls:g}, l_t = {lt:g}")
        ax.set_xlabel(f"mission time [{time_unit}]")
        ax.grid(alpha=0.3)
    top[0].set_ylabel("RMSE at that time")
    top[0].legend(fontsize=8)

    ax_map = fig.add_subplot(grid_spec[1, :ncol])
    suite_doc = json.loads((base / "suite.json").read_text(encoding="utf-8"))
    field_ = scenario_world(scenario, _source(suite_doc, scenario))
    ls, lt, key = settings[-1]
    frame = np.asarray(field_.snapshots(np.array([0.0]), 50, 50), dtype=float)[0]
    im = ax_map.imshow(frame, origin="lower", extent=_extent(field_), cmap="viridis",
                       aspect="equal")
    fig.colorbar(im, ax=ax_map, shrink=0.8, label="field at t = 0")
    for planner in ("IIG-ST", "coverage"):
        sel = [r for r in rows if r["scenario"] == scenario and r["setting"] == key
               and r["planner"] == planner]
        if sel:
            row = min(sel, key=lambda r: int(r["episode"]))
            samples = np.asarray(_load_detail(row, base)["samples"], dtype=float).reshape(-1, 4)
            _draw_path(ax_map, samples, color=PLANNER_STYLE[planner]["color"], label=planner)
    ax_map.legend(fontsize=8, loc="lower left")
    ax_map.set_title(f"episode 0 trajectories (l_s = {ls:g}, l_t = {lt:g}) over the field "
                     "at t = 0", fontsize=10)

    ax_bar = fig.add_subplot(grid_spec[1, ncol:])
    table = aggregate(rows, scenario=scenario, metrics=("rmse_t_max", "rmse_all"))
    width = 0.8 / max(1, len(planners))
    for k, planner in enumerate(planners):
        for m, hatch in (("rmse_t_max", ""), ("rmse_all", "//")):
            xs, hs, es = [], [], []
            for j, (ls_j, lt_j, _) in enumerate(settings):
                hit = [r for r in table if r.planner == planner
                       and r.spatial_lengthscale == ls_j and r.temporal_lengthscale == lt_j]
                if hit:
                    xs.append(j * 2 + (0 if m == "rmse_t_max" else 1) + k * width - 0.4)
                    hs.append(hit[0].mean[m])
                    es.append(0.0 if np.isnan(hit[0].std[m]) else hit[0].std[m])
            ax_bar.bar(xs, hs, width=width, yerr=es, hatch=hatch, align="edge",
                       color=PLANNER_STYLE.get(planner, {}).get("color"), alpha=0.8,
                       label=planner if m == "rmse_t_max" else None, edgecolor="k", lw=0.5)
    ax_bar.set_xticks([j * 2 + o for j in range(len(settings)) for o in (0, 1)],
                      [f"l_s={s[0]:g}\n{name}" for s in settings for name in ("t_max", "t_all")],
                      fontsize=8)
    ax_bar.set_ylabel("RMSE (mean, std)")
    ax_bar.set_title("aggregated map error")
    ax_bar.legend(fontsize=8)
    ax_bar.grid(alpha=0.3, axis="y")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def make_figures(out_dir: Path | str, rows: Sequence[dict[str, str]],
                 fig_dir: Path | str | None = None,
                 time_units: dict[str, str] | None = None) -> list[Path]:
    """Every figure of a run: ``fig2_coverage``, ``fig3_<scenario>``, ``fig4_ocean``, paths.

    Args:
        out_dir: Run directory.
        rows: Episode rows.
        fig_dir: Where to write (default ``out_dir/figures``).
        time_units: Scenario to time-axis unit.

    Returns:
        The PNGs written.
    """
    base = Path(out_dir)
    figs = Path(fig_dir) if fig_dir is not None else base / "figures"
    time_units = time_units or {}
    written = []
    scenarios = sorted({r["scenario"] for r in rows})
    if any(r["planner"] == "coverage" for r in rows):
        written.append(plot_coverage_maps(base, rows, figs / "fig2_coverage.png"))
    for sc in scenarios:
        unit = time_units.get(sc, "time units")
        written.append(plot_error_curves(
            rows, sc, figs / f"fig3_{sc}.png", time_unit=unit,
            title=f"{sc}: map error and posterior variance over mission time"))
        written.append(plot_paths(base, rows, sc, figs / f"paths_{sc}.png"))
    if "ocean" in scenarios:
        written.append(plot_ocean_summary(base, rows, figs / "fig4_ocean.png",
                                          time_unit=time_units.get("ocean", "days")))
    return written
