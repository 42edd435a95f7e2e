"""The installed ``planner`` alone, driven by the test as a robot would drive it (no simulator).

A real process from ``install/``, real DDS on loopback, ROS wall time (no ``/clock``): the test
publishes ``vehicle/pose`` and hand-made ``samples`` stamped in ROS time, and checks the plans,
the status, the tree markers, parameter validation through the parameter service, and that the
planner holds its plan (and says so) when samples stop.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from node_harness import Probe, check_path, diagnostics_values, path_rows, start_node, write_params
from stipp_testing import Process
from visualization_msgs.msg import MarkerArray

from stipp_contract import ros_io
from stipp_contract.sample import Sample
from stipp_msgs.msg import PlannerStatus, SurveyConfig
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.planning.stopping import STOP_REASONS

pytestmark = pytest.mark.ros

NS = "planner_test"
BOUNDS = (0.0, 100.0, 0.0, 100.0)
PARAMS = dict(
    planner="IIG-ST", seed=3, bounds=list(BOUNDS), t_max=20.0, sampling_interval=1.0,
    replanning_interval=2.0, max_speed=20.0, planning_horizon=6.0, near_radius=20.0,
    min_child_separation=1.0, max_iterations=40, max_wall_time=5.0, grid_nx=8, grid_ny=8,
    grid_nt=11, spatial_lengthscale=20.0, temporal_lengthscale=10.0, max_distance=150.0,
    mission_start=-1.0, stale_timeout=3.0, sample_wait_timeout=1.0,
)


class Robot:
    """The test's side: probe node, publishers of pose and samples, recorded outputs."""

    def __init__(self, probe: Probe, planner: Process, ns: str = NS) -> None:
        self.probe, self.planner = probe, planner
        node = probe.node
        self.pub_pose = node.create_publisher(PoseStamped, f"/{ns}/vehicle/pose",
                                              ros_io.QOS_POSE)
        self.pub_sample = node.create_publisher(SampleMsg, f"/{ns}/samples", ros_io.QOS_SAMPLES)
        self.paths = probe.record(PathMsg, f"/{ns}/waypoints", ros_io.QOS_LATCHED)
        self.goals = probe.record(PoseStamped, f"/{ns}/goal_pose", ros_io.QOS_LATCHED)
        self.trees = probe.record(MarkerArray, f"/{ns}/planner/tree", ros_io.QOS_LATCHED)
        self.status = probe.record(PlannerStatus, f"/{ns}/planner/status", ros_io.QOS_HISTORY)
        self.config = probe.record(SurveyConfig, f"/{ns}/survey/config", ros_io.QOS_LATCHED)
        from diagnostic_msgs.msg import DiagnosticArray

        self.diag = probe.record(DiagnosticArray, "/diagnostics", 10)
        probe.wait(lambda: self.pub_pose.get_subscription_count() > 0
                   and self.pub_sample.get_subscription_count() > 0, 30,
                   "the planner's subscriptions", (planner,))
        # It joins the mission at the replanning instant it is at when it starts spinning: wait
        # for that (the 'ready' line is its last before spin) before the mission clock starts.
        probe.wait(lambda: "ready; waiting for samples" in planner.output(), 30,
                   "the planner's 'ready' log", (planner,))
        # The mission starts at the next whole second (an integral start keeps t_k = T0 + 2k
        # exact in float seconds), waited for: only a first pose within stamp_tolerance (1 s)
        # of the planner's clock starts the mission, and a start up to 1 s in the past (the
        # last whole second) left no slack for delivery under load.
        self.t0 = float(math.ceil(self.now()))
        probe.wait(lambda: self.now() >= self.t0, 5, "the next whole second", (planner,))

    def now(self) -> float:
        return self.probe.node.get_clock().now().nanoseconds * 1e-9

    def send(self, x: float, y: float, t: float,
             samples: list[tuple[float, float, float]]) -> None:
        """Pose at survey time ``t`` and samples ``(x, y, t)`` (values from a smooth field)."""
        for sx, sy, st in samples:
            value = math.sin(sx / 30.0) * math.cos(sy / 30.0) + 0.01 * st
            self.pub_sample.publish(ros_io.sample_to_msg(
                Sample(sx, sy, self.t0 + st, value, 0.01), "map", "robot"))
        self.pub_pose.publish(ros_io.pose_msg(x, y, self.t0 + t, "map"))

    def path_at(self, t: float, timeout: float = 30.0) -> PathMsg:
        def found() -> bool:
            return any(abs(ros_io.stamp_to_seconds(p.header.stamp) - (self.t0 + t)) < 1e-6
                       for p in self.paths)
        self.probe.wait(found, timeout, f"a plan stamped t = {t}", (self.planner,))
        return next(p for p in self.paths
                    if abs(ros_io.stamp_to_seconds(p.header.stamp) - (self.t0 + t)) < 1e-6)


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    tmp = tmp_path_factory.mktemp("planner_node")
    params = write_params(tmp / "planner.yaml", "planner", **PARAMS)
    probe = Probe("planner_test_robot")
    planner = start_node("stipp_planner", "planner", tmp, NS, params)
    try:
        yield Robot(probe, planner)
    finally:
        planner.interrupt()
        probe.close()


