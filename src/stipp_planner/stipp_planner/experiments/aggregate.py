r"""Aggregate episode rows into Booth & Carpin's Table 1: mean (std) per planner and prior.

Table 1 (left, advection-diffusion; right, ocean): for each planner and fixed prior
:math:`(\ell_s, \ell_t)`, the mean over episodes and, in parentheses, the standard deviation of
the RMSE at :math:`t_{max}` and over all times and of the mean posterior variance
:math:`\overline{V}` at :math:`t_{max}` and over all times. The coverage baseline runs once per
setting, so it has no standard deviation (as in the paper). Standard deviations are sample
standard deviations (``ddof = 1``).

Planners are listed in the paper's order (IIG, IIG-ST, coverage) with IIG-ST-adaptive before
coverage; settings by :math:`\ell_s` then :math:`\ell_t`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = [
    "METRICS",
    "PLANNER_ORDER",
    "TableRow",
    "aggregate",
    "format_mean_std",
    "survey_statistics",
    "table_csv_rows",
    "table_markdown",
    "write_tables",
]

#: Metric columns of Table 1 and their headers.
METRICS: tuple[tuple[str, str], ...] = (
    ("rmse_t_max", "RMSE t_max"),
    ("rmse_all", "RMSE t_all"),
    ("variance_t_max", "V t_max"),
    ("variance_all", "V t_all"),
)
#: Row order of the planners.
PLANNER_ORDER: tuple[str, ...] = ("IIG", "IIG-ST", "IIG-adaptive", "IIG-ST-adaptive", "coverage",
                                  "coverage-matched")


@dataclass(frozen=True)
class TableRow:
    """One line of the table: a planner under one prior.

    Attributes:
        scenario: Scenario name.
        planner: Planner name.
        spatial_lengthscale: l_s.
        temporal_lengthscale: l_t.
        in_table: Whether the prior is one of the paper's Table 1 rows.
        n: Episodes aggregated.
        mean: Metric name to mean.
        std: Metric name to sample standard deviation (NaN when ``n < 2``).
    """

    scenario: str
    planner: str
    spatial_lengthscale: float
    temporal_lengthscale: float
    in_table: bool
    n: int
    mean: dict[str, float] = field(default_factory=dict)
    std: dict[str, float] = field(default_factory=dict)


def _number(row: dict[str, str], name: str) -> float:
    try:
        return float(row[name])
    except (KeyError, ValueError) as exc:
        raise InvalidInputError(
            f"episode row {row.get('scenario')}/{row.get('setting')}/{row.get('planner')}/"
            f"{row.get('episode')}: expected a number in column {name!r}, received "
            f"{row.get(name)!r}"
        ) from exc


def _mean_std(group: list[dict[str, str]], metrics: Sequence[str]
              ) -> tuple[dict[str, float], dict[str, float]]:
    """Mean and sample std (NaN for one row) of each metric over a group of CSV rows."""
    mean, std = {}, {}
    for m in metrics:
        values = np.array([_number(r, m) for r in group], dtype=float)
        mean[m] = float(values.mean())
        std[m] = float(values.std(ddof=1)) if values.size > 1 else math.nan
    return mean, std


def _order(planner: str) -> int:
    return PLANNER_ORDER.index(planner) if planner in PLANNER_ORDER else len(PLANNER_ORDER)


def aggregate(
    rows: Iterable[dict[str, str]],
    *,
    scenario: str | None = None,
    metrics: Sequence[str] = tuple(m for m, _ in METRICS),
    table_only: bool = False,
) -> list[TableRow]:
    """Mean and standard deviation of each metric per (scenario, planner, prior).

    Args:
        rows: Episode rows (``episodes.csv``), values as strings.
        scenario: Keep only this scenario.
        metrics: Columns to aggregate.
        table_only: Keep only the Table 1 priors (drop the Figure-3-only ``l_t = 200``).

    Returns:
        Table rows sorted by scenario, planner order, l_s, l_t.

    Raises:
        InvalidInputError: If a metric column is not a number.
    """
    groups: dict[tuple[str, str, float, float], list[dict[str, str]]] = {}
    in_table: dict[tuple[str, str, float, float], bool] = {}
    for row in rows:
        if scenario is not None and row["scenario"] != scenario:
            continue
        if table_only and row.get("in_table", "1") not in ("1", "True", "true"):
            continue
        key = (row["scenario"], row["planner"], _number(row, "spatial_lengthscale"),
               _number(row, "temporal_lengthscale"))
        groups.setdefault(key, []).append(row)
        in_table[key] = row.get("in_table", "1") in ("1", "True", "true")
    out = []
    for key in sorted(groups, key=lambda k: (k[0], _order(k[1]), k[1], k[2], k[3])):
        group = groups[key]
        mean, std = _mean_std(group, metrics)
        out.append(TableRow(scenario=key[0], planner=key[1], spatial_lengthscale=key[2],
                            temporal_lengthscale=key[3], in_table=in_table[key],
                            n=len(group), mean=mean, std=std))
    return out


def format_mean_std(mean: float, std: float, digits: int = 3) -> str:
    """The paper's cell format: ``"0.781 (0.066)"``, or ``"0.777"`` without a std.

    Args:
        mean: Mean.
        std: Standard deviation; NaN for a single (deterministic) run.
        digits: Decimals.

    Returns:
        The formatted cell.
    """
    if math.isnan(std):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ({std:.{digits}f})"


def table_markdown(table: Sequence[TableRow], *, metrics: Sequence[tuple[str, str]] = METRICS,
                   length_unit: str = "", time_unit: str = "") -> str:
    """Markdown table: ``planner | l_s | l_t | n | metric ...`` with mean (std) cells.

    Args:
        table: Rows from :func:`aggregate`.
        metrics: ``(column, header)`` pairs.
        length_unit: Unit of l_s for the header (optional).
        time_unit: Unit of l_t for the header (optional).

    Returns:
        The table, one line per row, with a trailing newline.
    """
    ls = f"l_s [{length_unit}]" if length_unit else "l_s"
    lt = f"l_t [{time_unit}]" if time_unit else "l_t"
    head = ["planner", ls, lt, "n"] + [h for _, h in metrics]
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join(["---"] * 4 + ["---:"] * len(metrics)) + "|"]
    for r in table:
        cells = [r.planner, f"{r.spatial_lengthscale:g}", f"{r.temporal_lengthscale:g}",
                 str(r.n)]
        cells += [format_mean_std(r.mean[m], r.std[m]) for m, _ in metrics]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table_csv_rows(table: Sequence[TableRow],
                   metrics: Sequence[str] = tuple(m for m, _ in METRICS)) -> list[dict[str, str]]:
    """Rows for a CSV version of the table: numeric mean and std columns plus the cell text."""
    out = []
    for r in table:
        row = {"scenario": r.scenario, "planner": r.planner,
               "spatial_lengthscale": f"{r.spatial_lengthscale:g}",
               "temporal_lengthscale": f"{r.temporal_lengthscale:g}",
               "in_table": str(int(r.in_table)), "n": str(r.n)}
        for m in metrics:
            row[f"{m}_mean"] = f"{r.mean[m]:.6g}"
            row[f"{m}_std"] = "" if math.isnan(r.std[m]) else f"{r.std[m]:.6g}"
            row[m] = format_mean_std(r.mean[m], r.std[m])
        out.append(row)
    return out


def survey_statistics(rows: Iterable[dict[str, str]]) -> list[TableRow]:
    """Observations, path length, planning time and episode time per scenario and planner.

    The paper reports for the informed planners ``M = 21.0, SD = 0.2`` observations and path
    lengths ``M = 1236, SD = 36``. Priors are pooled.

    Args:
        rows: Episode rows.

    Returns:
        One row per (scenario, planner); its length scales are NaN (pooled).
    """
    metrics = ("n_observations", "path_length", "plan_wall_median", "episode_wall")
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in rows:
        groups.setdefault((row["scenario"], row["planner"]), []).append(row)
    out = []
    for key in sorted(groups, key=lambda k: (k[0], _order(k[1]), k[1])):
        group = groups[key]
        mean, std = _mean_std(group, metrics)
        out.append(TableRow(scenario=key[0], planner=key[1], spatial_lengthscale=math.nan,
                            temporal_lengthscale=math.nan, in_table=True, n=len(group),
                            mean=mean, std=std))
    return out


def write_tables(rows: Sequence[dict[str, str]], out_dir: Path | str,
                 units: dict[str, tuple[str, str]] | None = None) -> list[Path]:
    """Write ``table1_<scenario>.md`` / ``.csv`` (Table 1 priors) and ``table_all_*`` (all).

    Args:
        rows: Episode rows.
        out_dir: Directory for the tables (created).
        units: Scenario name to ``(length_unit, time_unit)`` for the headers.

    Returns:
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    units = units or {}
    written = []
    for scenario in sorted({r["scenario"] for r in rows}):
        lu, tu = units.get(scenario, ("", ""))
        for stem, only in (("table1", True), ("table_all", False)):
            table = aggregate(rows, scenario=scenario, table_only=only)
            if not table:
                continue
            md = out / f"{stem}_{scenario}.md"
            md.write_text(table_markdown(table, length_unit=lu, time_unit=tu), encoding="utf-8")
            path = out / f"{stem}_{scenario}.csv"
            csv_rows = table_csv_rows(table)
            with path.open("w", encoding="utf-8", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=list(csv_rows[0]))
                writer.writeheader()
                writer.writerows(csv_rows)
            written += [md, path]
    stats = survey_statistics(rows)
    if stats:
        metrics = (("n_observations", "observations"), ("path_length", "path length"),
                   ("plan_wall_median", "plan wall median [s]"),
                   ("episode_wall", "episode wall [s]"))
        lines = ["| scenario | planner | n | " + " | ".join(h for _, h in metrics) + " |",
                 "|---|---|---|" + "---:|" * len(metrics)]
        for r in stats:
            lines.append(f"| {r.scenario} | {r.planner} | {r.n} | " + " | ".join(
                format_mean_std(r.mean[m], r.std[m], 3 if m == "plan_wall_median" else 1)
                for m, _ in metrics) + " |")
        path = out / "survey_statistics.md"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        written.append(path)
    return written
