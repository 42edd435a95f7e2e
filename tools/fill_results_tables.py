"""Rewrite the run-dependent numbers of docs/results.md's tables from a run directory.

Usage: python tools/fill_results_tables.py RUN_DIR [docs/results.md]

Fills, from ``RUN_DIR`` (``experiments run table1`` output): the "ours" half of every cell of the
two Table 1 tables (the paper's half is kept), and both columns of the headline paired-statistics
table. Everything else in the document is prose and is left alone. Applied to the run the
document reports, it must change nothing (that is how the formatting was checked).
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

MINUS = "\u2212"


def _num(v: float, digits: int = 3, signed: bool = False) -> str:
    text = f"{v:+.{digits}f}" if signed else f"{v:.{digits}f}"
    return text.replace("-", MINUS)


def _p(p: float) -> str:
    if p < 0.001:
        mant, exp = f"{p:.0e}".split("e")
        return f"{mant}e{MINUS}{int(exp[1:])}"
    if p < 0.01:
        return f"{p:.3f}"
    return f"{p:.2g}" if p < 0.1 else f"{p:.2f}"


def _tables(run: Path) -> dict[tuple[str, str, str, str], dict[str, str]]:
    rows = {}
    for name in ("table_all_advection.csv", "table_all_ocean.csv"):
        with open(run / name, newline="") as fh:
            for r in csv.DictReader(fh):
                key = (r["scenario"], r["planner"], str(int(float(r["spatial_lengthscale"]))),
                       str(int(float(r["temporal_lengthscale"]))))
                rows[key] = r
    return rows


def _stats(run: Path) -> dict[tuple[str, str, str, str, str], dict[str, str]]:
    with open(run / "statistics.csv", newline="") as fh:
        return {(r["scenario"], r["setting"], r["metric"], r["planner_a"], r["planner_b"]): r
                for r in csv.DictReader(fh)}


def _cell(ours: str, old: str) -> str:
    """Replace the part before ' / ' (or the whole cell without a paper value)."""
    return f"{ours} / {old.split(' / ', 1)[1]}" if " / " in old else ours


def _stat_text(r: dict[str, str]) -> str:
    text = (f"{_num(float(r['mean_diff']), signed=True)} [{_num(float(r['t_low']), signed=True)}"
            f", {_num(float(r['t_high']), signed=True)}], p = {_p(float(r['p_value']))}")
    return f"**{text}**" if float(r["p_value"]) < 0.05 else text


def fill(doc: str, run: Path) -> str:
    """The document with its tables filled from ``run``."""
    tab, stats = _tables(run), _stats(run)
    metrics = ("rmse_t_max", "rmse_all", "variance_t_max", "variance_all")
    out, section = [], ""
    for line in doc.splitlines():
        if line.startswith("## "):
            section = line
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith(
            "| ") else []
        if section.startswith("## Table 1, advection") and cells and cells[0] in (
                "IIG", "IIG-ST", "IIG-ST-adaptive", "coverage") and len(cells) == 7:
            r = tab[("advection", cells[0], cells[1], cells[2])]
            cells[3:] = [_cell(r[m], c) for m, c in zip(metrics, cells[3:], strict=True)]
            line = "| " + " | ".join(cells) + " |"
        elif section.startswith("## Table 1, ocean") and cells and cells[0] in (
                "IIG", "IIG-ST", "IIG-ST-adaptive", "coverage") and len(cells) == 6:
            r = tab[("ocean", cells[0], cells[1], "100")]
            cells[2:] = [_cell(r[m], c) for m, c in zip(metrics, cells[2:], strict=True)]
            line = "| " + " | ".join(cells) + " |"
        elif section.startswith("## Paired statistics") and cells and (
                cells[0].startswith("adv. (") or cells[0].startswith("ocean l_s")):
            if cells[0].startswith("adv."):
                ls, lt = re.findall(r"\d+", cells[0])
                scenario, setting = "advection", f"ls{ls}-lt{lt}"
            else:
                scenario, setting = "ocean", f"ls{re.findall(r'[0-9]+', cells[0])[0]}-lt100"
            metric = {"RMSE t_max": "rmse_t_max", "RMSE t_all": "rmse_all"}[cells[1]]
            cells[2] = _stat_text(stats[(scenario, setting, metric, "IIG-ST", "IIG")])
            cells[3] = _stat_text(stats[(scenario, setting, metric, "IIG-ST", "coverage")])
            line = "| " + " | ".join(cells) + " |"
        out.append(line)
    return "\n".join(out) + ("\n" if doc.endswith("\n") else "")


def main(argv: list[str]) -> int:
    """Rewrite the document in place."""
    run = Path(argv[1])
    default = Path(__file__).resolve().parents[1] / "docs" / "results.md"
    path = Path(argv[2]) if len(argv) > 2 else default
    doc = path.read_text()
    new = fill(doc, run)
    path.write_text(new)
    changed = sum(a != b for a, b in zip(doc.splitlines(), new.splitlines(), strict=True))
    print(f"{path}: {changed} table lines changed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
