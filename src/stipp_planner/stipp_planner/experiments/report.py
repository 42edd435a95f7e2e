"""Turn a run directory into tables, statistics, figures and a ``summary.md``.

Booth & Carpin, Table 1 and Figures 2-4: :func:`write_report` reads ``episodes.csv`` (see
:mod:`.runner`) and writes, next to it,

* ``table1_<scenario>.md/.csv`` (the Table 1 priors) and ``table_all_<scenario>.md/.csv``
  (also Figure 3's ``l_t = 200``), mean (std) as in the paper (:mod:`.aggregate`);
* ``survey_statistics.md``: observations, path length, planning time per planner;
* ``statistics.md/.csv``: paired IIG-ST vs IIG tests and one-sample tests against coverage
  (:mod:`.statistics`);
* in ``summary.md``, the paper's Table 1 and the orderings and ratios of the planners, paper
  vs ours (:mod:`.paper`);
* ``figures/*.png`` (:mod:`.plots`);
* ``summary.md``: all of the above in one page with the offline hyperparameter fits and the
  wall time of every run.
"""

from __future__ import annotations

import json
from pathlib import Path

from stipp_planner.errors import InvalidInputError
from stipp_planner.experiments.aggregate import aggregate, table_markdown, write_tables
from stipp_planner.experiments.paper import (
    ordering_comparison,
    ordering_markdown,
    side_by_side_markdown,
)
from stipp_planner.experiments.plots import make_figures
from stipp_planner.experiments.runner import read_episodes
from stipp_planner.experiments.statistics import write_statistics

__all__ = ["fit_markdown", "write_report"]


def _units(out: Path) -> dict[str, tuple[str, str]]:
    path = out / "suite.json"
    if not path.is_file():
        return {}
    doc = json.loads(path.read_text(encoding="utf-8"))
    return {sc["name"]: (sc["length_unit"], sc["time_unit"])
            for sc in doc["fingerprint"]["scenarios"]}


def fit_markdown(fits: dict[str, dict]) -> str:
    """Markdown table of the offline hyperparameter fits (``hyperparameter_fit.json``)."""
    lines = ["| scenario | design | points | l_s | l_t | outputscale | noise variance | "
             "mean | -MLL / point |", "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name in sorted(fits):
        fit = fits[name]
        for design in ("coverage", "dense"):
            if design not in fit:
                continue
            f = fit[design]
            lines.append(
                f"| {name} | {design} | {f['n_points']} | "
                f"{f['spatial_lengthscale']:.4g} {fit.get('length_unit', '')} | "
                f"{f['temporal_lengthscale']:.4g} {fit.get('time_unit', '')} | "
                f"{f['outputscale']:.3g} | {f['noise_variance']:.3g} | {f['mean']:.3g} | "
                f"{f['loss']:.3f} |")
    return "\n".join(lines) + "\n"


def write_report(out_dir: Path | str, *, figures: bool = True) -> list[Path]:
    """Write every table, the statistics, the figures and ``summary.md`` of a run.

    Args:
        out_dir: Run directory with ``episodes.csv``.
        figures: Also draw the PNGs.

    Returns:
        The files written.

    Raises:
        InvalidInputError: If the directory has no episodes.
    """
    out = Path(out_dir)
    rows = read_episodes(out / "episodes.csv")
    if not rows:
        raise InvalidInputError(f"{out}: no episodes.csv rows to report")
    units = _units(out)
    written = write_tables(rows, out, units)
    written += write_statistics(rows, out)
    if figures:
        written += make_figures(out, rows, time_units={k: v[1] for k, v in units.items()})

    parts = [f"# Results: {out.name}\n"]
    runs_path = out / "runs.jsonl"
    if runs_path.is_file():
        parts.append("## Runs\n\n| finished | suite | episodes | workers | computed | skipped "
                     "| failed | wall time [s] |\n|---|---|---:|---:|---:|---:|---:|---:|")
        for line in runs_path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                r = json.loads(line)
                parts.append(f"| {r['finished']} | {r['suite']} | {r['episodes']} | "
                             f"{r['workers']} | {r['computed']} | {r['skipped']} | "
                             f"{r['failed']} | {r['wall_time_s']} |")
        parts.append("")
    fit_path = out / "hyperparameter_fit.json"
    if fit_path.is_file():
        parts.append("## Offline hyperparameter fits (Adam, exact marginal likelihood)\n")
        parts.append(fit_markdown(json.loads(fit_path.read_text(encoding="utf-8"))))
    for scenario in sorted({r["scenario"] for r in rows}):
        lu, tu = units.get(scenario, ("", ""))
        parts.append(f"## Table 1, {scenario}\n")
        parts.append(table_markdown(aggregate(rows, scenario=scenario, table_only=True),
                                    length_unit=lu, time_unit=tu))
        extra = aggregate(rows, scenario=scenario)
        if len(extra) != len(aggregate(rows, scenario=scenario, table_only=True)):
            parts.append(f"All priors of {scenario} (with Figure 3's l_t = 200):\n")
            parts.append(table_markdown(extra, length_unit=lu, time_unit=tu))
        parts.append(f"Ours / the paper's Table 1, {scenario}:\n")
        parts.append(side_by_side_markdown(rows, scenario))
        comparison = ordering_comparison(rows, scenario)
        if comparison:
            parts.append(f"Orderings (lower is better) and ratios, paper vs ours, {scenario}:\n")
            parts.append(ordering_markdown(comparison))
    stats = out / "survey_statistics.md"
    if stats.is_file():
        parts.append("## Surveys\n")
        parts.append(stats.read_text(encoding="utf-8"))
    parts.append("## Paired statistics\n")
    parts.append((out / "statistics.md").read_text(encoding="utf-8"))
    if figures:
        parts.append("## Figures\n")
        for p in written:
            if p.suffix == ".png":
                parts.append(f"![{p.stem}]({p.relative_to(out).as_posix()})\n")
    summary = out / "summary.md"
    summary.write_text("\n".join(parts), encoding="utf-8")
    written.append(summary)
    return written
