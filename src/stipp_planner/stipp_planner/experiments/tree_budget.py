"""Tree-budget sensitivity (issue 13, item 2): does time-awareness pay once trees are large?

Booth & Carpin stop a plan when the predicted mean variance reaches 0.15 (Sec. IV-A), which
never happens with 21 samples, so their trees ended on a cap the paper does not state. This
study reruns IIG-ST and IIG on the ``paper`` protocol's advection scenario with the tree budget
(iterations per planning call, ``max_iterations``; the node count follows, see
``tree_size_median``) as the only thing that moves: step, near radius, batch size and every
other choice stay those of :data:`~stipp_planner.experiments.suites.PAPER_CHOICES`. Per budget
and setting it reports the paired IIG-ST - IIG differences of RMSE t_max and t_all (mean, 95 %
Student-t interval, Wilcoxon p; :mod:`~stipp_planner.experiments.statistics`), the planning
time per call, the mean path length and observation count, and a figure of the difference
against the budget.

Each (setting, budget) pair runs as its own resumable suite in ``OUT/budget-<B>-<setting>/``
(:func:`run_suite`, so Ctrl-C and a rerun resume, and a study can grow by settings, budgets or
episodes), settings in turn and each setting's budgets smallest first, so an interrupted study
has whole settings; ``OUT/episodes.csv`` merges their informed rows with a ``tree_budget``
column, and ``OUT/summary.md``, ``OUT/statistics.csv`` and ``OUT/difference_vs_budget.png`` are
written from it. The offline hyperparameter fit every suite reports runs with a token budget
here (20 Adam steps; it is reported, never used for planning).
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
from stipp_planner.experiments.statistics import paired_test
from stipp_planner.experiments.study_files import cell, write_csv
from stipp_planner.experiments.suites import (
    COVERAGE_MATCHED,
    COVERAGE_PLANNER,
    Scenario,
    Setting,
    Suite,
    advection_scenario,
)

__all__ = ["BUDGETS", "QUICK_BUDGETS", "SETTINGS", "budget_suite", "parse_setting",
           "run_tree_budget", "summarise"]

#: Tree budgets [iterations per planning call] of the full study.
BUDGETS: tuple[int, ...] = (50, 200, 1000, 4000)
#: Budgets and settings of ``--quick``.
QUICK_BUDGETS: tuple[int, ...] = (50, 200, 1000)
#: (l_s, l_t) settings of the full study (``--quick``: the first only).
SETTINGS: tuple[tuple[float, float], ...] = ((30.0, 20.0), (30.0, 100.0), (100.0, 20.0))
#: The planners compared (IIG-ST minus IIG).
PLANNERS: tuple[str, str] = ("IIG-ST", "IIG")
#: Columns of the merged ``episodes.csv``: the suites' columns and the budget.
BUDGET_COLUMNS: tuple[str, ...] = (*COLUMNS, "tree_budget")
_METRICS = ("rmse_t_max", "rmse_all")


def parse_setting(text: str) -> tuple[float, float]:
    """``"30:20"`` -> ``(30.0, 20.0)``.

    Raises:
        ConfigError: If the text is not two positive numbers separated by a colon.
    """
    parts = text.split(":")
    try:
        ls, lt = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"a setting is LS:LT, e.g. 30:20, got {text!r}") from None
    if not (ls > 0 and lt > 0 and math.isfinite(ls) and math.isfinite(lt)):
        raise ConfigError(f"a setting's length scales must be positive, got {text!r}")
    return ls, lt


def budget_suite(budget: int, settings: Sequence[tuple[float, float]], episodes: int,
                 seed: int = 2024, scenario: Scenario | None = None) -> Suite:
    """The ``paper`` protocol's advection scenario with ``budget`` iterations per plan.

    The suite's coverage run (every suite has one) keeps a single row, at the informed median;
    the study does not use it.

    Args:
        budget: Iterations per planning call.
        settings: ``(l_s, l_t)`` pairs.
        episodes: Paired episodes per planner and setting.
        seed: Suite seed (the suites' 2024: episode ``i`` is Table 1's episode ``i``).
        scenario: Another scenario to move the budget of (tests: a tiny one); ``None`` for
            the ``paper`` protocol's advection scenario.

    Raises:
        ConfigError: If the budget is not a positive integer or no setting is given.
    """
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError(f"tree budget must be a positive integer, got {budget!r}")
    if not settings:
        raise ConfigError("tree-budget study needs at least one (l_s, l_t) setting")
    sc = advection_scenario(protocol="paper") if scenario is None else scenario
    sc = dataclasses.replace(sc, config=sc.config.replace(max_iterations=budget),
                             settings=tuple(Setting(float(a), float(b)) for a, b in settings),
                             coverage_rows=("matched",))
    return Suite(f"tree-budget-{budget}", (sc,), planners=PLANNERS, episodes=episodes,
                 seed=seed, fit_iterations=20, fit_dense_points=50, protocol="paper")


def run_tree_budget(out: Path | str, *, budgets: Sequence[int] = BUDGETS,
                    settings: Sequence[tuple[float, float]] = SETTINGS, episodes: int = 20,
                    workers: int | None = None, progress: bool = True,
                    scenario: Scenario | None = None) -> list[Path]:
    """Run (or resume) every setting and budget, then merge and summarise.

    Settings run in turn, each one's budgets smallest first.

    Returns:
        The files written by :func:`summarise`.
    """
    out = Path(out)
    for setting in settings:
        for budget in sorted(budgets):
            suite = budget_suite(int(budget), [setting], episodes, scenario=scenario)
            key = suite.scenarios[0].settings[0].key
            report = run_suite(suite, out / f"budget-{budget}-{key}", workers=workers,
                               progress=progress)
            print(f"tree budget {budget}, {key}: {report.computed} computed, "
                  f"{report.skipped} already done, {report.failed} failed; wall time "
                  f"{report.wall_time:.1f} s", flush=True)
    return summarise(out)


def _merged_rows(out: Path) -> list[dict[str, str]]:
    rows = []
    for sub in sorted(out.glob("budget-*"), key=lambda p: (int(p.name.split("-")[1]), p.name)):
        budget = sub.name.split("-")[1]
        for r in read_episodes(sub / "episodes.csv"):
            if r["planner"] in (COVERAGE_PLANNER, COVERAGE_MATCHED):
                continue
            r["detail"] = f"{sub.name}/{r['detail']}"
            rows.append({**r, "tree_budget": budget})
    return rows


def summarise(out: Path | str) -> list[Path]:
    """Merge ``OUT/budget-*/episodes.csv`` and write the table, statistics and figure.

    Returns:
        The files written.
    """
    out = Path(out)
    rows = _merged_rows(out)
    files = [out / "episodes.csv", out / "statistics.csv", out / "summary.md"]
    write_csv(files[0], rows, BUDGET_COLUMNS)
    stats = _statistics(rows)
    write_csv(files[1], stats, empty=("tree_budget",))
    files[2].write_text(_markdown(stats), encoding="utf-8")
    if stats:
        files.append(_figure(stats, out / "difference_vs_budget.png"))
    return files


def _mean(rows: list[dict[str, str]], col: str) -> float:
    vals = [float(r[col]) for r in rows if r[col] != ""]
    return float(np.mean(vals)) if vals else math.nan


def _statistics(rows: list[dict[str, str]]) -> list[dict[str, Any]]:
    groups: dict[tuple[int, str], dict[str, dict[int, dict[str, str]]]] = {}
    for r in rows:
        key = (int(r["tree_budget"]), r["setting"])
        groups.setdefault(key, {}).setdefault(r["planner"], {})[int(r["episode"])] = r
    out = []
    seeds = np.random.SeedSequence(13).spawn(max(1, len(groups)))
    for (budget, setting), by in sorted(groups.items()):
        st, iig = by.get(PLANNERS[0], {}), by.get(PLANNERS[1], {})
        eps = sorted(set(st) & set(iig))
        rng = np.random.default_rng(seeds.pop(0))
        one = (st or iig)[next(iter(st or iig))]
        line: dict[str, Any] = {
            "tree_budget": budget, "setting": setting,
            "spatial_lengthscale": one["spatial_lengthscale"],
            "temporal_lengthscale": one["temporal_lengthscale"], "pairs": len(eps)}
        for m in _METRICS:
            if len(eps) >= 2:
                res = paired_test([float(st[e][m]) for e in eps],
                                  [float(iig[e][m]) for e in eps], rng=rng, n_boot=2000)
                line.update({f"{m}_diff": res.mean_diff, f"{m}_low": res.t_low,
                             f"{m}_high": res.t_high, f"{m}_p": res.p_value,
                             f"{m}_st_better": res.a_better})
            else:
                line.update({f"{m}_{k}": math.nan for k in ("diff", "low", "high", "p")})
                line[f"{m}_st_better"] = ""
        for planner, group in ((PLANNERS[0], st), (PLANNERS[1], iig)):
            g = list(group.values())
            tag = "st" if planner == PLANNERS[0] else "iig"
            line.update({
                f"{tag}_episodes": len(g),
                f"{tag}_plan_wall_median": _mean(g, "plan_wall_median"),
                f"{tag}_tree_size_median": _mean(g, "tree_size_median"),
                f"{tag}_path_length": _mean(g, "path_length"),
                f"{tag}_n_observations": _mean(g, "n_observations"),
                f"{tag}_episode_wall": _mean(g, "episode_wall"),
            })
        out.append(line)
    return out


def _markdown(stats: list[dict[str, Any]]) -> str:
    lines = [
        "# Tree-budget sensitivity: IIG-ST minus IIG (paired episodes)", "",
        "Budget = iterations per planning call (`max_iterations`); `paper` protocol otherwise. "
        "Differences are IIG-ST - IIG (negative: IIG-ST better), mean [95 % t interval], "
        "Wilcoxon p. Planning time per call, tree size, path and observations are means over "
        "episodes of each episode's median (time, size) or total.", "",
        "| budget | setting | pairs | RMSE t_max diff | p | RMSE t_all diff | p | "
        "plan s/call ST / IIG | nodes ST / IIG | path ST / IIG | obs ST / IIG | "
        "episode s ST / IIG |",
        "|---:|---|---:|---|---:|---|---:|---|---|---|---|---|"]
    for s in stats:
        cells = [str(s["tree_budget"]), s["setting"], str(s["pairs"])]
        for m in _METRICS:
            cells.append(f"{cell(s[f'{m}_diff'], '+.3f')} [{cell(s[f'{m}_low'], '+.3f')}, "
                         f"{cell(s[f'{m}_high'], '+.3f')}]")
            cells.append(cell(s[f"{m}_p"], ".3g"))
        for col, spec in (("plan_wall_median", ".2f"), ("tree_size_median", ".0f"),
                          ("path_length", ".0f"), ("n_observations", ".1f"),
                          ("episode_wall", ".1f")):
            cells.append(f"{cell(s[f'st_{col}'], spec)} / {cell(s[f'iig_{col}'], spec)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(stats: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    for ax, m, title in zip(axes, _METRICS, ("RMSE t_max", "RMSE t_all"), strict=True):
        for setting in sorted({s["setting"] for s in stats}):
            mine = sorted((s for s in stats if s["setting"] == setting),
                          key=lambda s: s["tree_budget"])
            x = np.array([s["tree_budget"] for s in mine], dtype=float)
            y = np.array([s[f"{m}_diff"] for s in mine], dtype=float)
            lo = np.array([s[f"{m}_low"] for s in mine], dtype=float)
            hi = np.array([s[f"{m}_high"] for s in mine], dtype=float)
            ax.errorbar(x, y, yerr=[y - lo, hi - y], marker="o", capsize=3, label=setting)
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("tree budget [iterations per planning call]")
        ax.set_ylabel(f"IIG-ST - IIG, {title}")
        ax.set_title(f"{title} (95 % t interval; < 0: IIG-ST better)")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
