"""A simulated stipp survey: field_sim, mapper, planner (or coverage) and, optionally, recorder.

Booth & Carpin, Sec. "Experimental setting": the graph runs the receding-horizon survey of the
paper (advection-diffusion, 500 x 500, t_max 100, sampling every 5, replanning every 10) or
the ocean scenario (km and days, a Wave Glider), in lockstep with simulated time so the survey
is deterministic. For a real ROS 2 Jazzy install:

    ros2 launch stipp_planner survey.launch.py planner:=IIG-ST record:=true
    ros2 launch stipp_planner survey.launch.py namespace:=robot1 scenario:=ocean planner:=IIG
    ros2 launch stipp_planner survey.launch.py planner:=circle     # a coverage baseline
    ros2 launch stipp_planner survey.launch.py robots:=2            # a fleet of two vehicles
    survey --netcdf my.nc --variable chlor_a --write-params my.yaml  # your own raster
    ros2 launch stipp_planner survey.launch.py scenario:=netcdf params_file:=my.yaml

Every node reads its installed defaults (``share/<pkg>/config/<node>.yaml``), then the ocean
overrides (``survey_ocean.yaml``) when ``scenario:=ocean``, then ``params_file`` if given (one
file with a section per node, e.g. ``/**/planner: ros__parameters: ...``). ``field_sim`` owns
``/clock``; the other nodes run with ``use_sim_time``. With a ``namespace`` the whole graph
moves under it, ``/clock`` included (remapped to ``<namespace>/clock``), so two simulated
surveys can share a ROS domain without cross-talk.

``robots:=N`` (N > 1, an informed planner): a fleet (``docs/graph.md``, "Multi-robot surveys").
``field_sim`` simulates N vehicles in ``robot_0 .. robot_{N-1}`` (under ``namespace``), one
mapper for the fleet runs beside it, and one planner per vehicle runs in its namespace with the
headless fleet's seed for it and ``coordination`` (sequential plan exchange on ``fleet/plan``,
or independent); the recorder records every vehicle's topics.
"""

from __future__ import annotations

import os
from typing import Any

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from stipp_contract import ros_io
from stipp_planner.nodes.fleet_layout import (
    fleet_mapper_parameters,
    fleet_planner_parameters,
    robot_namespaces,
)
from stipp_planner.planning.coverage import COVERAGE_PATTERNS
from stipp_planner.planning.planners import INFORMED_PLANNERS

INFORMED = INFORMED_PLANNERS
COVERAGE = COVERAGE_PATTERNS


def _config(package: str, name: str) -> str:
    return os.path.join(get_package_share_directory(package), "config", name)


def _coverage_start(files: list[object]) -> tuple[float, float]:
    """Start of the coverage pattern the coverage node will build from these params files."""
    import yaml

    from stipp_planner.nodes.coverage_node import build_pattern, coverage_defaults

    values = coverage_defaults()
    for item in files:
        if isinstance(item, dict):
            values.update(item)
            continue
        with open(item, encoding="utf-8") as stream:
            data = yaml.safe_load(stream) or {}
        for key in ("/**/coverage", "coverage", "/**"):
            values.update((data.get(key) or {}).get("ros__parameters", {}))
    return build_pattern(values).start


def _param_files(scenario: str, params_file: str) -> Any:
    """``params(package, defaults, **overrides)``: a node's parameter list, in override order."""
    def params(package: str, defaults: str, **overrides: object) -> list[object]:
        files: list[object] = [_config(package, defaults)]
        if scenario == "ocean":
            files.append(_config("stipp_planner", "survey_ocean.yaml"))
        if params_file:
            files.append(params_file)
        files.append(overrides)
        return files
    return params


