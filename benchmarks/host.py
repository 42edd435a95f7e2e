"""What a benchmark reports about the machine it ran on: memory and load beside every figure.

These machines are shared and noisy, so every printed speed figure carries the load average
at the time, and memory figures are the process's resident set.
"""

from __future__ import annotations

import os


def rss_mb(pid: int | str = "self") -> float:
    """Resident set size of process ``pid`` (default: this one) [MiB] (``/proc/<pid>/statm``)."""
    with open(f"/proc/{pid}/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, ``"n/a"`` where the OS has none."""
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"
