"""The ROS 2 conventions every stipp node shares: topic names, QoS per stream, conversions.

Node-side code (imports rclpy); the algorithmic core never imports this module. Keeping the
conventions in one place is what lets a recorded bag, a live graph and a real robot agree.

Time convention: one survey time unit is one second of ROS time (``/clock`` under
``use_sim_time``). Planned waypoint times travel in each ``PoseStamped.header.stamp`` of a
``nav_msgs/Path``.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from stipp_field_sim.errors import ConfigError, StippError
from stipp_field_sim.sensor import Sample
from stipp_msgs.msg import FieldGrid
from stipp_msgs.msg import Sample as SampleMsg

# Relative names, so a namespace or a remap moves the whole graph (multi-robot use).
TOPIC_SAMPLES = "samples"
#: Bursts of samples as one stipp_msgs/SampleArray (fast drivers); same QoS as ``samples``.
TOPIC_SAMPLE_BATCHES = "sample_batches"
TOPIC_POSE = "vehicle/pose"
TOPIC_GROUND_TRUTH = "ground_truth"
TOPIC_WAYPOINTS = "waypoints"
TOPIC_GOAL = "goal_pose"
TOPIC_POSTERIOR = "posterior"
TOPIC_HYPERPARAMETERS = "gp/hyperparameters"
TOPIC_TRAINING_SET = "training_set"
TOPIC_TREE = "planner/tree"
TOPIC_STATUS = "planner/status"
TOPIC_SURVEY_CONFIG = "survey/config"
SERVICE_QUERY_POSTERIOR = "query_posterior"

#: Samples must not be lost, and a late or restarted mapper/planner must receive what it missed.
QOS_SAMPLES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=20000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Latched state (plan, map, hyperparameters, configuration): the newest value, for late joiners.
QOS_LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Streams whose history matters to the recorder (every status, every truth snapshot).
QOS_HISTORY = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Pose: reliable, last value latched so a restarted planner knows where the vehicle is.
QOS_POSE = QOS_LATCHED


def ensure_loopback_discovery() -> None:
    """Confine DDS discovery to loopback unless the user opted out.

    Called by every node's ``main()`` before ``rclpy.init``. An explicit
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (e.g. ``SUBNET`` on a robot network) or
    ``STIPP_ALLOW_NETWORK=1`` is the opt-out; otherwise the range is ``LOCALHOST`` and, unless
    the user has a Fast DDS profile of their own, sockets are bound to 127.0.0.1.
    """
    if os.environ.get("STIPP_ALLOW_NETWORK") == "1":
        return
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST":
        # Bind Fast DDS sockets to 127.0.0.1 too (discovery range alone binds 0.0.0.0).
        os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(loopback_profile()))


def loopback_profile() -> pathlib.Path:
    """The installed Fast DDS profile that binds every transport to loopback."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = pathlib.Path(get_package_share_directory("stipp_field_sim"))
    except PackageNotFoundError:  # running from the source tree
        share = pathlib.Path(__file__).resolve().parents[1]
    return share / "config" / "fastdds_loopback.xml"


