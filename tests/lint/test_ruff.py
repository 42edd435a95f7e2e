"""ruff (pyflakes, pycodestyle at 99 columns, pydocstyle, isort) over the whole workspace."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINTED = ("src", "tests", "tools", "benchmarks", "experiments")


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff")
    assert ruff, "ruff is not on PATH: run the tests through tools/run.sh"
    result = subprocess.run(
        [ruff, "check", "--no-cache", *[d for d in LINTED if (ROOT / d).is_dir()]],
        cwd=ROOT, capture_output=True, text=True, env=os.environ.copy(),
    )
    assert result.returncode == 0, result.stdout + result.stderr
