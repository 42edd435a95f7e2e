"""Where should time-awareness matter? IIG-ST against IIG along three axes (issue 30, item 4).

Booth & Carpin's claim (Sec. IV-B) is that IIG-ST, whose GP lets old samples go stale, maps a
changing field better than the time-blind IIG. The claim should be strongest where staleness
matters most, so this study moves one thing at a time away from a base survey and measures the
paired difference IIG-ST - IIG of RMSE t_max and t_all (negative: IIG-ST better):

- ``temporal``: the field changes faster. The calibrated world
  (``docs/results_table1/world-calibration``) runs with its solver sped up by
  ``BASE_TEMPORAL_LENGTHSCALE / l_t``, and both planners' prior carries that ``l_t``
  (5, 10, 20 time units), so prior and world agree; each point's suite reports the l_t a dense
  fit finds in its world (``hyperparameter_fit.json``: the true l_t, not the intended one);
- ``mission``: the mission lasts longer (t_max 100, 200, 400), the world simulated that long;
- ``domain``: the area grows (500, 750, 1000 map units on a side, the solver grid and the
  output raster growing with it so their spacing stays), the vehicle's speed unchanged.

The base point (``l_t`` 10, t_max 100, 500 map units) is shared by the three axes. Every
point uses the ``paper`` protocol (frozen planner geometry), the fitted spatial length scale of
the calibrated world as ``l_s`` (:data:`BASE_SPATIAL_LENGTHSCALE`), five world seeds and four
episodes on each (20 pairs), episode ``i`` of both planners on the same world with the same
seeds. The fitted-prior case (IIG-ST-adaptive, its prior refitted online) is in the Table 1
run on the calibrated world, which runs it at every setting.

Each point runs as its own resumable suite in ``OUT/<axis>-<value>/``
(:func:`~stipp_planner.experiments.runner.run_suite`); ``OUT/episodes.csv`` merges their
informed rows with ``axis`` and ``axis_value`` columns, and ``OUT/summary.md``,
``OUT/statistics.csv`` and ``OUT/difference_vs_axis.png`` are written from it. The p-values
are Holm-corrected within the study's one family (every point, both metrics;
:func:`~stipp_planner.experiments.statistics.holm_adjust`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.runner import COLUMNS, read_episodes, run_suite
from stipp_planner.experiments.statistics import holm_adjust, paired_test
from stipp_planner.experiments.study_files import cell, write_csv
from stipp_planner.experiments.suites import (
    COVERAGE_MATCHED,
    COVERAGE_PLANNER,
    Setting,
    Suite,
    advection_scenario,
)

__all__ = ["AXES", "BASE", "AxisPoint", "point_suite", "points", "run_time_awareness",
           "summarise"]

#: The calibrated world's length scales as a dense fit finds them (500 random points, 200
#: Adam steps: ``docs/results_table1/calibrated-world/hyperparameter_fit.json``, 64.96 and
#: 11.52), rounded: the prior of every point, and the l_t the solver speed is scaled from.
BASE_SPATIAL_LENGTHSCALE = 65.0
BASE_TEMPORAL_LENGTHSCALE = 11.5
#: The base point: prior l_t [time units], mission t_max [time units], domain side [map units].
BASE: dict[str, float] = {"temporal": 10.0, "mission": 100.0, "domain": 500.0}
#: Values of each axis (the base value among them).
AXES: dict[str, tuple[float, ...]] = {
    "temporal": (5.0, 10.0, 20.0),
    "mission": (100.0, 200.0, 400.0),
    "domain": (500.0, 750.0, 1000.0),
}
#: The planners compared (IIG-ST minus IIG).
PLANNERS: tuple[str, str] = ("IIG-ST", "IIG")
#: Five worlds x four episodes = 20 pairs per point (as Table 1 on the calibrated world).
WORLD_SEEDS: tuple[int, ...] = (1, 2, 3, 4, 5)
EPISODES = 20
#: Columns of the merged ``episodes.csv``.
AXIS_COLUMNS: tuple[str, ...] = (*COLUMNS, "axis", "axis_value")
_METRICS = ("rmse_t_max", "rmse_all")
#: Survey time the simulated world runs past the end of the mission [time units] (the
#: calibrated world's 150 for a mission of 100).
_WORLD_MARGIN = 50.0


@dataclasses.dataclass(frozen=True)
class AxisPoint:
    """One point of the study: the base survey with ``axis`` moved to ``value``.

    Attributes:
        axis: One of :data:`AXES`.
        value: Its value.
    """

    axis: str
    value: float

    def __post_init__(self) -> None:
        """Validate.

        Raises:
            ConfigError: On an unknown axis or a non-positive value.
        """
        if self.axis not in AXES:
            raise ConfigError(f"axis must be one of {list(AXES)}, got {self.axis!r}")
        if not (math.isfinite(self.value) and self.value > 0):
            raise ConfigError(f"{self.axis} must be a positive number, got {self.value!r}")

    @property
    def values(self) -> dict[str, float]:
        """Every axis's value at this point."""
        return {**BASE, self.axis: float(self.value)}

    @property
    def name(self) -> str:
        """Directory name, e.g. ``temporal-5``."""
        return f"{self.axis}-{self.value:g}"