def seconds_to_stamp(t: float) -> TimeMsg:
    """Survey time [s] to a ``builtin_interfaces/Time`` (non-negative)."""
    ns = int(round(float(t) * 1e9))
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_seconds(stamp: TimeMsg) -> float:
    """A ``builtin_interfaces/Time`` to survey time [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def sample_to_msg(sample: Sample, frame_id: str, sensor_id: str) -> SampleMsg:
    """Core :class:`~stipp_field_sim.sensor.Sample` to ``stipp_msgs/Sample``."""
    msg = SampleMsg()
    msg.header.stamp = seconds_to_stamp(sample.t)
    msg.header.frame_id = frame_id
    msg.x, msg.y, msg.value = float(sample.x), float(sample.y), float(sample.value)
    msg.noise_variance = float(sample.noise_variance)
    msg.sensor_id = sensor_id
    return msg


def msg_to_sample(msg: SampleMsg) -> Sample:
    """``stipp_msgs/Sample`` to the core :class:`~stipp_field_sim.sensor.Sample` (unvalidated)."""
    return Sample(x=msg.x, y=msg.y, t=stamp_to_seconds(msg.header.stamp), value=msg.value,
                  noise_variance=msg.noise_variance)


def pose_msg(x: float, y: float, t: float, frame_id: str) -> PoseStamped:
    """A ``PoseStamped`` at (x, y) stamped with survey time ``t``."""
    msg = PoseStamped()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.w = 1.0
    return msg


def waypoints_to_path(waypoints: np.ndarray, stamp: float, frame_id: str) -> Path:
    """Timed waypoints ``(k, 3)`` (x, y, t) to a ``nav_msgs/Path`` stamped with the plan time."""
    path = Path()
    path.header.stamp = seconds_to_stamp(stamp)
    path.header.frame_id = frame_id
    path.poses = [pose_msg(x, y, t, frame_id) for x, y, t in np.asarray(waypoints, float)]
    return path


def path_to_waypoints(path: Path) -> np.ndarray:
    """``nav_msgs/Path`` to timed waypoints ``(k, 3)`` (x, y, t); unvalidated (may hold NaN)."""
    return np.array(
        [[p.pose.position.x, p.pose.position.y, stamp_to_seconds(p.header.stamp)]
         for p in path.poses], dtype=float,
    ).reshape(-1, 3)


def field_grid_msg(mean: np.ndarray, variance: np.ndarray | None,
                   bounds: Sequence[float], field_time: float, frame_id: str,
                   stamp: float | None = None) -> FieldGrid:
    """A ``(ny, nx)`` map (cell centres of an nx x ny partition of ``bounds``) to ``FieldGrid``."""
    mean = np.asarray(mean, dtype=np.float32)
    ny, nx = mean.shape
    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    msg = FieldGrid()
    msg.header.stamp = seconds_to_stamp(field_time if stamp is None else stamp)
    msg.header.frame_id = frame_id
    msg.origin_x, msg.origin_y = xmin, ymin
    msg.resolution, msg.resolution_y = (xmax - xmin) / nx, (ymax - ymin) / ny
    msg.width, msg.height, msg.field_time = nx, ny, float(field_time)
    msg.mean = mean.ravel().tolist()
    msg.variance = ([] if variance is None
                    else np.asarray(variance, dtype=np.float32).ravel().tolist())
    return msg


def field_grid_arrays(msg: FieldGrid) -> tuple[np.ndarray, np.ndarray | None, tuple[float, ...]]:
    """``FieldGrid`` to ``(mean (ny, nx), variance (ny, nx) or None, bounds)``."""
    shape = (msg.height, msg.width)
    mean = np.asarray(msg.mean, dtype=float).reshape(shape)
    var = np.asarray(msg.variance, dtype=float).reshape(shape) if len(msg.variance) else None
    res_y = msg.resolution_y or msg.resolution
    bounds = (msg.origin_x, msg.origin_x + msg.width * msg.resolution,
              msg.origin_y, msg.origin_y + msg.height * res_y)
    return mean, var, bounds


def declare(node: Node, name: str, default: Any, description: str,
            low: float | None = None, high: float | None = None,
            read_only: bool = False) -> Any:
    """Declare a typed parameter with a description and (for numbers) a range rclpy enforces.

    Returns:
        The parameter's value after overrides (``--params-file``, ``-p``).
    """
    desc = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None or high is not None:
        if isinstance(default, bool):
            raise TypeError(f"parameter {name!r}: a range makes no sense for a bool")
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=0.0)]
    return node.declare_parameter(name, default, desc).value


def parameters_yaml(node_name: str, values: dict[str, Any]) -> str:
    """A node's parameters as a params-file document, ``{node_name: {ros__parameters: ...}}``.

    What every node latches in ``SurveyConfig.parameters_yaml`` (``docs/graph.md``). Arrays and
    tuples become lists of plain Python values; keys are sorted.
    """
    import yaml

    plain = {k: (v.tolist() if hasattr(v, "tolist") else list(v) if isinstance(v, (list, tuple))
                 else v) for k, v in sorted(values.items())}
    return yaml.safe_dump({node_name: {"ros__parameters": plain}}, sort_keys=True)


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> None:
    """The standard Jazzy ``main()``: init, spin, and shut down cleanly on Ctrl-C or SIGTERM."""
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException

    ensure_loopback_discovery()
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # SIGINT / SIGTERM shut the context down under rclpy: while the node was being built,
        # or between spin's check of the context and its next wait set ("the given context is
        # not valid"). That is an ordinary stop; an RCLError on a live context is not.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def unknown_parameter_overrides(node: Any) -> str:
    """Why the node's parameter overrides name parameters it does not declare ('' if none).

    rclpy silently ignores an override (``--params-file`` section or ``-p``) of an undeclared
    parameter, so a typo such as ``spatial_lenghtscale`` would leave the default in force.
    ``qos_overrides.*`` entries are left to rclpy.
    """
    import difflib

    overrides = getattr(node, "_parameter_overrides", {})
    unknown = sorted(n for n in overrides
                     if not n.startswith("qos_overrides.") and not node.has_parameter(n))
    if not unknown:
        return ""
    declared = sorted(node.get_parameters_by_prefix("").keys())
    hints = []
    for n in unknown:
        close = difflib.get_close_matches(n, declared, n=1)
        hints.append(f"{n!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return (f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(hints)} for node "
            f"{node.get_name()!r}: a params-file section or -p override that applies to this "
            "node may only set its declared parameters")


#: Node names of every stipp executable (a params-file section must match one of them).
NODE_NAMES: tuple[str, ...] = ("field_sim", "mapper", "planner", "coverage", "recorder",
                               "replay")


def params_file_paths(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths among a command line's ``--ros-args``."""
    paths, in_ros = [], False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(argv):
            paths.append(str(argv[i + 1]))
    return paths


