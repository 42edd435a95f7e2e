"""Test-wide checks: every run goes through tools/stipp_env.sh (venv, workspace, loopback DDS)."""

from __future__ import annotations

import os

import pytest


def pytest_sessionstart(session: pytest.Session) -> None:
    """Refuse to run with DDS able to leave loopback, or without a domain of its own."""
    if os.environ.get("STIPP_ALLOW_NETWORK") == "1":
        return
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST" or not os.environ.get(
        "ROS_DOMAIN_ID"
    ):
        pytest.exit(
            "tests must run through tools/stipp_env.sh (`make test` or `tools/run.sh pytest`): "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')!r}, "
            f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')!r}; "
            "expected 'LOCALHOST' and a number",
            returncode=4,
        )

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

# Shared helpers (process management, waiting on conditions) for every test directory.
sys.path.insert(0, str(Path(__file__).resolve().parent / "support"))


def pytest_configure(config: pytest.Config) -> None:
    """Start from a clean ``/dev/shm``: files of dead Fast DDS processes can break delivery."""
    from dds_shm import remove_stale_shm

    removed = remove_stale_shm()
    if removed:
        config.stash[_SHM_REMOVED] = removed


_SHM_REMOVED = pytest.StashKey[int]()


def pytest_report_header(config: pytest.Config) -> str:
    """Say what the clean-up removed (the header of every run)."""
    return f"stale Fast DDS shared-memory files removed: {config.stash.get(_SHM_REMOVED, 0)}"