def points(axes: Sequence[str] | None = None) -> list[AxisPoint]:
    """The study's points, the base once (as the first axis's), cheapest axes first."""
    out: list[AxisPoint] = []
    seen: set[tuple[tuple[str, float], ...]] = set()
    for axis in (list(AXES) if axes is None else list(axes)):
        if axis not in AXES:
            raise ConfigError(f"axis must be one of {list(AXES)}, got {axis!r}")
        for value in AXES[axis]:
            p = AxisPoint(axis, value)
            key = tuple(sorted(p.values.items()))
            if key not in seen:
                seen.add(key)
                out.append(p)
    return out


def point_world(point: AxisPoint, base_world: Any) -> Any:
    """The calibrated world moved to ``point`` (solver speed, simulated span, domain)."""
    v = point.values
    scale = v["domain"] / BASE["domain"]
    return dataclasses.replace(
        base_world,
        time_scale=base_world.time_scale * BASE_TEMPORAL_LENGTHSCALE / v["temporal"],
        t_end=max(base_world.t_end, v["mission"] + _WORLD_MARGIN),
        domain_size=base_world.domain_size * scale,
        resolution=int(round(base_world.resolution * scale)),
        output_resolution=int(round(base_world.output_resolution * scale)),
        parcel_offset=base_world.parcel_offset * scale)


def point_suite(point: AxisPoint, base_world: Any, *, episodes: int = EPISODES,
                world_seeds: Sequence[int] = WORLD_SEEDS, scenario: Any = None,
                fit_iterations: int = 200) -> Suite:
    """The suite of one point: the ``paper`` protocol's advection scenario, moved.

    Args:
        point: The point.
        base_world: The calibrated :class:`AdvectionDiffusionConfig`.
        episodes: Paired episodes per planner.
        world_seeds: Worlds the episodes cycle over.
        scenario: Another base scenario (tests: a tiny one); ``None``: the ``paper``
            protocol's advection scenario.
        fit_iterations: Adam steps of the dense fit that reports the world's length scales.
    """
    v = point.values
    sc = advection_scenario(protocol="paper") if scenario is None else scenario
    sc = dataclasses.replace(
        sc, config=sc.config.replace(t_max=v["mission"]),
        settings=(Setting(BASE_SPATIAL_LENGTHSCALE, v["temporal"]),),
        coverage_rows=("matched",))
    suite = Suite(f"time-awareness-{point.name}", (sc,), planners=PLANNERS,
                  episodes=episodes, seed=2024, fit_iterations=fit_iterations,
                  fit_dense_points=500, protocol="paper")
    return suite.with_world(point_world(point, base_world), tuple(world_seeds))


