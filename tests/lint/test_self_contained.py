"""The repository is self-contained: no test, doc, script or code names a path outside the clone.

Issue 24, item 5: the real data the tests and examples read live in ``data/`` (with their source
and licence); a clone in a folder with nothing beside it runs the whole suite. So no text file
of the repository may name the project's shared folder beside the clone or an absolute path of
the development machine.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: What a path outside the clone looks like here (the shared folder, the machine's work tree).
OUTSIDE = re.compile(r"\.\./shared\b|/work/|/home/[a-z]")
#: Folders and files that ship with the repository (build outputs and venvs are not).
TREES = ("src", "tests", "tools", "benchmarks", "docs", "data", ".ci")
ROOT_FILES = ("README.md", "Makefile", "pyproject.toml", "requirements.in", "colcon.meta")
BINARY = {".nc", ".png", ".npz", ".mcap", ".db3", ".so", ".pyc"}


def _text_files() -> list[Path]:
    files = [ROOT / f for f in ROOT_FILES if (ROOT / f).is_file()]
    for tree in TREES:
        files += [p for p in (ROOT / tree).rglob("*") if p.is_file()
                  and p.suffix not in BINARY and "__pycache__" not in p.parts]
    return sorted(f for f in files if f != Path(__file__).resolve())


def test_the_check_sees_the_files_and_the_patterns() -> None:
    names = {p.relative_to(ROOT).as_posix() for p in _text_files()}
    assert {"README.md", "data/README.md", "tests/support/stipp_testing.py"} <= names
    assert OUTSIDE.search("survey --netcdf ../shared/data/x.nc")
    assert OUTSIDE.search("STIPP_VENV=/work/main/.venv")
    assert not OUTSIDE.search("survey --netcdf data/oc-cci-chlor_a-oahu-monthly.nc")


def test_no_path_outside_the_clone() -> None:
    bad = []
    for path in _text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        bad += [f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: "
                f"{m.group(0)!r}" for m in OUTSIDE.finditer(text)]
    assert not bad, f"paths outside the clone: {bad}"
