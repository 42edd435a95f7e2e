"""An append-only JSON-lines log of scored candidates, the resumable record of a search.

Each line is one record, written and fsynced before the next is started, so a killed search
loses at most the candidate it was scoring and a rerun skips every record already there. A
line cut by the kill is skipped on reading. Records carry the id of the search they belong to
(a changed grid or setup starts a new one in the same file).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ["append_record", "read_records"]


def read_records(path: Path, key: str, value: str) -> list[dict[str, Any]]:
    """The records of ``path`` whose ``key`` is ``value``, in file order (none: no file)."""
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:  # a line cut by a kill
            continue
        if rec.get(key) == value:
            out.append(rec)
    return out


def append_record(path: Path, rec: dict[str, Any]) -> None:
    """Append ``rec`` as one line and force it to disk."""
    with path.open("a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