def run_time_awareness(out: Path | str, world_file: Path | str, *,
                       axes: Sequence[str] | None = None, episodes: int = EPISODES,
                       workers: int | None = None, progress: bool = True,
                       scenario: Any = None, world_seeds: Sequence[int] = WORLD_SEEDS,
                       fit_iterations: int = 200) -> list[Path]:
    """Run (or resume) every point, then merge and summarise.

    Args:
        out: Output directory.
        world_file: The world calibration file (``experiments calibrate-world``).
        axes: Axes to run (default all).
        episodes: Paired episodes per point.
        workers: Worker processes (``None``: the cores).
        progress: Show progress bars.
        scenario: Another base scenario (tests).
        world_seeds: Worlds the episodes cycle over.
        fit_iterations: Adam steps of each point's dense fit.

    Returns:
        The files written by :func:`summarise`.
    """
    from stipp_planner.experiments.world_calibration import calibrated_world

    out = Path(out)
    base_world = calibrated_world(world_file)
    for point in points(axes):
        suite = point_suite(point, base_world, episodes=episodes, scenario=scenario,
                            world_seeds=world_seeds, fit_iterations=fit_iterations)
        report = run_suite(suite, out / point.name, workers=workers, progress=progress)
        print(f"{point.name}: {report.computed} computed, {report.skipped} already done, "
              f"{report.failed} failed; wall time {report.wall_time:.1f} s", flush=True)
    return summarise(out)


def _merged_rows(out: Path) -> list[dict[str, str]]:
    rows = []
    for sub in sorted(p for p in out.iterdir() if p.is_dir() and "-" in p.name):
        axis, _, value = sub.name.partition("-")
        if axis not in AXES or not (sub / "episodes.csv").is_file():
            continue
        for r in read_episodes(sub / "episodes.csv"):
            if r["planner"] in (COVERAGE_PLANNER, COVERAGE_MATCHED):
                continue
            r["detail"] = f"{sub.name}/{r['detail']}"
            rows.append({**r, "axis": axis, "axis_value": value})
    return rows


def _true_lengthscales(out: Path, name: str) -> tuple[float, float]:
    import json

    path = out / name / "hyperparameter_fit.json"
    if not path.is_file():
        return math.nan, math.nan
    dense = json.loads(path.read_text(encoding="utf-8"))["advection"]["dense"]
    return float(dense["spatial_lengthscale"]), float(dense["temporal_lengthscale"])


def _point_rows(rows: list[dict[str, str]]) -> dict[tuple[str, float], list[dict[str, str]]]:
    by: dict[tuple[str, float], list[dict[str, str]]] = {}
    for r in rows:
        by.setdefault((r["axis"], float(r["axis_value"])), []).append(r)
    # The base point stands for every axis it lies on.
    for axis in AXES:
        for other, value in list(by):
            if other != axis and value == BASE[other] and (axis, BASE[axis]) not in by:
                by[(axis, BASE[axis])] = by[(other, value)]
    return by


def _statistics(out: Path, rows: list[dict[str, str]]) -> list[dict[str, Any]]:
    stats = []
    groups = _point_rows(rows)
    seeds = np.random.SeedSequence(30).spawn(max(1, len(groups)))
    for i, ((axis, value), group) in enumerate(sorted(groups.items())):
        st = {int(r["episode"]): r for r in group if r["planner"] == PLANNERS[0]}
        iig = {int(r["episode"]): r for r in group if r["planner"] == PLANNERS[1]}
        eps = sorted(set(st) & set(iig))
        rng = np.random.default_rng(seeds[i])
        source = next(iter(group))["detail"].split("/")[0]
        ls_true, lt_true = _true_lengthscales(out, source)
        line: dict[str, Any] = {"axis": axis, "value": value, "pairs": len(eps),
                                "point": source, "fitted_spatial_lengthscale": ls_true,
                                "fitted_temporal_lengthscale": lt_true,
                                "prior_temporal_lengthscale": float(
                                    group[0]["temporal_lengthscale"])}
        for m in _METRICS:
            if len(eps) >= 2:
                res = paired_test([float(st[e][m]) for e in eps],
                                  [float(iig[e][m]) for e in eps], rng=rng, n_boot=2000)
                line.update({f"{m}_st": res.mean_a, f"{m}_iig": res.mean_b,
                             f"{m}_diff": res.mean_diff, f"{m}_low": res.t_low,
                             f"{m}_high": res.t_high, f"{m}_p": res.p_value,
                             f"{m}_st_better": res.a_better})
            else:
                line.update({f"{m}_{k}": math.nan for k in
                             ("st", "iig", "diff", "low", "high", "p")})
                line[f"{m}_st_better"] = ""
        stats.append(line)
    # One family: every distinct point (the shared base counted once) and both metrics.
    distinct = {}
    for s in stats:
        distinct.setdefault(s["point"], s)
    keys = [(name, m) for name in distinct for m in _METRICS]
    adjusted = dict(zip(keys, holm_adjust([distinct[n][f"{m}_p"] for n, m in keys]),
                        strict=True))
    for s in stats:
        for m in _METRICS:
            s[f"{m}_p_holm"] = adjusted[(s["point"], m)]
        s["family_size"] = sum(not math.isnan(distinct[n][f"{m}_p"]) for n, m in keys)
    return stats


