"""The robot side never imports the simulator; the shared contract depends on neither side.

Issue 14, item 5 and the house style: "the robot-side package never depends on the simulator
package: the shared contract lives on the side the robot installs, and the simulator depends on
it". Checked on the source by walking every module's syntax tree (every ``import`` statement,
at module level, in functions and under ``TYPE_CHECKING``):

* no robot-side module of ``stipp_planner`` (the nodes, ``gp/``, ``planning/``, ``bag/``,
  ``evaluation/``: everything but the simulated commands listed in :data:`SIMULATED`) imports
  ``stipp_field_sim`` or one of the simulated modules;
* the one bridge, :data:`BRIDGE` (the land of a simulated world, ``land_mask: ocean``), imports
  them only inside functions, so importing it loads nothing of the simulator;
* ``stipp_contract`` imports neither ``stipp_field_sim`` nor ``stipp_planner``, and
  ``stipp_field_sim`` does not import ``stipp_planner`` (no cycle);
* the package manifests say the same.

``tests/nodes/test_without_simulator.py`` runs planner and mapper with the simulator absent.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PLANNER = ROOT / "src" / "stipp_planner" / "stipp_planner"
CONTRACT = ROOT / "src" / "stipp_msgs" / "stipp_contract"
FIELD_SIM = ROOT / "src" / "stipp_field_sim" / "stipp_field_sim"

#: The simulated commands of stipp_planner (survey, experiments, fleet): they run the simulator.
SIMULATED = ("experiments/", "simulation/")
#: Reached by the nodes, reaches the simulator only when ``land_mask`` names a simulated world.
BRIDGE = "nodes/world_land.py"


def rel(path: Path) -> str:
    return path.relative_to(PLANNER).as_posix()


def is_simulated(path: Path) -> bool:
    r = rel(path)
    return any(r.startswith(s) if s.endswith("/") else r == s for s in SIMULATED)


def module_name(path: Path) -> str:
    parts = path.relative_to(PLANNER.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, top_level_only: bool = False) -> list[tuple[str, int]]:
    """``(module, line)`` of every import in ``path`` (only module-level ones if asked)."""
    tree = ast.parse(path.read_text(), str(path))
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    if top_level_only:  # module level includes `if TYPE_CHECKING:` and try blocks
        nodes = [n for top in tree.body
                 for n in ([top] if isinstance(top, (ast.Import, ast.ImportFrom))
                           else [] if isinstance(top, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                       ast.ClassDef))
                           else list(ast.walk(top)))]
    out = []
    for node in nodes:
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out += [(node.module, node.lineno)]
            out += [(f"{node.module}.{a.name}", node.lineno) for a in node.names]
    return out


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


ALL = sorted(PLANNER.rglob("*.py"))
SIMULATED_MODULES = {module_name(p) for p in ALL if is_simulated(p)}
ROBOT_SIDE = [p for p in ALL if not is_simulated(p) and rel(p) != BRIDGE]


def test_the_module_lists_name_real_files() -> None:
    for s in SIMULATED:
        assert (PLANNER / s).exists(), f"{s} listed as simulated but not found"
    assert (PLANNER / BRIDGE).is_file()
    assert {"nodes/planner_node.py", "nodes/mapper_node.py", "nodes/coverage_node.py",
            "nodes/recorder_node.py", "nodes/replay_node.py", "gp/posterior.py",
            "planning/iig_tree.py", "planning/receding_horizon.py", "bag/reader.py",
            "evaluation/metrics.py"} <= {rel(p) for p in ROBOT_SIDE}


@pytest.mark.parametrize("path", ROBOT_SIDE, ids=rel)
def test_robot_side_never_imports_the_simulator(path: Path) -> None:
    bad = [f"line {line}: {name}" for name, line in imports(path)
           if within(name, "stipp_field_sim")
           or any(within(name, m) for m in SIMULATED_MODULES)]
    assert not bad, (f"{rel(path)} is on the robot side and imports the simulator or a "
                     f"simulated command: {bad}")


def test_the_bridge_loads_the_simulator_only_when_asked() -> None:
    path = PLANNER / BRIDGE
    top = [f"line {line}: {name}" for name, line in imports(path, top_level_only=True)
           if within(name, "stipp_field_sim") or any(within(name, m) for m in SIMULATED_MODULES)]
    assert not top, f"{BRIDGE} imports the simulator at module level: {top}"
    lazy = {name for name, _ in imports(path)}
    assert any(within(n, "stipp_field_sim") for n in lazy), \
        f"{BRIDGE} no longer reaches the simulator: drop it from this test"


@pytest.mark.parametrize("path", sorted(CONTRACT.rglob("*.py")), ids=lambda p: p.name)
def test_the_contract_depends_on_neither_side(path: Path) -> None:
    bad = [f"line {line}: {name}" for name, line in imports(path)
           if within(name, "stipp_field_sim") or within(name, "stipp_planner")]
    assert not bad, f"stipp_contract/{path.name} imports a side of the contract: {bad}"


@pytest.mark.parametrize("path", sorted(FIELD_SIM.rglob("*.py")), ids=lambda p: p.name)
def test_the_simulator_does_not_import_the_planner(path: Path) -> None:
    bad = [f"line {line}: {name}" for name, line in imports(path)
           if within(name, "stipp_planner")]
    assert not bad, f"stipp_field_sim/{path.name} imports stipp_planner (a cycle): {bad}"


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
