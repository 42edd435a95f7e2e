"""Where a run ran: the commit, whether the tree was dirty, the CPU and the native kernel build.

Issue 30: every experiment run records these in its metadata (``runs.jsonl`` of a suite, the
calibration file), so a result can be traced to the code and the machine that made it. No
paper section: reproducibility bookkeeping.
"""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["cpu_model", "git_state", "run_metadata"]

#: Tracked directories that runs write into; a change there does not make the code dirty.
_OUTPUT_DIRS = ("docs/",)


def git_state(path: Path | str | None = None) -> dict[str, Any]:
    """The commit of the repository holding ``path`` and whether its code is dirty.

    Dirty: a tracked file outside ``docs/`` differs from the commit (``docs/`` holds the
    results pages and run data that runs themselves write).

    Args:
        path: A file or directory inside the clone; ``None``: this module's.

    Returns:
        ``{"commit": hex or None, "dirty": bool or None}`` (None when git or the clone is not
        there, e.g. an installed wheel).
    """
    here = Path(path if path is not None else __file__).resolve()
    cwd = here if here.is_dir() else here.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                                text=True, timeout=30, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                cwd=cwd, capture_output=True, text=True, timeout=30,
                                check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    # Results pages and run data (docs/) are what runs write, not the code they ran.
    changed = [line[3:] for line in status.splitlines() if line.strip()]
    return {"commit": commit or None,
            "dirty": any(not p.startswith(_OUTPUT_DIRS) for p in changed)}


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else :func:`platform.processor`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _kernel_build() -> str:
    try:
        from stipp_planner.gp import native
    except ImportError as exc:  # torch missing: no GP at all
        return f"unavailable ({exc})"
    return native.describe()


def run_metadata(path: Path | str | None = None) -> dict[str, Any]:
    """Commit, dirty flag, CPU model and native kernel build of this process's code.

    Args:
        path: A path inside the clone whose commit is asked; ``None``: this module's.

    Returns:
        ``{"commit", "dirty", "cpu_model", "kernel_build", "python"}``.
    """
    return {**git_state(path), "cpu_model": cpu_model(), "kernel_build": _kernel_build(),
            "python": platform.python_version()}
