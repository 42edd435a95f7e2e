"""``replay`` as a real process: a bag on a simulated clock into a subscriber and a mapper."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from stipp_msgs.msg import Sample
from stipp_msgs.srv import QueryPosterior

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))

from bagdata import BOUNDS, HYPER, survey_messages, write_survey_bag  # noqa: E402
from stipp_testing import Process, installed_executable, wait_for  # noqa: E402

from stipp_contract import ros_io  # noqa: E402
from stipp_planner.bag import BagWriter, stipp_typestore  # noqa: E402
from stipp_planner.evaluation import final_map  # noqa: E402
from stipp_planner.gp.grid import QueryGrid  # noqa: E402

pytestmark = pytest.mark.ros
TS = stipp_typestore()
RATE = 25.0


def _replay(tmp_path: Path, ns: str, bag: Path | None, *extra: str) -> Process:
    argv = [installed_executable("stipp_planner", "replay"), "--ros-args", "-r", f"__ns:=/{ns}",
            *([] if bag is None else ["-p", f"bag:={bag}"]), *extra]
    return Process(argv, tmp_path / "replay.log")


def _pad4(data: bytes) -> bytes:
    return data + b"\0" * (-len(data) % 4)  # DDS pads payloads to 4 bytes


def test_replay_into_a_live_subscriber_and_mapper(tmp_path: Path) -> None:
    ns = f"replay_{os.getpid()}"
    sv = survey_messages(TS)
    bag = write_survey_bag(tmp_path / "s" / "s_0", sv, TS)
    mapper = Process([installed_executable("stipp_planner", "mapper"), "--ros-args", "-r",
                      f"__ns:=/{ns}", "-p", "use_sim_time:=true",
                      "-p", f"spatial_lengthscale:={HYPER.spatial_lengthscale}",
                      "-p", f"temporal_lengthscale:={HYPER.temporal_lengthscale}",
                      "-p", f"noise_variance:={HYPER.noise_variance}",
                      "-p", "posterior_period:=0.2", *ros_io.graph_qos_arguments(ns)],
                     tmp_path / "mapper.log")
    rclpy.init()
    node: Node = rclpy.create_node("replay_probe", namespace=ns)
    raw_samples: list[bytes] = []
    poses: list[PoseStamped] = []
    clocks: list[float] = []
    in_gp: list[int] = []
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Sample, ros_io.TOPIC_SAMPLES, raw_samples.append,
                             ros_io.QOS_SAMPLES, raw=True)
    node.create_subscription(PoseStamped, ros_io.TOPIC_POSE, poses.append, deep)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        ros_io.stamp_to_seconds(m.clock)), deep)

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith(f"/{ns}/mapper"):
                in_gp.extend(int(kv.value) for kv in st.values if kv.key == "samples_in_gp")
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    query = node.create_client(QueryPosterior, ros_io.SERVICE_QUERY_POSTERIOR)
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    try:
        with mapper:
            # the mapper and this probe subscribe to samples: start the clock then
            replay = _replay(tmp_path, ns, bag.parent, "-p", f"rate:={RATE}",
                             "-p", "exit_when_done:=true", "-p", "linger:=1.0",
                             "-p", "wait_for_subscribers:=2")
            with replay:
                wait_for(lambda: not replay.alive(), 60, "the replay to finish", spin)
                assert replay.interrupt() == 0, replay.log_path.read_text()
            log = replay.log_path.read_text()
            assert "replay complete: 42 messages, simulated time 100 s" in log, log
            wait_for(lambda: len(raw_samples) == 21 and len(poses) == 21, 20,
                     "every sample and pose", spin)
            # byte for byte as recorded, in order, on a clock that reached the end
            assert raw_samples == [_pad4(d) for t, _, d in sv.messages if t == "/samples"]
            assert [p.pose.position.x for p in poses] == pytest.approx(sv.samples[:, 0])
            assert clocks == sorted(clocks) and clocks[-1] == 100.0 and clocks[0] >= 0.0
            # 100 simulated s at 25x take 4 s: about 200 ticks of 0.5 simulated s (fewer on a
            # busy host), not one jump
            steps = np.diff(np.unique(clocks))
            assert len(steps) >= 20 and steps.max() < 25.0

            # the live mapper's posterior equals the final map of the replayed samples
            wait_for(lambda: bool(in_gp) and in_gp[-1] == 21, 30, "21 samples in the GP",
                     spin)
            grid = QueryGrid.regular(BOUNDS, (100.0, 100.0), nx=25, ny=25, nt=1)
            pts = grid.points()
            req = QueryPosterior.Request(x=pts[:, 0].tolist(), y=pts[:, 1].tolist(),
                                         t=pts[:, 2].tolist())
            assert query.wait_for_service(timeout_sec=20)
            future = query.call_async(req)
            wait_for(future.done, 20, "the posterior query", spin)
            res = future.result()
            assert res.error == ""
            want_mean, want_var = final_map(sv.samples, sv.noise, HYPER, grid)
            np.testing.assert_allclose(res.mean, want_mean.ravel(), rtol=0, atol=1e-9)
            np.testing.assert_allclose(res.variance, want_var.ravel(), rtol=0, atol=1e-9)
            assert mapper.alive(), mapper.output()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _foreign_bag(path: Path) -> Path:
    with BagWriter(path, typestore=TS) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", 5, bytes(TS.serialize_cdr(TS.types["std_msgs/msg/String"](
            data="hello"), "std_msgs/msg/String")))
    return path


@pytest.mark.parametrize("case", ["missing", "foreign", "bad_stream"])
def test_replay_bad_input_exits_2_with_one_line(tmp_path: Path, case: str) -> None:
    extra: list[str] = []
    if case == "missing":
        bag, want = tmp_path / "nope", f"bag {tmp_path / 'nope'} does not exist"
    elif case == "foreign":
        bag, want = _foreign_bag(tmp_path / "f"), "holds no stipp survey topics"
    else:
        bag = write_survey_bag(tmp_path / "b", survey_messages(TS), TS)
        extra, want = ["-p", "streams:=[samples,nonsense]"], "streams: unknown ['nonsense']"
    proc = _replay(tmp_path, f"replay_bad_{os.getpid()}", bag, *extra)
    wait_for(lambda: not proc.alive(), 60, "the replay to exit")
    out = proc.output()
    assert proc.interrupt() == 2
    assert want in out and "Traceback" not in out, out


def test_replay_without_a_bag_waits_for_the_parameter(tmp_path: Path) -> None:
    ns = f"replay_wait_{os.getpid()}"
    bag = write_survey_bag(tmp_path / "b", survey_messages(TS), TS)
    rclpy.init()
    node: Node = rclpy.create_node("replay_param_probe")
    spin = lambda: rclpy.spin_once(node, timeout_sec=0.05)  # noqa: E731
    client = node.create_client(SetParameters, f"/{ns}/replay/set_parameters")

    def set_bag(path: str) -> SetParametersResult:
        req = SetParameters.Request(parameters=[ParameterMsg(name="bag", value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=path))])
        future = client.call_async(req)
        wait_for(future.done, 20, "set_parameters", spin)
        return future.result().results[0]

    try:
        with _replay(tmp_path, ns, None, "-p", "rate:=100.0",
                     "-p", "wait_for_subscribers:=0") as proc:
            assert client.wait_for_service(timeout_sec=60), proc.output()
            res = set_bag(str(tmp_path / "nope"))
            assert not res.successful and res.reason == f"bag {tmp_path / 'nope'} does not exist"
            assert set_bag(str(bag)).successful
            wait_for(lambda: "replay complete: 42 messages" in proc.output(), 30,
                     "the replay of the bag set at run time", spin)
            res = set_bag(str(bag))
            assert not res.successful and "a replay is loaded already" in res.reason
            assert proc.alive() and proc.interrupt() == 0
        assert "waiting for the 'bag' parameter" in proc.log_path.read_text()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
