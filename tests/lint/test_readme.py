"""The README stays a front page (issue 24, item 5): the two commands first, at most 150 lines.

Details belong in ``docs/guide.md``; figures and their history in ``docs/performance.md``.
"""

from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
MAX_LINES = 150


def test_readme_is_at_most_150_lines() -> None:
    n = len(README.read_text().splitlines())
    assert n <= MAX_LINES, (
        f"README.md has {n} lines (at most {MAX_LINES}); move details to docs/guide.md")


def test_readme_opens_with_the_two_commands() -> None:
    first_block = README.read_text().split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert [line.split()[:2] for line in first_block] == [["make", "survey"], ["make", "test"]]
