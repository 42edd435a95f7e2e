"""Nodes that only wire: every function under ``nodes/`` fits a page budget.

Issue 24 and the house style ("a node module holds its parameter table and its wiring; what it
stores, orders and decides are objects beside the other gates"). A function past
:data:`MAX_FUNCTION_LINES` holds logic that belongs in a pure object of its own (with its own
unit tests), not a reason to raise a limit. Issue 24 also asks for modules of at most 600 lines;
the planner and mapper nodes are not there yet (835 and 734), so that half is still to come.
Lengths are read from the syntax tree: a function spans ``end_lineno - lineno + 1`` lines, its
docstring and comments included.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

NODES = Path(__file__).resolve().parents[2] / "src" / "stipp_planner" / "stipp_planner" / "nodes"
MODULES = sorted(NODES.glob("*.py"))
#: Most lines of one function or method there.
MAX_FUNCTION_LINES = 80


def test_the_nodes_folder_is_found() -> None:
    assert {"planner_node.py", "mapper_node.py"} <= {p.name for p in MODULES}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_functions_fit_the_page_budget(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    long = [(f"{node.name} (line {node.lineno})", node.end_lineno - node.lineno + 1)
            for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, (f"nodes/{path.name}: functions longer than {MAX_FUNCTION_LINES} lines "
                      f"{long}: split them, or move their logic into a pure object")
