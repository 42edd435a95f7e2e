"""Remove the shared-memory files that Fast DDS processes left behind when they died.

Fast DDS (``rmw_fastrtps_cpp``) passes local traffic through files in ``/dev/shm``: segments
(``fastrtps_<id>`` with an ``_el`` lock file) and ports (``fastrtps_port<N>``, its
``sem.fastrtps_port<N>_mutex`` and an ``_el`` / ``_sl`` lock file). A live process holds a lock
on each lock file; a killed one leaves everything behind, and a later process that opens the
same port number (ports are numbered by domain and participant, and the suite reuses both) can
inherit a broken queue: in the full suite one subscription then received nothing at all from a
writer whose other readers were served. This is what ``fastdds shm clean`` does on a normal
install (no ``fastdds`` tool ships in the PyPI wheels): a file whose lock can be taken is not in
use. A port file with no lock file at all is not open either.
"""

from __future__ import annotations

import fcntl
import os
import re
from pathlib import Path

__all__ = ["remove_stale_shm"]

_SEGMENT_LOCK = re.compile(r"^fastrtps_[0-9a-z]{16}_(el|sl)$")
_PORT_LOCK = re.compile(r"^fastrtps_port\d{1,5}_(el|sl)$")
_PORT = re.compile(r"^fastrtps_port\d{1,5}$")


def _in_use(lock_file: Path) -> bool:
    """Whether a live process holds ``lock_file`` (an exclusive lock cannot be taken)."""
    try:
        with open(lock_file, "ab") as fd:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    return False


def _remove(*paths: Path) -> int:
    gone = 0
    for path in paths:
        try:
            path.unlink()
            gone += 1
        except FileNotFoundError:
            pass
    return gone


def remove_stale_shm(shm_dir: Path = Path("/dev/shm")) -> int:
    """Remove the Fast DDS files no live process holds; returns how many were removed."""
    try:
        names = set(os.listdir(shm_dir))
    except FileNotFoundError:
        return 0
    removed = 0
    for name in sorted(names):
        lock = shm_dir / name
        if _SEGMENT_LOCK.match(name) and not _in_use(lock):
            removed += _remove(shm_dir / name[:-3], lock)
        elif _PORT_LOCK.match(name) and not _in_use(lock):
            port = name[:-3]
            removed += _remove(shm_dir / port, lock, shm_dir / f"sem.{port}_mutex")
    for name in sorted(names):
        if _PORT.match(name) and not any(f"{name}_{s}" in names for s in ("el", "sl")):
            removed += _remove(shm_dir / name, shm_dir / f"sem.{name}_mutex")
    return removed
