"""The fleet's graph layout (namespaces, seeds, QoS overrides) and the launch file's use of it.

``launch`` / ``launch_ros`` are not installable here, so the launch file is read as source (as
``test_node_params_files.py`` does) and the rule it calls is tested directly.
"""

from __future__ import annotations

import ast

import pytest
from stipp_testing import ROOT

from stipp_planner.errors import ConfigError
from stipp_planner.nodes.common import fleet_namespaces
from stipp_planner.nodes.fleet_layout import (
    fleet_mapper_parameters,
    fleet_planner_parameters,
    robot_namespaces,
)
from stipp_planner.planning.fleet_rules import vehicle_seed

LAUNCH = ROOT / "src" / "stipp_planner" / "launch" / "survey.launch.py"


def test_namespaces_seeds_and_qos_of_a_fleet() -> None:
    assert robot_namespaces("", 3) == ["/robot_0", "/robot_1", "/robot_2"]
    assert robot_namespaces("/site_a/", 2) == ["/site_a/robot_0", "/site_a/robot_1"]
    for i in range(3):
        p = fleet_planner_parameters("site_a", 3, i, seed=7, coordination="independent")
        assert p["fleet"] == "/site_a/robot_0 /site_a/robot_1 /site_a/robot_2"
        assert p["seed"] == vehicle_seed(7, i) and p["fleet_coordination"] == "independent"
        for ns in robot_namespaces("site_a", 3):
            key = f"qos_overrides.{ns}/samples.subscription."
            assert p[key + "reliability"] == "reliable"
            assert p[key + "durability"] == "transient_local"
    assert fleet_planner_parameters("", 2, 0, seed=7)["seed"] == 7  # vehicle 0: the seed
    m = fleet_mapper_parameters("", 2)
    assert m["fleet"] == "/robot_0 /robot_1"
    assert m["qos_overrides./robot_1/samples.subscription.reliability"] == "reliable"
    assert fleet_namespaces(m["fleet"]) == ["/robot_0", "/robot_1"]


def test_layout_errors_name_the_values() -> None:
    with pytest.raises(ConfigError, match="robots >= 2, got 1"):
        robot_namespaces("", 1)
    with pytest.raises(ConfigError, match="vehicle 2 is not in a fleet of 2"):
        fleet_planner_parameters("", 2, 2, seed=0)
    with pytest.raises(ConfigError, match="coordination must be one of"):
        fleet_planner_parameters("", 2, 0, seed=0, coordination="greedy")
    with pytest.raises(ConfigError, match="absolute namespaces"):
        fleet_namespaces("robot_0 /robot_1")
    with pytest.raises(ConfigError, match="appears twice"):
        fleet_namespaces("/robot_0, /robot_0")
    assert fleet_namespaces("") == []


def test_launch_file_builds_the_fleet_from_the_layout() -> None:
    """``robots:=N``: field_sim gets ``robots``, mapper and N planners the layout's parameters."""
    source = LAUNCH.read_text()
    tree = ast.parse(source, filename=str(LAUNCH))
    fleet = next(n for n in ast.walk(tree)
                 if isinstance(n, ast.FunctionDef) and n.name == "_fleet_nodes")
    calls = {getattr(c.func, "id", getattr(c.func, "attr", "")) for c in ast.walk(fleet)
             if isinstance(c, ast.Call)}
    assert {"fleet_mapper_parameters", "fleet_planner_parameters", "robot_namespaces",
            "_end_with"} <= calls  # the launch ends with field_sim, as for one vehicle
    nodes = [c for c in ast.walk(fleet) if isinstance(c, ast.Call)
             and getattr(c.func, "id", "") == "Node"]
    executables = sorted(ast.literal_eval({k.arg: k.value for k in c.keywords}["executable"])
                         for c in nodes)
    assert executables == ["field_sim", "mapper", "planner", "recorder"]
    planner = next(c for c in nodes
                   if ast.literal_eval({k.arg: k.value for k in c.keywords}["executable"])
                   == "planner")
    # One planner per vehicle namespace, inside the loop over robot_namespaces.
    assert ast.unparse({k.arg: k.value for k in planner.keywords}["namespace"]) == "ns"
    assert "robots=robots" in ast.unparse(fleet)


def test_a_planner_outside_its_fleet_is_refused() -> None:
    """``fleet`` must name the planner's own namespace (its place in the order)."""
    import rclpy
    from rclpy.parameter import Parameter

    from stipp_planner.nodes.planner_node import PlannerNode

    rclpy.init()
    try:
        with pytest.raises(ConfigError, match=r"fleet \['/robot_0', '/robot_1'\] does not name "
                                              r"this planner's namespace '/robot_7'"):
            PlannerNode(namespace="/robot_7", parameter_overrides=[
                Parameter("fleet", value="/robot_0 /robot_1")])
        node = PlannerNode(namespace="/robot_1", parameter_overrides=[
            Parameter("fleet", value="/robot_0 /robot_1")])
        try:
            turns = node._turns  # noqa: SLF001 - the node's own turn rule
            assert turns is not None and (turns.index, turns.n) == (1, 2)
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