def survey_rows(robot: Robot, path: PathMsg) -> list[tuple[float, float, float]]:
    return [(x, y, t - robot.t0) for x, y, t in path_rows(path)]


def test_plans_like_on_a_robot(robot: Robot) -> None:
    # t_0: the vehicle at the centre, three hand-made readings around it.
    robot.send(50.0, 50.0, 0.0, [(50.0, 50.0, 0.0), (45.0, 50.0, 0.0), (55.0, 52.0, 0.0)])
    first = robot.path_at(0.0)
    # Torch and the gain kernel load before the node subscribes (its 'ready' line): a node
    # that loaded them after subscribing would start seconds late and skip t = 0.
    out = robot.planner.output()
    assert -1 < out.find("information gain: ") < out.find("ready; waiting for samples"), out
    rows = survey_rows(robot, first)
    length0 = check_path(rows, (50.0, 50.0, 0.0), 20.0, BOUNDS, 20.0, 1.0)
    assert length0 <= 150.0 + 1e-6
    assert len(rows) <= 6  # planning_horizon / sampling_interval
    robot.probe.wait(lambda: bool(robot.goals), 60, "goal_pose")
    goal = robot.goals[-1]
    assert (goal.pose.position.x, goal.pose.position.y) == rows[0][:2]
    assert ros_io.stamp_to_seconds(goal.header.stamp) == pytest.approx(robot.t0 + rows[0][2])
    robot.probe.wait(lambda: any(s.replanning_index == 0 for s in robot.status), 10,
                     "the status of replanning 0")
    status = next(s for s in robot.status if s.replanning_index == 0)
    assert status.planner == "IIG-ST" and status.stop_reason in STOP_REASONS
    assert status.tree_size > len(rows)
    assert 0.0 < status.planning_wall_time <= 5.0 + 1.0
    assert 0.0 < status.predicted_mean_variance <= 1.0 and status.information_gain > 0.0
    robot.probe.wait(lambda: bool(robot.trees), 60, "planner/tree")
    edges, nodes, plan, goal = robot.trees[-1].markers
    assert len(nodes.points) == status.tree_size
    assert len(edges.points) == 2 * (status.tree_size - 1)
    assert [(p.x, p.y) for p in plan.points[1:]] == [r[:2] for r in rows]
    assert (goal.pose.position.x, goal.pose.position.y) == rows[0][:2]
    # Coloured by planned time: one colour per point, the root (t_0) the darkest.
    assert len(nodes.colors) == len(nodes.points) and len(plan.colors) == len(plan.points)
    brightness = [max(c.r, c.g, c.b) for c in nodes.colors]
    assert brightness[0] == min(brightness) < max(brightness)

    # t_1 = 2: the vehicle followed the plan; it reports where it is and what it measured.
    x1, y1, _ = rows[1]
    robot.probe.wait(lambda: robot.now() >= robot.t0 + 2.0, 60, "ROS time t0 + 2")
    robot.send(x1, y1, 2.0, [(rows[0][0], rows[0][1], 1.0), (x1, y1, 2.0)])
    second = survey_rows(robot, robot.path_at(2.0))
    travelled = math.hypot(x1 - 50.0, y1 - 50.0)
    length1 = check_path(second, (x1, y1, 2.0), 20.0, BOUNDS, 20.0, 1.0)
    assert travelled + length1 <= 150.0 + 1e-6
    robot.probe.wait(lambda: any(s.replanning_index == 1 for s in robot.status), 10,
                     "the status of replanning 1")
    assert "from 5 samples" in next(s for s in robot.status if s.replanning_index == 1).message
    robot.probe.wait(lambda: diagnostics_values(robot.diag, f"/{NS}/planner: samples")
                     .get("accepted") == "5", 60, "5 accepted samples on /diagnostics")
    counts = diagnostics_values(robot.diag, f"/{NS}/planner: samples")
    assert counts["samples_in_training_set"] == "5" and counts["duplicate"] == "0"


