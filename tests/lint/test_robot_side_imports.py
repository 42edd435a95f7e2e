"""The house's floors: every import goes down a declared order of folders, and none goes round.

Issue 24 and the house style ("wings, not lists: code that runs on the robot, code that
simulates a world and drives headless surveys, and code that runs experiments live in separate
folders, each importing only downward"). Every ``import`` of every module is read from its
syntax tree, those inside functions and under ``TYPE_CHECKING`` included, and checked against
:data:`LAYERS`, a list of floors of folders, lowest first:

* an import may go to a folder on the same floor or a lower one, never to a higher one;
* no cycle, neither between modules nor between folders;
* the robot side (:data:`ROBOT_SIDE`: the GP, geodesy, bag I/O, metrics, the planning
  algorithm) never imports the simulator, and the nodes reach it only from inside functions (a
  ``land_mask`` that names a simulated world), so importing a node loads nothing of it
  (``tests/nodes/test_without_simulator.py`` runs planner and mapper with it absent);
* the package manifests say the same;
* no import names the old home of the contract (``stipp_field_sim.errors`` and the like).

The rule is by folder: a new module under ``gp/``, ``geo/``, ``planning/`` or ``nodes/`` is
held to its folder's floor without being listed here.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: Import name -> source folder of each Python package of the workspace.
PACKAGES = {
    "stipp_contract": ROOT / "src" / "stipp_msgs" / "stipp_contract",
    "stipp_field_sim": ROOT / "src" / "stipp_field_sim" / "stipp_field_sim",
    "stipp_planner": ROOT / "src" / "stipp_planner" / "stipp_planner",
}
#: Scripts that import the packages but are no package: the top floor.
SCRIPTS = {
    "launch": ROOT / "src" / "stipp_planner" / "launch",
    "tools": ROOT / "tools",
}

#: The floors, lowest first; each names folders (a package, or a package's subfolder).
#: ``stipp_planner`` alone is the planner package's own modules (``errors``).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("stipp_contract",),                                        # the shared contract
    ("stipp_field_sim",),                                       # the simulator
    ("stipp_planner",),                                         # the planner's errors
    ("stipp_planner.gp", "stipp_planner.geo"),                  # GP, information, geodesy
    ("stipp_planner.bag", "stipp_planner.evaluation"),          # bag I/O, metrics
    ("stipp_planner.planning",),                                # the robot's planner
    ("stipp_planner.simulation",),                              # headless simulated surveys
    ("stipp_planner.experiments", "stipp_planner.nodes"),       # experiments, ROS nodes
    ("launch", "tools"),                                        # launch files, scripts
)
#: Folders that run on the robot and never import the simulator.
ROBOT_SIDE = ("stipp_planner.gp", "stipp_planner.geo", "stipp_planner.bag",
              "stipp_planner.evaluation", "stipp_planner.planning")
#: Folders that reach the simulator only from inside functions.
NODES = ("stipp_planner.nodes",)
#: What the robot side must not load.
SIMULATED = ("stipp_field_sim", "stipp_planner.simulation", "stipp_planner.experiments")

FLOOR = {folder: i for i, floor in enumerate(LAYERS) for folder in floor}


def _modules() -> dict[str, Path]:
    out = {}
    for name, base in PACKAGES.items():
        for path in base.rglob("*.py"):
            parts = (name, *path.relative_to(base).with_suffix("").parts)
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    for name, base in SCRIPTS.items():
        for path in base.glob("*.py"):
            out[f"{name}:{path.name}"] = path
    return out


MODULES = _modules()


def folder_of(module: str) -> str:
    """The folder of :data:`LAYERS` a module belongs to."""
    if ":" in module:
        return module.split(":")[0]
    parts = module.split(".")
    if parts[0] != "stipp_planner":
        return parts[0]
    sub = ".".join(parts[:2])
    is_package_dir = (PACKAGES["stipp_planner"] / parts[1]).is_dir() if len(parts) > 1 else False
    return sub if is_package_dir else "stipp_planner"


def _resolve(name: str) -> str | None:
    """The workspace module ``name`` names (its longest known prefix), None if foreign."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


