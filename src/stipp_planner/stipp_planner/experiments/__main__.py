"""``python -m stipp_planner.experiments``: the ``experiments`` command (see :mod:`.cli`)."""

from __future__ import annotations

import sys

from stipp_planner.experiments.cli import main

if __name__ == "__main__":
    sys.exit(main())
