"""Every console script is installed where ``ros2 run`` looks, and starts.

``ros2 run <pkg> <exe>`` finds packages through the ament index marker
``share/ament_index/resource_index/packages/<pkg>`` and executables in ``lib/<pkg>/``.
Nodes must come up in the ROS graph and exit 0 on Ctrl-C; command-line tools answer ``--help``.
"""

from __future__ import annotations

import configparser
import os
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from stipp_testing import INSTALL, Process, installed_executable, wait_for

PACKAGES = ("stipp_field_sim", "stipp_planner")
#: executable -> node name it registers; every installed console script is in one of these two.
NODES = {
    ("stipp_field_sim", "field_sim"): "field_sim",
    ("stipp_planner", "mapper"): "mapper",
    ("stipp_planner", "planner"): "planner",
    ("stipp_planner", "coverage"): "coverage",
    ("stipp_planner", "recorder"): "recorder",
    ("stipp_planner", "replay"): "replay",
    ("stipp_planner", "sample_adapter"): "sample_adapter",
    ("stipp_planner", "live_view"): "live_view",
}
TOOLS = {
    ("stipp_field_sim", "quicklook"),
    ("stipp_planner", "survey"),
    ("stipp_planner", "evaluate"),
    ("stipp_planner", "experiments"),
}


def console_scripts(package: str) -> set[str]:
    """The console_scripts the installed egg-info declares."""
    site = INSTALL / package / "lib" / "python3.11" / "site-packages"
    entry_points = list(site.glob(f"{package}-*.egg-info/entry_points.txt"))
    if not entry_points:
        return set()
    parser = configparser.ConfigParser()
    parser.read(entry_points[0])
    return set(parser["console_scripts"]) if parser.has_section("console_scripts") else set()


INSTALLED = sorted((pkg, exe) for pkg in PACKAGES for exe in console_scripts(pkg))


def test_ament_index_markers() -> None:
    for package in (*PACKAGES, "stipp_msgs"):
        marker = INSTALL / package / "share" / "ament_index" / "resource_index" / "packages"
        assert (marker / package).is_file(), f"{package} is not in the ament index"
        assert (INSTALL / package / "share" / package / "package.xml").is_file()


def test_every_console_script_is_classified() -> None:
    assert INSTALLED, "no console scripts installed"
    unknown = set(INSTALLED) - set(NODES) - TOOLS
    assert not unknown, f"classify these in NODES or TOOLS: {sorted(unknown)}"


@pytest.mark.parametrize("package,exe", INSTALLED, ids=lambda v: str(v))
def test_installed_where_ros2_run_looks(package: str, exe: str) -> None:
    path = installed_executable(package, exe)
    assert path.is_file() and os.access(path, os.X_OK), f"{path} missing or not executable"


TOOL_CASES = sorted(t for t in INSTALLED if t in TOOLS)
NODE_CASES = sorted(t for t in INSTALLED if t in NODES)


@pytest.mark.parametrize("package,exe", TOOL_CASES, ids=lambda v: str(v))
def test_tool_answers_help(package: str, exe: str) -> None:
    result = subprocess.run([installed_executable(package, exe), "--help"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "usage" in result.stdout.lower()


@pytest.mark.ros
@pytest.mark.parametrize("package,exe", NODE_CASES, ids=lambda v: str(v))
def test_node_starts_and_stops(package: str, exe: str, tmp_path: Path) -> None:
    namespace = f"entry_{exe}"
    rclpy.init()
    probe = rclpy.create_node("entry_point_probe")
    try:
        extra = {"recorder": ["-p", f"bag_dir:={tmp_path}"],
                 "live_view": ["-p", "port:=0"]}.get(exe, [])  # 0: never a busy port
        with Process([installed_executable(package, exe), "--ros-args", "-r",
                      f"__ns:=/{namespace}", *extra], tmp_path / f"{exe}.log") as proc:
            def node_is_up() -> bool:
                assert proc.alive(), proc.output()
                return (NODES[(package, exe)], f"/{namespace}") in \
                    probe.get_node_names_and_namespaces()
            wait_for(node_is_up, 60, f"node {exe} in the ROS graph",
                     lambda: rclpy.spin_once(probe, timeout_sec=0.1))
            assert proc.interrupt() == 0, proc.output()
    finally:
        probe.destroy_node()
        rclpy.try_shutdown()


RUN_NODE_PROBE = '''
import sys
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.node import Node
from stipp_contract import ros_io

def make():
    node = Node("run_node_probe")
    if sys.argv[1] == "stopped":
        rclpy.shutdown()  # as SIGINT / SIGTERM do, under a node that is still being set up
        node.create_guard_condition(lambda: None)  # RCLError: the context is not valid
        return node
    raise RCLError("a failure on a live context")

ros_io.run_node(make)
print("stopped cleanly")
'''


@pytest.mark.parametrize("case", ["stopped", "live"])
def test_run_node_takes_a_shut_down_context_as_a_stop(case: str) -> None:
    # The RCLError rclpy raises when a signal shut the context down under it (in a node's
    # start-up, or between spin's check and its next wait set) is a stop, exit 0; one on a live
    # context is a failure and propagates.
    out = subprocess.run([sys.executable, "-c", RUN_NODE_PROBE, case], capture_output=True,
                         text=True, timeout=60)
    if case == "stopped":
        assert out.returncode == 0 and "stopped cleanly" in out.stdout, out.stderr
    else:
        assert out.returncode == 1 and "a failure on a live context" in out.stderr, out.stderr
        assert "stopped cleanly" not in out.stdout
