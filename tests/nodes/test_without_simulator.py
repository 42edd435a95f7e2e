"""Planner and mapper on a robot that has no simulator: ``stipp_field_sim`` really absent.

A robot installs ``stipp_msgs`` (messages and the shared contract ``stipp_contract``) and
``stipp_planner``, not the simulator (issue 14, item 5). Here the installed ``planner`` and
``mapper`` executables run as processes in an environment whose ``PYTHONPATH``,
``AMENT_PREFIX_PATH``, ``CMAKE_PREFIX_PATH``, ``LD_LIBRARY_PATH`` and ``PATH`` have every
``install/stipp_field_sim`` entry removed; the same interpreter in the same environment is
shown unable to find ``stipp_field_sim`` (and able to find it in the test's own environment,
so the removal is what makes it absent). The test is the robot: it publishes wall-clock
stamped poses and samples with the ROS default QoS over DDS, and waits for the planner's
waypoints and a posterior of the mapper that has taken the samples in. A land mask that names
a simulated world (``land_mask:=ocean``) is refused at start with a message that says why, and
so are the simulated commands ``survey`` and ``experiments run``.
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe
from stipp_testing import ROOT, Process, installed_executable

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import FieldGrid
from stipp_msgs.msg import Sample as SampleMsg

pytestmark = pytest.mark.ros

NS = "no_simulator"
SHARE = ROOT / "install" / "stipp_planner" / "share" / "stipp_planner" / "config"
#: Where the test's robot stands and samples (the centre cell of the 5 x 5 posterior grid).
X0, Y0 = 250.0, 250.0
ENV_PATHS = ("PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "LD_LIBRARY_PATH", "PATH")


def without_simulator() -> dict[str, str]:
    """This environment with every path of the installed ``stipp_field_sim`` removed."""
    env = dict(os.environ)
    for key in ENV_PATHS:
        if key in env:
            env[key] = os.pathsep.join(p for p in env[key].split(os.pathsep)
                                       if "stipp_field_sim" not in Path(p).parts)
    return env


def interpreter() -> str:
    """The Python the installed executables run under (their shebang)."""
    first = installed_executable("stipp_planner", "planner").read_text().splitlines()[0]
    return first.removeprefix("#!").split()[0]


def find_spec_in(env: dict[str, str], name: str) -> str:
    """``importlib.util.find_spec(name)`` as the installed executables would see it."""
    code = f"import importlib.util as u; s = u.find_spec({name!r}); print(s and s.origin)"
    out = subprocess.run([interpreter(), "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=60)
    return out.stdout.strip()


@pytest.fixture(scope="module")
def env() -> dict[str, str]:
    stripped = without_simulator()
    assert find_spec_in(dict(os.environ), "stipp_field_sim") != "None", \
        "the simulator should be installed in the test's own environment"
    assert find_spec_in(stripped, "stipp_field_sim") == "None", \
        "stipp_field_sim is still importable without its install paths"
    for needed in ("stipp_contract", "stipp_planner", "stipp_msgs"):
        assert find_spec_in(stripped, needed) != "None", f"{needed} missing without the simulator"
    return stripped


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("without_simulator_probe")
    try:
        yield p
    finally:
        p.close()


def start(exe: str, tmp: Path, env: dict[str, str], *params: str) -> Process:
    """The installed ``exe`` in ``NS`` with its shipped params file and ``params`` overrides."""
    argv = [installed_executable("stipp_planner", exe), "--ros-args", "-r", f"__ns:=/{NS}",
            "--params-file", SHARE / f"{exe}.yaml"]
    for p in params:
        argv += ["-p", p]
    return Process(argv, tmp / f"{exe}.log", env=env)


def test_planner_and_mapper_run_without_stipp_field_sim(tmp_path: Path, env: dict[str, str],
                                                         probe: Probe) -> None:
    planner = start("planner", tmp_path, env, "max_wall_time:=3.0")
    mapper = start("mapper", tmp_path, env, "grid_nx:=5", "grid_ny:=5", "posterior_period:=0.5")
    procs = (planner, mapper)
    try:
        node = probe.node
        paths = probe.record(PathMsg, f"/{NS}/waypoints", ros_io.QOS_LATCHED)
        posteriors = probe.record(FieldGrid, f"/{NS}/posterior", ros_io.QOS_LATCHED)
        # What a robot's drivers publish: the ROS default QoS (reliable, volatile, depth 10).
        pub_pose = node.create_publisher(PoseStamped, f"/{NS}/vehicle/pose", 10)
        pub_sample = node.create_publisher(SampleMsg, f"/{NS}/samples", 10)
        last = {"pose": 0.0, "sample": 0.0}
        sent = {"samples": 0}

        def robot() -> None:
            """Pose at 5 Hz and a sample every second, stamped with the wall clock."""
            wall = time.monotonic()
            stamp = node.get_clock().now().nanoseconds * 1e-9
            if wall - last["pose"] >= 0.2:
                pub_pose.publish(ros_io.pose_msg(X0, Y0, stamp, "map"))
                last["pose"] = wall
            if wall - last["sample"] >= 1.0:
                pub_sample.publish(ros_io.sample_to_msg(
                    Sample(X0, Y0, stamp, 0.5, 0.01), "map", "robot"))
                last["sample"] = wall
                sent["samples"] += 1

        def planned() -> bool:
            robot()
            return any(len(p.poses) for p in paths)

        def mapped() -> bool:
            # Any posterior that has taken a sample in: the cell under the robot is far below
            # the prior variance (outputscale 1) and its mean moved toward the 0.5 samples.
            robot()
            return any(len(g.variance) == 25 and min(g.variance) < 0.5 and max(g.mean) > 0.1
                       for g in posteriors)

        probe.wait(planned, 120, "waypoints from the planner (simulator absent)", procs)
        probe.wait(mapped, 60, "a posterior with the samples in (simulator absent)", procs)
        plan = next(p for p in reversed(paths) if len(p.poses))
        for pose in plan.poses:
            assert 0.0 <= pose.pose.position.x <= 500.0 and 0.0 <= pose.pose.position.y <= 500.0
        assert sent["samples"] >= 1
        for p in procs:
            assert "Traceback" not in p.output(), p.output()
            assert "stipp_field_sim" not in p.output(), p.output()
    finally:
        for p in procs:
            p.interrupt()


def test_land_mask_of_a_simulated_world_needs_the_simulator(tmp_path: Path,
                                                            env: dict[str, str]) -> None:
    planner = start("planner", tmp_path, env, "land_mask:=ocean")
    try:
        code = planner.popen.wait(120)
    except subprocess.TimeoutExpired:
        code = None
    out = planner.output()
    planner.interrupt()
    assert code == 2, f"exit code {code}:\n{out}"
    assert "land_mask 'ocean' is the land of a simulated world and needs the stipp_field_sim " \
        "package" in out, out
    assert "Traceback" not in out, out


@pytest.mark.parametrize("argv", [("survey", "--planner", "lemniscate"),
                                  ("experiments", "run", "quick")], ids=lambda a: a[0])
def test_simulated_commands_say_they_need_the_simulator(env: dict[str, str],
                                                        argv: tuple[str, ...]) -> None:
    exe = installed_executable("stipp_planner", argv[0])
    out = subprocess.run([exe, *argv[1:]], env=env, capture_output=True, text=True,
                         timeout=120, check=False)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "needs the stipp_field_sim package, which is not installed" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr, out.stderr