def test_bad_poses_rejected(robot: Robot) -> None:
    # After test_plans_like_on_a_robot the vehicle is at rows[1] of the first plan, at t = 2.
    x1, y1, _ = survey_rows(robot, robot.path_at(0.0))[1]
    far = max([(0.0, 0.0), (100.0, 100.0), (0.0, 100.0), (100.0, 0.0)],
              key=lambda p: math.hypot(p[0] - x1, p[1] - y1))
    bad = [((far[0], far[1], 2.5, "map"), "jump"),           # > 20 * 0.5 + 50 away
           ((x1, y1, 1.0, "map"), "time_reversed"),
           ((x1, 150.0, 2.5, "map"), "out_of_domain"),
           ((x1, math.nan, 2.5, "map"), "non_finite"),
           ((x1, y1, 2.5, "odom"), "wrong_frame_id")]
    for (x, y, t, frame), reason in bad:
        robot.pub_pose.publish(ros_io.pose_msg(x, y, robot.t0 + t, frame))

        # One at a time: the pose subscription keeps only the newest (depth 1).
        def counted(reason: str = reason) -> bool:
            c = diagnostics_values(robot.diag, f"/{NS}/planner: samples")
            return c.get(f"pose_rejected_{reason}") == "1"
        robot.probe.wait(counted, 10, f"pose_rejected_{reason} on /diagnostics",
                         (robot.planner,))
    assert "rejected pose (jump)" in robot.planner.output()


FQN = f"/{NS}/planner"
BAD_VALUES = [
    ("variance_threshold", 1.5,
     "Parameter variance_threshold out of range Min: 0.0, Max: 1.0, value: 1.5"),
    ("variance_threshold", 0.0, "variance_threshold must be in (0, 1], got 0.0"),
    ("spatial_lengthscale", -3.0, "Parameter spatial_lengthscale out of range Min: 1e-09"),
    ("planner", "RRT*",
     "planner must be one of ['IIG-ST', 'IIG', 'IIG-ST-adaptive', 'IIG-adaptive'], got 'RRT*'"),
    ("spatial_kernel", "cubic", "spatial_kernel must be one of ['matern', 'rbf'], got 'cubic'"),
    ("temporal_kernel", "linear", "temporal_kernel must be one of ['rbf', 'matern', 'none']"),
    ("spatial_nu", 1.0, "expected one of (0.5, 1.5, 2.5), received 1.0"),
    ("replanning_interval", 2.5,
     "replanning_interval must be a positive multiple of sampling_interval"),
    ("bounds", [0.0, -1.0, 0.0, 100.0], "bounds must be [xmin, xmax, ymin, ymax] with min < max"),
    ("max_iterations", "many", "Wrong parameter type, expected 'Type.INTEGER' got 'Type.STRING'"),
    ("max_planning_samples", 0, "Parameter max_planning_samples out of range"),
    ("planning_window_epsilon", 1.0, "Parameter planning_window_epsilon out of range"),
]


@pytest.mark.parametrize("name,value,reason", BAD_VALUES, ids=[f"{n}={v}" for n, v, _ in
                                                               BAD_VALUES])
def test_bad_parameter_rejected_with_reason(robot: Robot, name: str, value: object,
                                            reason: str) -> None:
    before = robot.probe.get_parameter(FQN, name)
    result = robot.probe.set_parameter(FQN, name, value)
    assert not result.successful
    assert reason in result.reason, result.reason
    assert robot.probe.get_parameter(FQN, name) == before
    assert robot.planner.alive(), robot.planner.output()


