"""Nodes that only wire: every module and every function under ``nodes/`` fits a page budget.

Issue 24 and the house style ("a node module holds its parameter table and its wiring; what it
stores, orders and decides are objects beside the other gates"). A module past
:data:`MAX_MODULE_LINES` or a function past :data:`MAX_FUNCTION_LINES` holds logic that belongs
in a pure object of its own (with its own unit tests), not a reason to raise a limit. A module
spans its lines in the file; a function spans ``end_lineno - lineno + 1`` lines of the syntax
tree, its docstring and comments included.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

NODES = Path(__file__).resolve().parents[2] / "src" / "stipp_planner" / "stipp_planner" / "nodes"
MODULES = sorted(NODES.glob("*.py"))
#: Most lines of one module there.
MAX_MODULE_LINES = 600
#: Most lines of one function or method there.
MAX_FUNCTION_LINES = 80


def test_the_nodes_folder_is_found() -> None:
    assert {"planner_node.py", "mapper_node.py"} <= {p.name for p in MODULES}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_modules_fit_the_page_budget(path: Path) -> None:
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, (
        f"nodes/{path.name} has {lines} lines, more than {MAX_MODULE_LINES}: move what it "
        "stores, orders or decides into a module of its own beside the gates")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_functions_fit_the_page_budget(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    long = [(f"{node.name} (line {node.lineno})", node.end_lineno - node.lineno + 1)
            for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, (f"nodes/{path.name}: functions longer than {MAX_FUNCTION_LINES} lines "
                      f"{long}: split them, or move their logic into a pure object")