def _node_sections(doc: dict[Any, Any], path: str, prefix: tuple[str, ...] = ()
                   ) -> list[str]:
    """Fully qualified names of the node sections of a params-file mapping.

    rcl nests namespaces (``robot1: {mapper: {ros__parameters: ...}}``) and joins them with
    ``/``; a section without ``ros__parameters`` at any depth is an error.

    Raises:
        ConfigError: On a non-mapping section, a missing or non-mapping ``ros__parameters``.
    """
    names = []
    for key, value in doc.items():
        where = "/".join((*prefix, str(key)))
        if not isinstance(value, dict) and prefix:
            parent = "/".join(prefix)
            raise ConfigError(
                f"params file {path}: section {parent!r} has no 'ros__parameters' key (found "
                f"{key!r} directly under it); expected '{parent}: {{ros__parameters: "
                f"{{{key}: ...}}}}'")
        if not isinstance(value, dict):
            raise ConfigError(
                f"params file {path}: section {where!r} holds a {type(value).__name__}, expected "
                f"'{where}: {{ros__parameters: {{name: value, ...}}}}' (no 'ros__parameters' key)")
        if "ros__parameters" in value:
            if not isinstance(value["ros__parameters"], dict):
                raise ConfigError(
                    f"params file {path}: {where}.ros__parameters holds a "
                    f"{type(value['ros__parameters']).__name__}, expected a mapping of "
                    "parameter names to values")
            names.append(where)
        else:
            names += _node_sections(value, path, (*prefix, str(key)))
    return names


def check_params_files(argv: Sequence[str], node_name: str) -> list[str]:
    """Check the structure of every ``--params-file`` before rcl parses it.

    rcl turns a file without ``ros__parameters`` or with a list at the top into an
    ``RCLError`` traceback; a section for a misspelled node name (``/**/mappr``) it ignores
    silently, leaving the defaults in force.

    Args:
        argv: The command line (``sys.argv`` or ``main``'s ``args``).
        node_name: This node's name (before any ``__node:=`` remap, which is read from argv).

    Returns:
        One warning per section that matches no stipp node, naming the closest node name.

    Raises:
        ConfigError: A file that is unreadable, not YAML, not a mapping at the top, or whose
            sections lack ``ros__parameters``; the message is one line.
    """
    import difflib

    import yaml

    names = set(NODE_NAMES) | {node_name}
    names |= {a.split(":=", 1)[1] for a in argv if str(a).startswith("__node:=")}
    warnings = []
    for path in params_file_paths(argv):
        try:
            text = pathlib.Path(path).read_text()
        except OSError as exc:
            raise ConfigError(f"params file {path}: cannot read it ({exc.strerror})") from exc
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(f"params file {path} is not valid YAML: {first}") from exc
        if not isinstance(doc, dict):
            got = "an empty file" if doc is None else f"a {type(doc).__name__}"
            raise ConfigError(
                f"params file {path}: expected a mapping of node names at the top level "
                f"('/**/{node_name}: {{ros__parameters: ...}}'), got {got}")
        for section in _node_sections(doc, path):
            last = section.rstrip("/").rsplit("/", 1)[-1]
            if last in ("*", "**") or last in names:
                continue
            close = difflib.get_close_matches(last, sorted(names), n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            warnings.append(f"params file {path}: section {section!r} matches no stipp node "
                            f"(node names: {', '.join(sorted(names))}){hint} Its parameters "
                            "are not used.")
    return warnings


def run_or_exit(make_node: Callable[[], Any], name: str, args: list[str] | None = None) -> None:
    """Run a node like :func:`run_node`, exiting 2 if it cannot start.

    A node whose parameters are invalid (a params file or ``-p`` argument) logs why and exits
    with code 2 instead of printing a traceback.
    """
    import sys

    import rclpy.logging
    from rclpy.exceptions import ParameterException

    def make_checked() -> Any:
        node = make_node()
        try:
            unknown = unknown_parameter_overrides(node)
        except BaseException:  # Ctrl-C right after the node was built: still tear it down
            node.destroy_node()
            raise
        if unknown:
            node.destroy_node()
            raise ConfigError(unknown)
        return node

    try:
        for warning in check_params_files(sys.argv if args is None else args, name):
            rclpy.logging.get_logger(name).warning(warning)
        run_node(make_checked, args)
    except (StippError, ParameterException) as exc:
        # ParameterException: a params file or -p value of the wrong type or out of range.
        rclpy.logging.get_logger(name).fatal(f"cannot start: {exc}")
        sys.exit(2)
