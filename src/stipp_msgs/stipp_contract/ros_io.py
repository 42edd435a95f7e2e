"""The ROS 2 conventions every stipp node shares: topic names, QoS per stream, conversions.

Node-side code (imports rclpy); the algorithmic core never imports this module. Keeping the
conventions in one place, in the contract both the robot side (``stipp_planner``) and the
simulator (``stipp_field_sim``) depend on, is what lets a recorded bag, a live graph and a real
robot agree.

Time convention: one survey time unit is one second of ROS time (``/clock`` under
``use_sim_time``). Planned waypoint times travel in each ``PoseStamped.header.stamp`` of a
``nav_msgs/Path``.
"""

from __future__ import annotations

import math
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
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSPolicyKind, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from stipp_contract.errors import ConfigError, StippError
from stipp_contract.sample import Sample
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

TOPIC_MAP = "map"
#: std_msgs/Header: the stamp of a rejected plan, frame_id = the reason (field_sim -> planner).
TOPIC_REJECTED = "waypoints/rejected"

#: Publisher of samples (field_sim, replay): reliable and transient local, so it offers what
#: any subscriber asks for; a late or restarted node of our own graph can receive its history.
QOS_SAMPLES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=20000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Latched state (plan, map, hyperparameters, configuration, status): the newest value, for
#: late joiners.
QOS_LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Streams whose history matters to the recorder (every truth snapshot).
QOS_HISTORY = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: Pose publisher (field_sim): reliable, last value latched.
QOS_POSE = QOS_LATCHED
#: Subscription to ``samples``, a stream a robot's driver produces: it asks no more than any
#: publisher offers (best effort matches reliable and best-effort publishers, volatile matches
#: volatile and transient-local ones). Overridable per topic (:func:`qos_overriding`).
QOS_SAMPLES_SUBSCRIPTION = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
)
#: Subscription to ``vehicle/pose`` (a robot's localisation): as :data:`QOS_SAMPLES_SUBSCRIPTION`.
QOS_POSE_SUBSCRIPTION = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
)
#: The nav2 map_server convention for ``map``: reliable, transient local, depth 1.
QOS_MAP = QOS_LATCHED
#: Topics whose subscriptions a robot's publishers meet, with the QoS our own simulated graph
#: asks on them (:func:`graph_qos_overrides`): reliable and durable, so a lockstep survey is
#: sample-for-sample the headless one and a late node of the graph gets the history.
ROBOT_STREAMS: dict[str, QoSProfile] = {TOPIC_SAMPLES: QOS_SAMPLES,
                                        TOPIC_SAMPLE_BATCHES: QOS_SAMPLES, TOPIC_POSE: QOS_POSE}


def qos_overriding() -> QoSOverridingOptions:
    """Per-topic QoS overrides the ROS way (``qos_overrides.<topic>.subscription.<policy>``).

    History, depth, reliability and durability can be set as (read-only) parameters, e.g.
    ``-p qos_overrides./samples.subscription.reliability:=reliable``.
    """
    return QoSOverridingOptions([QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH,
                                 QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY])


def publish_latest(publisher: Any, msg: Any, timeout: float = 0.5) -> None:
    """Publish on a latched depth-1 topic without losing a message to a live subscriber.

    A late joiner gets only the newest message (``QOS_LATCHED``); a reliable writer of depth 1
    may replace a message its matched readers have not acknowledged yet, so wait (at most
    ``timeout`` s) until they have: a burst (lockstep) reaches the recorder whole.
    """
    from rclpy.duration import Duration

    publisher.publish(msg)
    if publisher.get_subscription_count():
        publisher.wait_for_all_acked(Duration(seconds=timeout))


def robot_subscription(node: Node, msg_type: Any, topic: str, callback: Callable[..., Any],
                       qos: QoSProfile, **kwargs: Any) -> Any:
    """Subscribe to a stream a robot produces with ``qos``, overridable (:func:`qos_overriding`).

    Raises:
        ConfigError: If a ``qos_overrides`` parameter names no such policy value.
    """
    from rclpy.qos_overriding_options import InvalidQosOverridesError

    try:
        return node.create_subscription(msg_type, topic, callback, QoSProfile(
            history=qos.history, depth=qos.depth, reliability=qos.reliability,
            durability=qos.durability), qos_overriding_options=qos_overriding(), **kwargs)
    except (RuntimeError, InvalidQosOverridesError) as exc:
        raise ConfigError(f"qos_overrides of {topic!r}: {exc} (reliability: reliable | "
                          "best_effort; durability: volatile | transient_local; history: "
                          "keep_last | keep_all)") from exc