def _nodes(context: LaunchContext) -> list[object]:
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    namespace = arg("namespace").strip("/")
    scenario, planner = arg("scenario"), arg("planner")
    use_sim_time = arg("use_sim_time").lower() in ("true", "1", "yes")
    record = arg("record").lower() in ("true", "1", "yes")
    params_file, seed = arg("params_file"), int(arg("seed"))
    robots, coordination = int(arg("robots")), arg("coordination")
    vehicle_input = arg("vehicle_input")
    if vehicle_input not in ("waypoints", "navigate_through_poses", "follow_waypoints"):
        raise RuntimeError(f"vehicle_input must be waypoints, navigate_through_poses or "
                           f"follow_waypoints, got {vehicle_input!r}")
    # The vehicle follows Nav2 goals: field_sim serves the action, the planner sends them.
    action = {} if vehicle_input == "waypoints" else {"output": vehicle_input}
    if scenario not in ("advection_diffusion", "ocean", "netcdf"):
        raise RuntimeError(f"scenario must be advection_diffusion, ocean or netcdf, got "
                           f"{scenario!r}")
    if scenario == "netcdf" and not params_file:
        raise RuntimeError("scenario:=netcdf needs params_file:=P.yaml, as written by `survey "
                           "--netcdf FILE --variable NAME --write-params P.yaml`")
    if planner not in INFORMED + COVERAGE:
        raise RuntimeError(f"planner must be one of {list(INFORMED + COVERAGE)}, got {planner!r}")
    if robots < 1 or (robots > 1 and planner not in INFORMED):
        raise RuntimeError(f"robots:={robots}: expected 1, or N > 1 with an informed planner "
                           f"({', '.join(INFORMED)})")
    if robots > 1:
        return _fleet_nodes(namespace, robots, coordination, planner, seed, use_sim_time,
                            record, params_file, scenario)

    params = _param_files(scenario, params_file)
    start: dict[str, float] = {}
    if planner in COVERAGE:
        # The vehicle starts where the pattern does, so the budget is kept.
        x0, y0 = _coverage_start(params("stipp_planner", "coverage.yaml", pattern=planner))
        start = {"start_x": x0, "start_y": y0}
    clock = f"/{namespace}/clock" if namespace else "/clock"
    remap = [("/clock", clock)] if namespace else []
    # Our own graph asks reliable, durable samples and poses of field_sim (the nodes' defaults
    # are a robot's best effort + volatile): lockstep stays sample-for-sample the headless run.
    sim = {"use_sim_time": use_sim_time, **ros_io.graph_qos_overrides(namespace)}
    field_sim = Node(package="stipp_field_sim", executable="field_sim", name="field_sim",
                     namespace=namespace, output="screen", remappings=remap,
                     parameters=params("stipp_field_sim", "field_sim.yaml", scenario=scenario,
                                       seed=seed, planner=planner, exit_when_done=True,
                                       vehicle_input=vehicle_input, **start))
    nodes: list[object] = [
        field_sim,
        Node(package="stipp_planner", executable="mapper", name="mapper", namespace=namespace,
             output="screen", remappings=remap,
             parameters=params("stipp_planner", "mapper.yaml", **sim)),
    ]
    if planner in INFORMED:
        nodes.append(Node(package="stipp_planner", executable="planner", name="planner",
                          namespace=namespace, output="screen", remappings=remap,
                          parameters=params("stipp_planner", "planner.yaml", planner=planner,
                                            seed=seed, **sim, **action)))
    else:
        nodes.append(Node(package="stipp_planner", executable="coverage", name="coverage",
                          namespace=namespace, output="screen", remappings=remap,
                          parameters=params("stipp_planner", "coverage.yaml", pattern=planner,
                                            **sim)))
    if record:
        nodes.append(Node(package="stipp_planner", executable="recorder", name="recorder",
                          namespace=namespace, output="screen", remappings=remap,
                          parameters=[*([params_file] if params_file else []),
                                      {"use_sim_time": use_sim_time}]))
    nodes.append(_end_with(field_sim))
    return nodes


def _end_with(field_sim: Node) -> RegisterEventHandler:
    """The survey is over when field_sim exits (exit_when_done): end the launch, exit 0."""
    return RegisterEventHandler(OnProcessExit(
        target_action=field_sim,
        on_exit=[EmitEvent(event=Shutdown(reason="survey complete (field_sim exited)"))]))


