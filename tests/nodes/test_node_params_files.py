"""The default params files and the launch file agree with the nodes' declared parameters.

Each node is built in-process (rclpy, no spinning); every key of its installed params file must
be a declared parameter of the same type (so the file cannot fail at startup), every declared
parameter must appear in it (the file documents the node), and ``planner.yaml`` must carry the
core's paper defaults (``PlannerConfig()``) except the documented lockstep ``max_wall_time``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter
from stipp_testing import INSTALL, ROOT, installed_executable

from stipp_field_sim.field_sim_node import FieldSimNode
from stipp_planner.nodes.coverage_node import CoverageNode
from stipp_planner.nodes.mapper_node import MapperNode
from stipp_planner.nodes.planner_node import PlannerNode
from stipp_planner.planning.config import PlannerConfig

pytestmark = pytest.mark.ros

NODES = {
    "field_sim": (FieldSimNode, "stipp_field_sim"),
    "mapper": (MapperNode, "stipp_planner"),
    "planner": (PlannerNode, "stipp_planner"),
    "coverage": (CoverageNode, "stipp_planner"),
}
LAUNCH = ROOT / "src" / "stipp_planner" / "launch" / "survey.launch.py"


@pytest.fixture(scope="module")
def declared() -> Iterator[dict[str, dict[str, Parameter]]]:
    rclpy.init()
    out: dict[str, dict[str, Parameter]] = {}
    try:
        for name, (cls, _) in NODES.items():
            node = cls()
            out[name] = dict(node._parameters)  # noqa: SLF001 - the declared set itself
            node.destroy_node()
        yield out
    finally:
        rclpy.try_shutdown()


def section(path: Path, node: str) -> dict[str, Any]:
    data = yaml.safe_load(path.read_text())
    return data[f"/**/{node}"]["ros__parameters"]


def check_types(values: dict[str, Any], params: dict[str, Parameter], where: str) -> None:
    for key, value in values.items():
        assert key in params, f"{where}: {key!r} is not a parameter of the node"
        want = params[key].type_
        got = Parameter.Type.from_parameter_value(value)
        assert got == want, f"{where}: {key} is {got.name}, the node declares {want.name}"


@pytest.mark.parametrize("name", sorted(NODES))
def test_installed_params_file_matches_the_node(name: str,
                                                declared: dict[str, dict[str, Parameter]]) -> None:
    package = NODES[name][1]
    path = INSTALL / package / "share" / package / "config" / f"{name}.yaml"
    values = section(path, name)
    params = declared[name]
    check_types(values, params, str(path))
    missing = {p for p in set(params) - set(values) - {"use_sim_time",
                                                       "start_type_description_service"}
               if not p.startswith("qos_overrides.")}  # rclpy's, per resolved topic name
    assert not missing, f"{path} does not list {sorted(missing)}"


def test_planner_yaml_has_the_paper_defaults() -> None:
    values = section(ROOT / "src/stipp_planner/config/planner.yaml", "planner")
    defaults = PlannerConfig().to_mapping()
    differing = {k: (values[k], v) for k, v in defaults.items()
                 if k in values and values[k] != v}
    assert differing == {"max_wall_time": (30.0, defaults["max_wall_time"])}


def test_planner_robot_yaml_is_planner_yaml_with_anytime_batched_growth(
        declared: dict[str, dict[str, Parameter]]) -> None:
    path = INSTALL / "stipp_planner/share/stipp_planner/config/planner_robot.yaml"
    robot = section(path, "planner")
    check_types(robot, declared["planner"], str(path))
    lockstep = section(ROOT / "src/stipp_planner/config/planner.yaml", "planner")
    assert set(robot) == set(lockstep)
    differing = {k: robot[k] for k in robot if robot[k] != lockstep[k]}
    assert differing == {"max_iterations": 100_000_000, "max_wall_time": 2.0,
                         "max_nodes": 8000, "batch_size": 16}
    assert robot["max_wall_time"] < robot["replanning_interval"]
    PlannerConfig(**{k: robot[k] for k in PlannerConfig().to_mapping()
                     if k in robot and k != "stop_rules"})  # a valid configuration


def test_field_sim_yaml_has_the_simulator_defaults() -> None:
    from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig

    values = section(ROOT / "src/stipp_field_sim/config/field_sim.yaml", "field_sim")
    ad = AdvectionDiffusionConfig()
    assert {k: values[f"ad_{k}"] for k in ("domain_size", "resolution", "output_resolution",
                                           "substeps", "dt")} == {
        "domain_size": ad.domain_size, "resolution": ad.resolution,
        "output_resolution": ad.output_resolution, "substeps": ad.substeps, "dt": ad.dt}
    assert values["t_max"] == ad.t_end


def test_ocean_overrides_match_the_nodes(declared: dict[str, dict[str, Parameter]]) -> None:
    path = ROOT / "src/stipp_planner/config/survey_ocean.yaml"
    data = yaml.safe_load(path.read_text())
    assert set(data) == {f"/**/{n}" for n in NODES}
    for name in NODES:
        check_types(section(path, name), declared[name], f"{path} [{name}]")


def test_launch_file_arguments_and_targets() -> None:
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    arguments: dict[str, str] = {}
    executables: set[tuple[str, str]] = set()
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
        func = getattr(call.func, "id", getattr(call.func, "attr", ""))
        kw = {k.arg: k.value for k in call.keywords}
        if func == "DeclareLaunchArgument":
            description = ast.literal_eval(kw["description"])
            assert len(description) > 20
            arguments[ast.literal_eval(call.args[0])] = description
        if func == "Node":
            executables.add((ast.literal_eval(kw["package"]), ast.literal_eval(kw["executable"])))
    assert set(arguments) == {"namespace", "scenario", "planner", "seed", "use_sim_time",
                              "params_file", "record", "robots", "coordination",
                              "vehicle_input"}
    assert executables == {("stipp_field_sim", "field_sim"), ("stipp_planner", "mapper"),
                           ("stipp_planner", "planner"), ("stipp_planner", "coverage"),
                           ("stipp_planner", "recorder")}
    for package, exe in executables - {("stipp_planner", "recorder")}:
        assert installed_executable(package, exe).is_file(), exe
    assert (INSTALL / "stipp_planner/share/stipp_planner/launch/survey.launch.py").is_file()
    assert (INSTALL / "stipp_planner/share/stipp_planner/config/survey_ocean.yaml").is_file()


@pytest.mark.parametrize("planner", ["IIG-ST", "lemniscate"])
def test_params_written_for_a_users_raster_match_the_nodes(
        planner: str, declared: dict[str, dict[str, Parameter]], tmp_path: Path) -> None:
    """``survey --netcdf ... --write-params``: every section loads into its node."""
    import numpy as np
    from cf_files import write_cf

    from stipp_field_sim.worlds import RasterSource, WorldSpec, make_world
    from stipp_planner.simulation.raster_survey import node_params

    path = write_cf(tmp_path / "r.nc", np.arange(0.0, 2.01, 0.5))
    source = RasterSource(str(path), "v", (0.0, 2.0, 10.0, 12.0))
    field = make_world(WorldSpec("netcdf", raster=source))
    cfg = PlannerConfig(t_max=30.0, sampling_interval=1.25, replanning_interval=2.5,
                        planning_horizon=7.5, max_speed=10.0)
    out = tmp_path / "p.yaml"
    out.write_text(node_params(source, field, cfg, (1.0, 2.0), 5, planner))
    data = yaml.safe_load(out.read_text())
    assert set(data) == {f"/**/{n}" for n in NODES}
    for name in NODES:
        check_types(section(out, name), declared[name], f"{out} [{name}]")
    fs = section(out, "field_sim")
    assert (fs["scenario"], fs["variable"], fs["bbox"]) == ("netcdf", "v", [0.0, 2.0, 10.0, 12.0])
    assert section(out, "planner")["land_mask"] == f"netcdf:{path}#v@0,2,10,12"
def test_launch_ends_when_field_sim_exits() -> None:
    """``OnProcessExit(target_action=<the field_sim Node>)`` emits ``Shutdown``; exit_when_done."""
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    assigned: dict[str, ast.Call] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call) and \
                len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            assigned[node.targets[0].id] = node.value
    handlers = [c for c in ast.walk(tree) if isinstance(c, ast.Call)
                and getattr(c.func, "id", "") == "OnProcessExit"]
    assert len(handlers) == 1, "one OnProcessExit handler"
    kw = {k.arg: k.value for k in handlers[0].keywords}
    target = kw["target_action"]
    assert isinstance(target, ast.Name), "target_action names the field_sim Node"
    node_call = assigned[target.id]
    node_kw = {k.arg: k.value for k in node_call.keywords}
    assert getattr(node_call.func, "id", "") == "Node"
    assert ast.literal_eval(node_kw["executable"]) == "field_sim"
    emitted = [c for c in ast.walk(kw["on_exit"]) if isinstance(c, ast.Call)]
    assert any(getattr(c.func, "id", "") == "EmitEvent" for c in emitted)
    assert any(getattr(c.func, "id", "") == "Shutdown" for c in emitted)
    # field_sim must exit at the end of the survey for the handler to fire.
    params_call = node_kw["parameters"]
    assert any(k.arg == "exit_when_done" and ast.literal_eval(k.value) is True
               for c in ast.walk(params_call) if isinstance(c, ast.Call) for k in c.keywords)
    # The handler is part of what _nodes returns (registered with the launch description).
    registered = [c for c in ast.walk(tree) if isinstance(c, ast.Call)
                  and getattr(c.func, "id", "") == "RegisterEventHandler"]
    assert registered and handlers[0] in list(ast.walk(registered[0]))


def test_launch_gives_the_graph_reliable_samples() -> None:
    """Mapper, planner and coverage get ros_io.graph_qos_overrides(namespace) in the launch."""
    text = LAUNCH.read_text()
    assert "ros_io.graph_qos_overrides(namespace)" in text
    from stipp_contract import ros_io

    over = ros_io.graph_qos_overrides("robot1")
    assert over["qos_overrides./robot1/samples.subscription.reliability"] == "reliable"
    assert over["qos_overrides./robot1/vehicle/pose.subscription.durability"] == \
        "transient_local"
    assert ros_io.graph_qos_overrides("")["qos_overrides./samples.subscription.depth"] == 20000