def graph_qos_overrides(namespace: str = "") -> dict[str, Any]:
    """The QoS-override parameters our own simulated graph gives mapper and planner.

    Args:
        namespace: The nodes' namespace ("" or "robot1" or "/robot1").

    Returns:
        Parameter name -> value: ``samples`` and ``vehicle/pose`` subscribed reliable and
        transient local, with the depth of the simulator's history.
    """
    ns = namespace.strip("/")
    prefix = f"/{ns}/" if ns else "/"
    out: dict[str, Any] = {}
    for topic, profile in ROBOT_STREAMS.items():
        key = f"qos_overrides.{prefix}{topic}.subscription."
        out[key + "reliability"] = "reliable"
        out[key + "durability"] = "transient_local"
        out[key + "depth"] = int(profile.depth)
    return out


def graph_qos_arguments(namespace: str = "") -> list[str]:
    """:func:`graph_qos_overrides` as ``-p name:=value`` command-line arguments."""
    return [a for k, v in graph_qos_overrides(namespace).items() for a in ("-p", f"{k}:={v}")]


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` [rad] about z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def leg_yaws(start: Sequence[float] | None, waypoints: np.ndarray) -> np.ndarray:
    """Heading [rad] of each waypoint: along the leg that reaches it (nav2 goal orientation).

    The first waypoint faces away from ``start`` (the vehicle); a zero-length leg keeps the
    previous heading (0 if there is none).

    Args:
        start: ``(x, y)`` the first leg starts from, or None (the first waypoint then gets 0).
        waypoints: ``(k, >=2)`` waypoints [map units].

    Returns:
        ``(k,)`` yaws.
    """
    wp = np.asarray(waypoints, dtype=float).reshape(len(waypoints), -1)[:, :2]
    origin = wp[:1] if start is None else np.asarray(start, dtype=float).reshape(1, -1)[:, :2]
    with np.errstate(invalid="ignore"):  # NaN rows (rejected downstream) get the last yaw
        legs = wp - np.vstack([origin, wp[:-1]])
    yaws = np.zeros(wp.shape[0])
    last = 0.0
    for i, (dx, dy) in enumerate(legs):
        if math.hypot(dx, dy) > 1e-9:
            last = math.atan2(dy, dx)
        yaws[i] = last
    return yaws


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
        share = pathlib.Path(get_package_share_directory("stipp_msgs"))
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
    """Core :class:`~stipp_contract.sample.Sample` to ``stipp_msgs/Sample``."""
    msg = SampleMsg()
    msg.header.stamp = seconds_to_stamp(sample.t)
    msg.header.frame_id = frame_id
    msg.x, msg.y, msg.value = float(sample.x), float(sample.y), float(sample.value)
    msg.noise_variance = float(sample.noise_variance)
    msg.sensor_id = sensor_id
    return msg


def msg_to_sample(msg: SampleMsg) -> Sample:
    """``stipp_msgs/Sample`` to the core :class:`~stipp_contract.sample.Sample` (unvalidated)."""
    return Sample(x=msg.x, y=msg.y, t=stamp_to_seconds(msg.header.stamp), value=msg.value,
                  noise_variance=msg.noise_variance)


def pose_msg(x: float, y: float, t: float, frame_id: str, yaw: float = 0.0) -> PoseStamped:
    """A ``PoseStamped`` at (x, y) stamped with survey time ``t``, heading ``yaw`` [rad]."""
    msg = PoseStamped()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = yaw_quaternion(yaw)
    return msg


def waypoints_to_path(waypoints: np.ndarray, stamp: float, frame_id: str,
                      start: Sequence[float] | None = None) -> Path:
    """Timed waypoints ``(k, 3)`` (x, y, t) to a ``nav_msgs/Path`` stamped with the plan time.

    Each pose faces along the leg that reaches it (:func:`leg_yaws`, from ``start``).
    """
    wp = np.asarray(waypoints, float).reshape(-1, 3)
    yaws = leg_yaws(start, wp) if wp.shape[0] else np.zeros(0)
    path = Path()
    path.header.stamp = seconds_to_stamp(stamp)
    path.header.frame_id = frame_id
    path.poses = [pose_msg(x, y, t, frame_id, yaw)
                  for (x, y, t), yaw in zip(wp, yaws, strict=True)]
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


def occupancy_grid_msg(free: Callable[[np.ndarray, np.ndarray], np.ndarray],
                       bounds: Sequence[float], resolution: float, frame_id: str,
                       stamp: float = 0.0) -> Any:
    """A ``nav_msgs/OccupancyGrid`` of ``bounds`` at ``resolution``: 100 blocked, 0 free.

    The grid covers the whole domain from its lower-left corner: a span that is not a whole
    number of cells ends in a partial last column or row, which reaches past the domain (a
    rounded count left the domain's far edge off the map, where every point is blocked when
    unknown cells are, issue 25). Each cell is judged by the vectorised
    ``free(x, y)`` predicate (a field's ``is_valid``: inside the domain and off land) at the
    centre of its part inside the domain, and a point is judged by the cell that contains it
    (:func:`stipp_contract.segments.grid_region`; the far edges belong to the last cells).
    """
    from nav_msgs.msg import OccupancyGrid

    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    res = float(resolution)
    w, xs = _cells_covering(xmin, xmax, res)
    h, ys = _cells_covering(ymin, ymax, res)
    gx, gy = np.meshgrid(xs, ys)
    ok = np.asarray(free(gx.ravel(), gy.ravel()), dtype=bool)
    msg = OccupancyGrid()
    msg.header.stamp = seconds_to_stamp(stamp)
    msg.header.frame_id = frame_id
    msg.info.resolution = res
    msg.info.width, msg.info.height = w, h
    msg.info.origin.position.x, msg.info.origin.position.y = xmin, ymin
    msg.info.origin.orientation.w = 1.0
    msg.data = np.where(ok, 0, 100).astype(np.int8).tolist()
    return msg


def _cells_covering(lo: float, hi: float, res: float) -> tuple[int, np.ndarray]:
    """Cells of side ``res`` from ``lo`` that cover ``[lo, hi]``, and where each is judged.

    Returns:
        ``(count, points)``: the fewest cells reaching ``hi`` (a span within 1e-9 cells of a
        whole number is that number), and the centre of each cell's part inside ``[lo, hi]``.
    """
    n = max(1, math.ceil((hi - lo) / res - 1e-9))
    edges = np.minimum(lo + np.arange(n + 1) * res, hi)
    return n, 0.5 * (edges[:-1] + edges[1:])


def occupancy_region(msg: Any, occupied_threshold: int, unknown_is_free: bool,
                     clearance: float = 0.0,
                     bounds: Sequence[float] | None = None) -> Any:
    """A ``nav_msgs/OccupancyGrid`` as a :class:`stipp_contract.segments.Region`.

    Args:
        msg: The grid.
        occupied_threshold: Cells above it are blocked [0..100].
        unknown_is_free: Whether unknown cells (-1) and points off the grid are free.
        clearance: Distance kept from blocked cells [map units].
        bounds: The survey domain ``(xmin, xmax, ymin, ymax)``: a grid that does not overlap
            it (another frame, a wrong origin) would block everything, so it is refused.

    Raises:
        InvalidInputError: If the grid is empty, its data does not match width x height, its
            resolution is not positive, its origin is not finite, it is rotated, or it lies
            off ``bounds``.
    """
    from stipp_contract.errors import InvalidInputError
    from stipp_contract.segments import grid_region

    info = msg.info
    q = info.origin.orientation
    if info.width == 0 or info.height == 0 or len(msg.data) != info.width * info.height:
        raise InvalidInputError(f"map: {len(msg.data)} cells for {info.width} x {info.height}")
    if not (math.isfinite(info.resolution) and info.resolution > 0):
        raise InvalidInputError(f"map: resolution {info.resolution} must be > 0")
    ox, oy = info.origin.position.x, info.origin.position.y
    if not (math.isfinite(ox) and math.isfinite(oy)
            and all(math.isfinite(c) for c in (q.x, q.y, q.z, q.w))):
        raise InvalidInputError(f"map: origin ({ox}, {oy}) with orientation ({q.x}, {q.y}, "
                                f"{q.z}, {q.w}) is not finite")
    if abs(q.x) + abs(q.y) + abs(q.z) > 1e-9:
        raise InvalidInputError("map: a rotated origin is not supported")
    if bounds is not None:
        x1, y1 = ox + info.width * info.resolution, oy + info.height * info.resolution
        b = [float(v) for v in bounds]
        if x1 <= b[0] or ox >= b[1] or y1 <= b[2] or oy >= b[3]:
            raise InvalidInputError(
                f"map: it covers x [{ox:g}, {x1:g}], y [{oy:g}, {y1:g}] (frame "
                f"{msg.header.frame_id!r}), off the survey domain {b}: every sample and pose "
                "would be on land; publish the map in the survey's frame")
    data = np.asarray(msg.data, dtype=np.int16).reshape(info.height, info.width)
    return grid_region(data, (info.origin.position.x, info.origin.position.y), info.resolution,
                       occupied_threshold, unknown_is_free, clearance)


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

    if getattr(node, "configured", True) is False:
        return ""  # a managed node not configured yet: it checks when it configures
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
                               "replay", "sample_adapter")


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

    from stipp_contract.layered_params import (
        check_layers,
        command_line_layers,
        declared_parameters,
    )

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
        try:  # each params file and -p on its own: rcl keeps an earlier value of another type
            check_layers(command_line_layers(sys.argv if args is None else args,
                                             node.get_fully_qualified_name()),
                         declared_parameters(node))
        except BaseException:
            node.destroy_node()
            raise
        return node

    try:
        for warning in check_params_files(sys.argv if args is None else args, name):
            rclpy.logging.get_logger(name).warning(warning)
        run_node(make_checked, args)
    except (StippError, ParameterException) as exc:
        # ParameterException: a params file or -p value of the wrong type or out of range.
        rclpy.logging.get_logger(name).fatal(f"cannot start: {exc}")
        sys.exit(2)