def test_good_parameter_accepted(robot: Robot) -> None:
    result = robot.probe.set_parameter(FQN, "variance_threshold", 0.2)
    assert result.successful, result.reason
    assert robot.probe.get_parameter(FQN, "variance_threshold") == 0.2

    # The planner latches its parameters on survey/config again after the change.
    def recorded() -> bool:
        docs = [yaml.safe_load(c.parameters_yaml) for c in robot.config]
        return any(d["planner"]["ros__parameters"]["variance_threshold"] == 0.2 for d in docs)
    robot.probe.wait(recorded, 60, "survey/config with variance_threshold 0.2")
    assert robot.config[-1].planner == "IIG-ST" and robot.config[-1].seed == PARAMS["seed"]
    # Takes effect at the next replanning (checked in the next test).
    assert robot.probe.set_parameter(FQN, "planner", "IIG-ST-adaptive").successful


def test_holds_last_plan_when_samples_stop(robot: Robot) -> None:
    # No sample for stale_timeout (3 s): the planner says it holds its last plan.
    def holding() -> bool:
        return any("holding last plan" in s.message for s in robot.status)
    robot.probe.wait(holding, 60, "a 'holding last plan' status", (robot.planner,))
    assert "holding the last plan" in robot.planner.output()
    n_paths = len(robot.paths)
    # Samples return: it resumes at the current replanning instant.
    t_k = 2.0 * math.ceil((robot.now() - robot.t0) / 2.0)
    robot.probe.wait(lambda: robot.now() >= robot.t0 + t_k, 60, "the next replanning instant")
    robot.send(50.0, 50.0, t_k, [(50.0, 50.0, t_k)])
    path = robot.path_at(t_k)
    assert len(robot.paths) > n_paths
    check_path(survey_rows(robot, path), (50.0, 50.0, t_k), 20.0, BOUNDS, 20.0, 1.0)
    k = round(t_k / 2.0)
    robot.probe.wait(lambda: any(s.replanning_index == k for s in robot.status), 10,
                     f"the status of replanning {k}")
    status = next(s for s in robot.status if s.replanning_index == k)
    assert status.planner == "IIG-ST-adaptive" and status.tree_size > 1
    assert "from 6 samples; refit spatial_lengthscale " in status.message
    robot.probe.wait(lambda: "resuming replanning" in robot.planner.output(), 60, "the resume log")
    assert robot.planner.alive()
    assert "Traceback" not in robot.planner.output()


def test_long_mission_keeps_the_newest_samples(robot: Robot,
                                               tmp_path_factory: pytest.TempPathFactory) -> None:
    # max_planning_samples = 5: once it holds 10 the planner keeps the newest 5, and plans.
    ns = "planner_cap"
    tmp = tmp_path_factory.mktemp("planner_cap")
    params = write_params(tmp / "planner.yaml", "planner", **{**PARAMS, "planner": "IIG-ST"},
                          max_planning_samples=5)
    planner = start_node("stipp_planner", "planner", tmp, ns, params)
    try:
        robot = Robot(robot.probe, planner, ns)  # one rclpy context per process: same probe
        robot.send(50.0, 50.0, 0.0, [(10.0 + 7.0 * i, 20.0 + 5.0 * i, 0.0) for i in range(12)])
        check_path(survey_rows(robot, robot.path_at(0.0)), (50.0, 50.0, 0.0), 20.0, BOUNDS,
                   20.0, 1.0)
        robot.probe.wait(lambda: diagnostics_values(robot.diag, f"/{ns}/planner: samples")
                         .get("accepted") == "12", 60, "12 accepted samples on /diagnostics")
        counts = diagnostics_values(robot.diag, f"/{ns}/planner: samples")
        assert counts["samples_in_training_set"] == "7" and counts["samples_trimmed"] == "5"
        assert "kept the newest 5 samples for planning" in planner.output()
    finally:
        planner.interrupt()


def test_invalid_params_file_exits_with_a_reason(tmp_path_factory: pytest.TempPathFactory) -> None:
    tmp = tmp_path_factory.mktemp("planner_bad_params")
    params = write_params(tmp / "planner.yaml", "planner", planner="RRT*")
    proc = start_node("stipp_planner", "planner", tmp, "planner_bad", params)
    try:
        proc.popen.wait(60)
    finally:
        out = proc.output()
        proc.interrupt()
    assert proc.popen.returncode == 2, out
    assert ("cannot start: planner must be one of ['IIG-ST', 'IIG', 'IIG-ST-adaptive', "
            "'IIG-adaptive'], got 'RRT*'") in out
    assert "Traceback" not in out
