"""Shared pieces of the node tests: params files, a probe node, latched-topic recorders."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from stipp_testing import Process, installed_executable, wait_for

from stipp_contract import ros_io


def write_params(path: Path, node: str, **values: Any) -> Path:
    """A ROS 2 params file with one section (any namespace) for ``node``."""
    path.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": values}}))
    return path


def start_node(package: str, exe: str, log_dir: Path, namespace: str, params: Path | None = None,
               extra: list[str] | None = None, tag: str = "", robot_qos: bool = False,
               topics_namespace: str | None = None) -> Process:
    """Start an installed executable in ``namespace`` with a params file.

    The mapper, planner and coverage nodes get the QoS overrides of our own simulated graph
    (:func:`ros_io.graph_qos_arguments`) unless ``robot_qos``: then they keep their defaults, a
    robot's best effort + volatile subscriptions. Overrides are keyed by the resolved topic
    name, so a node whose ``samples`` is remapped into another namespace names that namespace
    in ``topics_namespace``.
    """
    argv: list[Any] = [installed_executable(package, exe), "--ros-args", "-r",
                       f"__ns:=/{namespace}"]
    if params is not None:
        argv += ["--params-file", params]
    if exe in ("mapper", "planner", "coverage") and not robot_qos:
        argv += ros_io.graph_qos_arguments(
            namespace if topics_namespace is None else topics_namespace)
    argv += extra or []
    return Process(argv, log_dir / f"{namespace}_{exe}{tag}.log")


class Probe:
    """A test-side node: subscriptions that record, publishers, service calls, waiting."""

    def __init__(self, name: str = "node_test_probe") -> None:
        rclpy.init()
        self.node: Node = rclpy.create_node(name)
        self.got: dict[str, list[Any]] = {}

    def spin(self) -> None:
        """Process callbacks for a short while."""
        rclpy.spin_once(self.node, timeout_sec=0.05)

    def record(self, msg_type: Any, topic: str, qos: Any, key: str | None = None) -> list[Any]:
        """Subscribe and keep every message in ``self.got[key or topic]``."""
        box = self.got.setdefault(key or topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def wait(self, condition: Callable[[], bool], timeout: float, what: str,
             procs: tuple[Process, ...] = ()) -> None:
        """Spin until ``condition``; fail early (with its log) if a process died."""
        def check() -> bool:
            for p in procs:
                assert p.alive(), f"{p.argv[0]} died:\n{p.output()}"
            return condition()
        wait_for(check, timeout, what, self.spin)

    def call(self, client: Any, request: Any, timeout: float = 20.0) -> Any:
        """Call a service and wait for the answer."""
        assert client.wait_for_service(timeout_sec=timeout), f"no service {client.srv_name}"
        future = client.call_async(request)
        wait_for(future.done, timeout, f"an answer from {client.srv_name}", self.spin)
        return future.result()

    def set_parameter(self, node_fqn: str, name: str, value: Any) -> Any:
        """Set one parameter through the node's parameter service; the SetParametersResult."""
        client = self._client(SetParameters, f"{node_fqn}/set_parameters")
        request = SetParameters.Request(parameters=[ParameterMsg(name=name,
                                                                 value=parameter_value(value))])
        return self.call(client, request).results[0]

    def get_parameter(self, node_fqn: str, name: str) -> Any:
        """One parameter's value through the node's parameter service."""
        client = self._client(GetParameters, f"{node_fqn}/get_parameters")
        value = self.call(client, GetParameters.Request(names=[name])).values[0]
        return {ParameterType.PARAMETER_DOUBLE: value.double_value,
                ParameterType.PARAMETER_INTEGER: value.integer_value,
                ParameterType.PARAMETER_STRING: value.string_value,
                ParameterType.PARAMETER_BOOL: value.bool_value,
                ParameterType.PARAMETER_DOUBLE_ARRAY: list(value.double_array_value),
                ParameterType.PARAMETER_STRING_ARRAY: list(value.string_array_value)}[value.type]

    def _client(self, srv: Any, name: str) -> Any:
        key = f"client:{name}"
        if key not in self.got:
            self.got[key] = [self.node.create_client(srv, name)]
        return self.got[key][0]

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        rclpy.try_shutdown()


def assert_healthy(procs: Sequence[Process]) -> None:
    """Every process still runs and has printed no traceback."""
    for p in procs:
        assert p.alive() and "Traceback" not in p.output(), p.output()


def stop_graph(procs: Sequence[Process | None], probe: Probe | None = None) -> None:
    """Teardown of a graph test: Ctrl-C every started process, then close the probe."""
    for p in procs:
        if p is not None:
            p.interrupt()
    if probe is not None:
        probe.close()


def parameter_value(value: Any) -> ParameterValue:
    """A Python value as an ``rcl_interfaces/ParameterValue``."""
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    if isinstance(value, list) and all(isinstance(v, float) for v in value):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    raise TypeError(f"unsupported parameter value {value!r}")


def diagnostics_values(arrays: list[Any], status_name: str) -> dict[str, str]:
    """The key/values of the newest status named ``status_name`` in recorded DiagnosticArrays."""
    for array in reversed(arrays):
        for status in array.status:
            if status.name == status_name:
                return {kv.key: kv.value for kv in status.values}
    return {}


def path_rows(path: Any) -> list[tuple[float, float, float]]:
    """``nav_msgs/Path`` as ``(x, y, t)`` rows."""
    return [tuple(r) for r in ros_io.path_to_waypoints(path).tolist()]


def check_path(rows: list[tuple[float, float, float]], start: tuple[float, float, float],
               max_speed: float, bounds: tuple[float, float, float, float], t_end: float,
               interval: float) -> float:
    """Assert a plan is valid; return its length [map units].

    Valid: non-empty; times strictly increasing from ``start``'s time, one ``interval`` apart,
    not after ``t_end``; every leg (from ``start``) within ``max_speed``; inside ``bounds``.
    """
    assert rows, "empty plan"
    length, prev = 0.0, start
    for row in rows:
        x, y, t = row
        assert t > prev[2], f"time does not increase: {prev} -> {row}"
        assert math.isclose(t - prev[2], interval, rel_tol=1e-9, abs_tol=1e-6), (prev, row)
        leg = math.hypot(x - prev[0], y - prev[1])
        assert leg <= max_speed * (t - prev[2]) * (1 + 1e-9) + 1e-9, (prev, row, leg)
        assert bounds[0] <= x <= bounds[1] and bounds[2] <= y <= bounds[3], row
        length += leg
        prev = row
    assert rows[-1][2] <= t_end + 1e-6, (rows[-1], t_end)
    return length


def deadline(seconds: float) -> Iterator[float]:
    """Yield the time left until ``seconds`` from now (for loops with a budget)."""
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        yield left