def summarise(out: Path | str) -> list[Path]:
    """Merge ``OUT/<axis>-<value>/episodes.csv``; write the table, statistics and figure.

    Returns:
        The files written.
    """
    out = Path(out)
    rows = _merged_rows(out)
    files = [out / "episodes.csv", out / "statistics.csv", out / "summary.md"]
    write_csv(files[0], rows, AXIS_COLUMNS)
    stats = _statistics(out, rows) if rows else []
    write_csv(files[1], stats, empty=("axis",))
    files[2].write_text(_markdown(stats), encoding="utf-8")
    if stats:
        files.append(_figure(stats, out / "difference_vs_axis.png"))
    return files


_UNITS = {"temporal": "prior and world l_t [time units]", "mission": "t_max [time units]",
          "domain": "domain side [map units]"}


def _markdown(stats: list[dict[str, Any]]) -> str:
    lines = [
        "# Where should time-awareness matter? IIG-ST minus IIG along three axes", "",
        "Paired episodes (5 worlds x 4), `paper` protocol on the calibrated world; prior "
        f"l_s {BASE_SPATIAL_LENGTHSCALE:g}. Differences IIG-ST - IIG (negative: IIG-ST "
        "better), mean [95 % paired t interval], Wilcoxon p and Holm-corrected p (one family: "
        "every point, both metrics). Fitted l_t: what a dense fit finds in the point's world.",
        "", "| axis | value | pairs | fitted l_t | RMSE t_max IIG-ST / IIG | diff | p | p Holm "
        "| RMSE t_all IIG-ST / IIG | diff | p | p Holm | IIG-ST better (t_max) |",
        "|---|---:|---:|---:|---|---|---:|---:|---|---|---:|---:|---:|"]
    for s in stats:
        cells = [s["axis"], cell(s["value"], "g"), str(s["pairs"]),
                 cell(s["fitted_temporal_lengthscale"], ".1f")]
        for m in _METRICS:
            cells += [f"{cell(s[f'{m}_st'], '.3f')} / {cell(s[f'{m}_iig'], '.3f')}",
                      f"{cell(s[f'{m}_diff'], '+.3f')} [{cell(s[f'{m}_low'], '+.3f')}, "
                      f"{cell(s[f'{m}_high'], '+.3f')}]",
                      cell(s[f"{m}_p"], ".3g"), cell(s[f"{m}_p_holm"], ".3g")]
        cells.append(f"{s['rmse_t_max_st_better']}/{s['pairs']}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(stats: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes_present = [a for a in AXES if any(s["axis"] == a for s in stats)]
    fig, axs = plt.subplots(1, len(axes_present), figsize=(4.2 * len(axes_present), 3.8),
                            squeeze=False)
    for ax, axis in zip(axs[0], axes_present, strict=True):
        mine = sorted((s for s in stats if s["axis"] == axis), key=lambda s: s["value"])
        x = np.array([s["value"] for s in mine], dtype=float)
        for k, (m, label, marker) in enumerate((("rmse_t_max", "RMSE t_max", "o"),
                                                ("rmse_all", "RMSE t_all", "s"))):
            y = np.array([s[f"{m}_diff"] for s in mine], dtype=float)
            lo = np.array([s[f"{m}_low"] for s in mine], dtype=float)
            hi = np.array([s[f"{m}_high"] for s in mine], dtype=float)
            shift = x * (1.0 + 0.02 * (2 * k - 1))
            ax.errorbar(shift, y, yerr=[y - lo, hi - y], marker=marker, capsize=3,
                        label=label)
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks(x)
        ax.set_xticklabels([f"{v:g}" for v in x])
        ax.set_xlabel(_UNITS[axis])
        ax.set_ylabel("IIG-ST - IIG (95 % t interval)")
        ax.set_title(axis)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
