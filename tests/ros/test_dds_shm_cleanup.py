"""The suite's ``/dev/shm`` clean-up removes only what no live process holds."""

from __future__ import annotations

import fcntl
from pathlib import Path

from dds_shm import remove_stale_shm


def test_only_unlocked_fast_dds_files_are_removed(tmp_path: Path) -> None:
    names = ["fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el",  # dead segment
             "fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el",  # live segment
             "fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex",  # dead
             "fastrtps_port7413", "fastrtps_port7413_sl", "sem.fastrtps_port7413_mutex",  # live
             "fastrtps_port7415", "sem.fastrtps_port7415_mutex",  # port without a lock file
             "lttng-ust-wait-6", "other_file"]
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    with open(tmp_path / "fastrtps_fedcba9876543210_el", "ab") as seg, \
            open(tmp_path / "fastrtps_port7413_sl", "ab") as port:
        fcntl.flock(seg, fcntl.LOCK_SH)
        fcntl.flock(port, fcntl.LOCK_SH)
        assert remove_stale_shm(tmp_path) == 7
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(["fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el",
                           "fastrtps_port7413", "fastrtps_port7413_sl",
                           "sem.fastrtps_port7413_mutex", "lttng-ust-wait-6", "other_file"])