@cache
def imports(module: str) -> tuple[tuple[str, int, bool], ...]:
    """``(imported module, line, inside a function)`` of every workspace import of ``module``.

    ``from package import name`` counts as an import of ``package.name`` when that is a module,
    else of ``package``; a package's own ``__init__`` run by Python on the way is not counted.
    """
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"), str(MODULES[module]))
    out: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                      ast.Lambda))
            names: list[str] = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.module and not child.level:
                names = [f"{child.module}.{a.name}" if f"{child.module}.{a.name}" in MODULES
                         else child.module for a in child.names]
            for name in names:
                target = _resolve(name)
                if target is not None and target != module:
                    out.append((target, child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return tuple(out)


def test_every_module_has_a_floor() -> None:
    assert {"stipp_planner.planning", "stipp_planner.nodes", "stipp_planner.simulation",
            "stipp_planner.gp", "stipp_field_sim", "stipp_contract"} <= {
                folder_of(m) for m in MODULES}
    homeless = sorted(m for m in MODULES if folder_of(m) not in FLOOR)
    assert not homeless, f"modules in a folder that LAYERS does not place: {homeless}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_goes_up(module: str) -> None:
    here = FLOOR[folder_of(module)]
    up = [f"line {line}: {target} ({folder_of(target)})" for target, line, _ in imports(module)
          if FLOOR[folder_of(target)] > here]
    assert not up, (f"{module} ({folder_of(module)}, floor {here}) imports from a higher "
                    f"floor: {up}")


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_no_module_cycle() -> None:
    edges = {m: {t for t, _, _ in imports(m)} for m in MODULES}
    assert not _cycles(edges), f"modules that import each other (a cycle): {_cycles(edges)}"


def test_no_folder_cycle() -> None:
    edges: dict[str, set[str]] = {}
    for m in MODULES:
        edges.setdefault(folder_of(m), set()).update(
            folder_of(t) for t, _, _ in imports(m) if folder_of(t) != folder_of(m))
    assert not _cycles(edges), f"folders that import each other (a cycle): {_cycles(edges)}"


def _simulated(target: str) -> bool:
    return any(target == s or target.startswith(s + ".") for s in SIMULATED)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if folder_of(m) in ROBOT_SIDE))
def test_the_robot_side_never_imports_the_simulator(module: str) -> None:
    bad = [f"line {line}: {target}" for target, line, _ in imports(module) if _simulated(target)]
    assert not bad, f"{module} runs on the robot and imports the simulated side: {bad}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if folder_of(m) in NODES))
def test_the_nodes_load_the_simulator_only_when_asked(module: str) -> None:
    bad = [f"line {line}: {target}" for target, line, lazy in imports(module)
           if _simulated(target) and not lazy]
    assert not bad, f"{module} imports the simulated side at module level: {bad}"


def test_the_rules_can_fail() -> None:
    """The checks see imports inside functions and resolve ``from package import module``."""
    lazy = [(t, lazy) for t, _, lazy in imports("stipp_planner.nodes.world_land")]
    assert ("stipp_field_sim.worlds", True) in lazy
    assert FLOOR[folder_of("stipp_planner.simulation.survey_cli")] > FLOOR[
        folder_of("stipp_planner.planning.iig_tree")]
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]


def exec_depends(package: str) -> set[str]:
    root = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    return {e.text for e in root.iter("exec_depend")}


def test_the_manifests_say_the_same() -> None:
    assert "stipp_field_sim" not in exec_depends("stipp_planner")
    assert "stipp_msgs" in exec_depends("stipp_planner")
    assert "stipp_msgs" in exec_depends("stipp_field_sim")
    assert "stipp_planner" not in exec_depends("stipp_field_sim")
    cmake = (ROOT / "src" / "stipp_msgs" / "CMakeLists.txt").read_text()
    assert "ament_python_install_package(stipp_contract)" in cmake


#: Modules that moved from stipp_field_sim to stipp_contract (no alias is left behind).
MOVED = ("errors", "ros_io", "segments", "callback_guard")
SOURCES = sorted(p for d in ("src", "tests", "tools", "benchmarks")
                 for p in (ROOT / d).rglob("*.py") if "install" not in p.parts)


def test_no_import_names_the_old_home_of_the_contract() -> None:
    """Every import of the contract names ``stipp_contract``; the old paths no longer exist."""
    bad = []
    for path in SOURCES:
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
                old = [n for n in names if n in {f"stipp_field_sim.{m}" for m in MOVED}]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [a.name for a in node.names]
                old = ([n for n in names if n in MOVED] if node.module == "stipp_field_sim"
                       else [node.module] if node.module in {f"stipp_field_sim.{m}"
                                                             for m in MOVED}
                       else [n for n in names if n == "Sample"]
                       if node.module == "stipp_field_sim.sensor"
                       else [n for n in names if n != "advection_diffusion_bytes"]
                       if node.module == "stipp_field_sim.resources" else [])
            else:
                continue
            bad += [f"{path.relative_to(ROOT)}:{node.lineno}: {n}" for n in old]
    assert not bad, f"imports of the contract from stipp_field_sim (now stipp_contract): {bad}"