def _fleet_nodes(namespace: str, robots: int, coordination: str, planner: str, seed: int,
                 use_sim_time: bool, record: bool, params_file: str,
                 scenario: str) -> list[object]:
    """field_sim with ``robots`` vehicles, one mapper, a planner per vehicle namespace."""
    params = _param_files(scenario, params_file)
    clock = f"/{namespace}/clock" if namespace else "/clock"
    remap = [("/clock", clock)] if namespace else []
    field_sim = Node(package="stipp_field_sim", executable="field_sim", name="field_sim",
                     namespace=namespace, output="screen", remappings=remap,
                     parameters=params("stipp_field_sim", "field_sim.yaml", scenario=scenario,
                                       seed=seed, planner=planner, exit_when_done=True,
                                       robots=robots))
    nodes: list[object] = [
        field_sim,
        Node(package="stipp_planner", executable="mapper", name="mapper", namespace=namespace,
             output="screen", remappings=remap,
             parameters=params("stipp_planner", "mapper.yaml", use_sim_time=use_sim_time,
                               **fleet_mapper_parameters(namespace, robots))),
    ]
    for i, ns in enumerate(robot_namespaces(namespace, robots)):
        nodes.append(Node(package="stipp_planner", executable="planner", name="planner",
                          namespace=ns, output="screen", remappings=remap,
                          parameters=params("stipp_planner", "planner.yaml", planner=planner,
                                            use_sim_time=use_sim_time,
                                            **fleet_planner_parameters(namespace, robots, i, seed,
                                                                       coordination))))
    if record:
        nodes.append(Node(package="stipp_planner", executable="recorder", name="recorder",
                          namespace=namespace, output="screen", remappings=remap,
                          parameters=[*([params_file] if params_file else []),
                                      {"use_sim_time": use_sim_time,
                                       "fleet": " ".join(robot_namespaces(namespace, robots))}]))
    nodes.append(_end_with(field_sim))
    return nodes


def generate_launch_description() -> LaunchDescription:
    """Launch arguments and the survey graph."""
    return LaunchDescription([
        DeclareLaunchArgument(
            "namespace", default_value="",
            description="namespace of the whole graph (topics, services and /clock move under "
                        "it); empty for the root namespace"),
        DeclareLaunchArgument(
            "scenario", default_value="advection_diffusion",
            description="simulated world: advection_diffusion (500 x 500, t_max 100), ocean "
                        "(OSTIA SST, km and days, Wave Glider) or netcdf (your own raster: "
                        "needs params_file from `survey --netcdf ... --write-params`)"),
        DeclareLaunchArgument(
            "planner", default_value="IIG-ST",
            description="IIG-ST | IIG | IIG-ST-adaptive (planner node) or circle | lemniscate | "
                        "lawnmower (coverage node)"),
        DeclareLaunchArgument(
            "seed", default_value="0",
            description="seed of the sensor noise and of the planner's random trees"),
        DeclareLaunchArgument(
            "use_sim_time", default_value="true",
            description="mapper, planner and recorder follow field_sim's /clock (keep true for "
                        "a simulated survey)"),
        DeclareLaunchArgument(
            "params_file", default_value="",
            description="extra ROS 2 params file applied to every node after the defaults "
                        "(sections /**/field_sim, /**/mapper, /**/planner, ...)"),
        DeclareLaunchArgument(
            "robots", default_value="1",
            description="vehicles: 1, or N > 1 for a fleet in namespaces robot_0 .. robot_{N-1} "
                        "(one mapper, a planner per vehicle; informed planners only)"),
        DeclareLaunchArgument(
            "coordination", default_value="sequential",
            description="fleet planners: sequential (plans exchanged on fleet/plan, each "
                        "conditions on the others' as pending observations) or independent"),
        DeclareLaunchArgument(
            "record", default_value="false",
            description="true: also start `stipp_planner recorder` (rosbag2 MCAP under bags/)"),
        DeclareLaunchArgument(
            "vehicle_input", default_value="waypoints",
            description="what the simulated vehicle follows: waypoints (the topic) or Nav2's "
                        "navigate_through_poses | follow_waypoints action (field_sim serves "
                        "it, the planner sends each plan as a goal); single vehicle"),
        OpaqueFunction(function=_nodes),
    ])
