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
