"""Merge run directories of the two half suites into one that ``experiments report`` reads.

Booth & Carpin, Table 1: ``table1-advection`` and ``table1-ocean`` together are the ``table1``
suite. ``experiments report`` takes one run directory, so this script builds one from the
two halves. It concatenates the ``episodes.csv`` rows (one header) and the ``runs.jsonl``
lines, merges ``hyperparameter_fit.json`` (keyed by scenario) and the scenario lists of
``suite.json``, and links each half's ``episodes/<scenario>`` detail directory. The merged
directory is for reporting only. Do not resume a suite in it.

Usage::

    python tools/merge_halves.py results/table1-advection results/table1-ocean results/table1-rerun
    tools/run.sh experiments report results/table1-rerun
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path


def merge(sources: list[Path], out: Path) -> int:
    """Write the merged run directory ``out`` and return the number of episode rows."""
    if out.exists():
        shutil.rmtree(out)
    (out / "episodes").mkdir(parents=True)
    header: str | None = None
    rows: list[str] = []
    fits: dict = {}
    runs: list[str] = []
    suite: dict | None = None
    names: list[str] = []
    for src in sources:
        lines = (src / "episodes.csv").read_text(encoding="utf-8").splitlines()
        if header is None:
            header = lines[0]
        if lines[0] != header:
            raise SystemExit(f"{src}: episodes.csv columns differ from the first directory's")
        rows += lines[1:]
        fits.update(json.loads((src / "hyperparameter_fit.json").read_text(encoding="utf-8")))
        runs += [line for line in (src / "runs.jsonl").read_text(encoding="utf-8").splitlines()
                 if line.strip()]
        doc = json.loads((src / "suite.json").read_text(encoding="utf-8"))
        names.append(doc["fingerprint"]["name"])
        if suite is None:
            suite = doc
        else:
            suite["fingerprint"]["scenarios"] += doc["fingerprint"]["scenarios"]
        for sub in (src / "episodes").iterdir():
            (out / "episodes" / sub.name).symlink_to(sub.resolve())
    assert header is not None and suite is not None
    suite["fingerprint"]["name"] = "+".join(names)
    (out / "episodes.csv").write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    (out / "hyperparameter_fit.json").write_text(json.dumps(fits, indent=1) + "\n",
                                                 encoding="utf-8")
    (out / "runs.jsonl").write_text("\n".join(runs) + "\n", encoding="utf-8")
    (out / "suite.json").write_text(json.dumps(suite, indent=1) + "\n", encoding="utf-8")
    return len(rows)


if __name__ == "__main__":
    if len(sys.argv) < 4:
        raise SystemExit("usage: merge_halves.py RUN_DIR RUN_DIR [...] OUT_DIR")
    n = merge([Path(p) for p in sys.argv[1:-1]], Path(sys.argv[-1]))
    print(f"merged {n} episode rows into {sys.argv[-1]}")
