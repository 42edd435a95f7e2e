"""The files of a multi-suite study (tree budget, time-awareness): merged rows, statistics, cells.

A study runs one resumable suite per point and writes, from their merged rows, an
``episodes.csv``, a ``statistics.csv`` and a Markdown ``summary.md``; these are the pieces the
studies share.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["cell", "write_csv"]


def write_csv(path: Path, rows: Sequence[dict[str, Any]],
              fieldnames: Sequence[str] | None = None, empty: Sequence[str] = ()) -> Path:
    """Write ``rows`` to ``path``: columns ``fieldnames``, else the first row's, else ``empty``."""
    cols = list(fieldnames) if fieldnames is not None else (list(rows[0]) if rows else
                                                             list(empty))
    with path.open("w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols)
        writer.writeheader()
        writer.writerows(rows)
    return path


def cell(v: Any, spec: str) -> str:
    """A table cell: ``v`` formatted with ``spec``, ``-`` for NaN, as text if not a number."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "-" if math.isnan(f) else format(f, spec)
