"""The ``planner`` node: receding-horizon IIG-ST / IIG / IIG-ST-adaptive planning over ROS 2.

Booth & Carpin, Sec. "Informative Planning" (Algorithm 1), "Convergence criterion" (eq. 11) and
"Path selection and planning": every replanning interval (paper: 10 time units) the planner
grows an information tree from the vehicle's current position on the map of the samples so
far, selects a path by vote and hands the first waypoints to the vehicle. This node is the
executable a vehicle runs (``ros2 run stipp_planner planner``): it needs only ``samples``
(stipp_msgs/Sample; bursts also as stipp_msgs/SampleArray on ``sample_batches``) and
``vehicle/pose`` (PoseStamped), from a robot or from ``field_sim``.

Protocol (``docs/graph.md``): the replanning instants are ``t_k = k * replanning_interval`` of
survey time (ROS time minus ``mission_start``). At ``t_k`` the node waits for a pose stamped
``>= t_k`` and a sample stamped ``>= t_k`` (at most ``sample_wait_timeout`` s of wall time for
the sample), runs the planner from :mod:`stipp_planner.planning.planners` with the random
generator ``np.random.default_rng([seed, k])``, and publishes

* ``waypoints`` (nav_msgs/Path, latched): header.stamp = ``t_k``, each pose stamped with its
  planned arrival time;
* ``goal_pose`` (PoseStamped, latched): the next waypoint, for a nav2 bt_navigator;
* ``planner/tree`` (MarkerArray, latched): the tree's edges (LINE_LIST) and nodes (POINTS),
  ``z = t * tree_z_scale``;
* ``planner/status`` (stipp_msgs/PlannerStatus): one per replanning (and one when it holds).

Samples pass the same :class:`~stipp_planner.nodes.common.SampleGate` as the mapper's; poses
that are in another frame, non-finite, outside the domain or on land, older than the last one,
or farther than the vehicle can have moved (``pose_jump_tolerance``; three consistent jumped
poses are taken as a re-localisation) are rejected. Every rejection is counted by reason on
``/diagnostics`` and logged, rate-limited.

If no sample arrives for ``stale_timeout`` s of wall time (a dead simulator or sensor), it holds
its last plan, says so in a status message and in the log, and resumes when samples return.
Parameters changed at run time take effect at the next replanning; invalid ones are rejected
with the reason :class:`~stipp_planner.planning.config.PlannerConfig` gives.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from stipp_field_sim import ros_io
from stipp_msgs.msg import PlannerStatus, SampleArray
from stipp_msgs.msg import Sample as SampleMsg
from stipp_planner.errors import ConfigError, InvalidInputError, StippError
from stipp_planner.gp.validation import ValueLimits
from stipp_planner.nodes.common import (
    CallbackGuard,
    ConfigPublisher,
    EarlySamples,
    SampleGate,
    diagnostic_array,
    land_mask,
    parameter_values,
    planning_water,
    sim_clock_unset,
)
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import INFORMED_PLANNERS, make_planner
from stipp_planner.planning.receding_horizon import SurveyState, check_waypoints
from stipp_planner.planning.sample_window import planning_samples

__all__ = ["POSE_REJECT_REASONS", "PlannerNode", "check_node_parameters", "main"]

_EPS = 1e-6
#: What a failed plan may raise; the last plan is kept (ours, numpy / scipy / torch numerics,
#: the compiled gain kernel's RuntimeError / ValueError, GPyTorch's NotPSDError).
PLAN_FAILURES: tuple[type[BaseException], ...] = (StippError, ArithmeticError, ValueError,
                                                  RuntimeError)
#: Every reason a pose can be rejected for (counted as ``pose_rejected_<reason>``).
POSE_REJECT_REASONS: tuple[str, ...] = ("wrong_frame_id", "non_finite", "out_of_domain",
                                        "on_land", "time_reversed", "jump")
#: PlannerConfig fields the node exposes as parameters -> (description, low, high).
_CONFIG_PARAMS: dict[str, tuple[str, float | None, float | None]] = {
    "max_speed": ("vehicle speed limit [map units / s] (paper: 100 per 5 s = 20)", 1e-9, 1e12),
    "sampling_interval": ("time between samples; every tree edge spans it [s] (paper: 5)",
                          1e-6, 1e9),
    "replanning_interval": ("time between replanning instants t_k, a multiple of "
                            "sampling_interval [s] (paper: 10)", 1e-6, 1e9),
    "t_max": ("mission end, survey time [s] (paper: 100)", 1e-6, 1e12),
    "max_distance": ("distance budget of the whole survey [map units]; .inf for none",
                     1e-9, math.inf),
    "planning_horizon": ("how far ahead one plan looks [s]", 1e-6, 1e12),
    "variance_threshold": ("stop growing when the predicted mean posterior variance reaches "
                           "this fraction of the prior variance (outputscale), in (0, 1] "
                           "(paper: 0.15, eq. 11)", 0.0, 1.0),
    "ric_threshold": ("IIG relative-information-contribution threshold [-]", 0.0, 1e9),
    "ric_window": ("RIC values averaged [-]", 1, 1_000_000),
    "stop_rules": ("optional stopping rules, a subset of [variance_threshold, ric]", None, None),
    "max_iterations": ("cap on tree iterations per plan (lockstep surveys are capped by it)",
                       1, 100_000_000),
    "max_wall_time": ("cap on the wall time of one planning call [s]", 1e-6, 1e9),
    "max_nodes": ("cap on tree nodes per plan, root included [-]", 1, 100_000_000),
    "batch_size": ("tree iterations per batched information-model call (1: one at a time, "
                   "node for node) [-]", 1, 100_000),
    "near_radius": ("near-neighbour radius of the tree [map units]", 1e-9, 1e12),
    "max_near": ("near nodes extended per iteration [-]", 1, 1_000_000),
    "min_child_separation": ("smallest distance between two children of a node [map units]",
                             0.0, 1e12),
    "pruning": ("branch-and-bound pruning on/off", None, None),
    "bound_lattice": ("lattice points per axis of the pruning bound [-]", 1, 10_000),
    "path_length_fraction": ("path selection keeps paths longer than this fraction of the "
                             "longest, in [0, 1)", 0.0, 1.0),
    "path_similarity": ("similarity ratio above which two paths compete, in [0, 1)", 0.0, 1.0),
    "spatial_lengthscale": ("GP spatial length scale l_s [map units] (paper: 30)", 1e-9, 1e12),
    "temporal_lengthscale": ("GP temporal length scale l_t [s] (paper: 20)", 1e-9, 1e12),
    "outputscale": ("GP prior variance sigma^2 [field units^2]", 1e-12, 1e12),
    "noise_variance": ("GP observation noise variance sigma_n^2 [field units^2]", 1e-12, 1e12),
    "spatial_kernel": ("spatial kernel: matern | rbf", None, None),
    "spatial_nu": ("Matern smoothness of the spatial kernel: 0.5 | 1.5 | 2.5", 0.5, 2.5),
    "temporal_kernel": ("temporal kernel: rbf | matern | none", None, None),
    "grid_nx": ("query grid points along x [-] (paper: 25)", 1, 10_000),
    "grid_ny": ("query grid points along y [-] (paper: 25)", 1, 10_000),
    "grid_nt": ("query grid points along t over [0, t_max] [-] (paper: 50)", 2, 100_000),
    "backend": ("information backend: exact | love", None, None),
    "adaptive_iterations": ("optimiser iterations per refit (IIG-ST-adaptive) [-]", 0, 100_000),
    "adaptive_min_samples": ("samples needed before IIG-ST-adaptive refits [-]", 0, 100_000_000),
    "max_planning_samples": ("most past observations one replanning uses, the newest: bounds "
                             "a plan's cost and the node's memory on long missions [-]",
                             1, 100_000_000),
    "planning_window_epsilon": ("0: plan with observations of every time; in (0, 1): leave out "
                                "those whose temporal correlation with the newest is below it "
                                "[-]", 0.0, 0.999999),
    "max_memory_mb": ("refuse a query grid / tree whose arrays would need more than this "
                      "[MiB]", 1.0, 1e9),
}


def planner_config_from_parameters(values: dict[str, Any]) -> PlannerConfig:
    """Build the :class:`PlannerConfig` that a set of node parameter values describes.

    Args:
        values: Parameter name -> value (at least every key of ``_CONFIG_PARAMS``).

    Returns:
        The validated configuration.

    Raises:
        ConfigError: If a value or a cross-parameter rule is invalid.
    """
    fields = {k: values[k] for k in _CONFIG_PARAMS}
    fields["stop_rules"] = tuple(fields["stop_rules"])
    return PlannerConfig(**fields)


def check_node_parameters(values: dict[str, Any]) -> PlannerConfig:
    """Validate the planner node's parameters together.

    Args:
        values: Parameter name -> value.

    Returns:
        The planner configuration they describe.

    Raises:
        ConfigError: On the first invalid value, with a message naming it.
    """
    if values["planner"] not in INFORMED_PLANNERS:
        raise ConfigError(
            f"planner must be one of {list(INFORMED_PLANNERS)}, got {values['planner']!r}"
        )
    if not 0.0 < values["variance_threshold"] <= 1.0:
        raise ConfigError(
            f"variance_threshold must be in (0, 1], got {values['variance_threshold']!r}"
        )
    b = list(values["bounds"])
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[0] >= b[1] or b[2] >= b[3]:
        raise ConfigError(f"bounds must be [xmin, xmax, ymin, ymax] with min < max, got {b}")
    config = planner_config_from_parameters(values)
    try:
        config.hyperparameters()
    except InvalidInputError as exc:
        raise ConfigError(str(exc)) from exc
    return config


@dataclasses.dataclass
class _Pose:
    x: float
    y: float
    t: float  # survey time [s]


class PlannerNode(Node):
    """Receding-horizon informative planner (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("planner", **kwargs)
        defaults = PlannerConfig()
        d = ros_io.declare
        d(self, "planner", "IIG-ST", "planner: IIG-ST | IIG | IIG-ST-adaptive")
        d(self, "seed", 0, "seed; replanning k uses np.random.default_rng([seed, k])",
          0, 2**62)
        d(self, "frame_id", "map", "map frame of samples, poses and the plan")
        d(self, "bounds", [0.0, 500.0, 0.0, 500.0],
          "survey domain [xmin, xmax, ymin, ymax] [map units]")
        d(self, "mission_start", 0.0,
          "ROS time of survey time 0 [s]; negative: the stamp of the first pose received",
          -1.0, 1e12)
        d(self, "stamp_tolerance", 1.0,
          "slack on the admissible sample stamps [mission_start, now] [s]", 0.0, 1e9)
        d(self, "sample_wait_timeout", 5.0,
          "wall time to wait for the sample at t_k before planning without it [s]", 0.0, 1e6)
        d(self, "stale_timeout", 30.0,
          "wall time without samples after which the last plan is held [s]", 0.1, 1e9)
        d(self, "land_mask", "", "land cells the plan may not enter: '' (none) | 'ocean' | "
          "'netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]' (a user's raster)",
          read_only=True)
        d(self, "pose_jump_tolerance", 50.0,
          "a pose farther than max_speed * dt + this from the last one is rejected as a jump; "
          "3 consistent jumped poses in a row are accepted (re-localisation) [map units]",
          0.0, 1e12)
        d(self, "tree_z_scale", 1.0, "z of tree markers per s of node time [map units / s]",
          0.0, 1e9)
        d(self, "max_abs_value", 1e6, "samples with |value| above this are rejected as "
          "implausible (DBL_MAX, fill sentinels) [field units]", 1e-12, 1e30, read_only=True)
        d(self, "max_abs_coordinate", 1e9, "samples with |x| or |y| above this are rejected "
          "as implausible [map units]", 1e-9, 1e15, read_only=True)
        for name, (desc, low, high) in _CONFIG_PARAMS.items():
            default = getattr(defaults, name)
            if name == "stop_rules":
                default = list(default)
            d(self, name, default, desc, low, high)
        self._config = check_node_parameters(self._values())
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._is_valid = land_mask(self._param("land_mask"))
        self._guard = CallbackGuard(self.get_logger())
        self._received = 0
        self._gate = self._make_gate()
        self._early = EarlySamples()
        for kind in POSE_REJECT_REASONS:
            self._gate.counts[f"pose_rejected_{kind}"] = 0
        self._jumped: list[_Pose] = []
        self._X: list[tuple[float, float, float]] = []
        self._y: list[float] = []
        self._samples_trimmed = 0
        self._latest_sample_t = -math.inf
        self._last_sample_wall: float | None = None
        self._pose: _Pose | None = None
        self._travelled = 0.0
        self._k = 0
        self._planned_k = -1
        self._wait_since: float | None = None
        self._holding = False
        self._held_k = -1
        self._last_plan_t: float | None = None
        self._done = False
        self._planner: Any = None
        self._planner_key: tuple[Any, ...] | None = None
        self._diag_dirty = True
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        # Load torch and the compiled gain now, before the subscriptions exist: a node that
        # took seconds to start spinning after subscribing would join the mission late.
        from stipp_planner.gp import native

        self.get_logger().info(f"information gain: {native.describe()}")

        self._pub_path = self.create_publisher(Path, ros_io.TOPIC_WAYPOINTS, ros_io.QOS_LATCHED)
        self._pub_goal = self.create_publisher(PoseStamped, ros_io.TOPIC_GOAL,
                                               ros_io.QOS_LATCHED)
        self._pub_tree = self.create_publisher(MarkerArray, ros_io.TOPIC_TREE,
                                               ros_io.QOS_LATCHED)
        self._pub_status = self.create_publisher(PlannerStatus, ros_io.TOPIC_STATUS,
                                                 ros_io.QOS_HISTORY)
        from diagnostic_msgs.msg import DiagnosticArray

        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        ConfigPublisher(self, planner_param="planner", seed_param="seed").publish()
        guard = self._guard.wrap  # every callback inside the exception boundary
        self.create_subscription(SampleMsg, ros_io.TOPIC_SAMPLES,
                                 guard("samples", self._on_sample_msg), ros_io.QOS_SAMPLES)
        # Drivers that sample fast send bursts; each sample is admitted like a single one.
        self.create_subscription(SampleArray, ros_io.TOPIC_SAMPLE_BATCHES,
                                 guard("sample_batches", self._on_sample_batch),
                                 ros_io.QOS_SAMPLES)
        self.create_subscription(PoseStamped, ros_io.TOPIC_POSE, guard("pose", self._on_pose),
                                 ros_io.QOS_POSE)
        self.create_timer(0.05, guard("tick", self._tick), clock=self._wall)
        self.create_timer(1.0, guard("diagnostics", self._publish_diagnostics), clock=self._wall)
        self.get_logger().info(
            f"planner {self._config_summary()} ready; waiting for samples and vehicle/pose"
        )

    # Parameters -----------------------------------------------------------------------

    def _values(self, changes: list[Parameter] | None = None) -> dict[str, Any]:
        return parameter_values(self, changes)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            check_node_parameters(self._values(params))
        except (ConfigError, InvalidInputError) as exc:
            self.get_logger().warn(f"rejected parameter update: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _config_summary(self) -> str:
        c = self._config
        return (f"{self._param('planner')} (t_max {c.t_max:g} s, replanning every "
                f"{c.replanning_interval:g} s, sampling every {c.sampling_interval:g} s, "
                f"speed {c.max_speed:g}, grid {c.grid_nx}x{c.grid_ny}x{c.grid_nt}, "
                f"max_iterations {c.max_iterations})")

    def _make_gate(self) -> SampleGate:
        b = self._param("bounds")
        return SampleGate(bounds=(b[0], b[1], b[2], b[3]), frame_id=self._param("frame_id"),
                          mission_start=self._mission_start_or_zero(),
                          stamp_tolerance=self._param("stamp_tolerance"),
                          is_valid=self._is_valid,
                          limits=ValueLimits(max_abs_value=self._param("max_abs_value"),
                                             max_abs_coordinate=self._param("max_abs_coordinate")))

    # Time -----------------------------------------------------------------------------

    def _mission_start_or_zero(self) -> float:
        start = self._param("mission_start")
        return start if start >= 0 else getattr(self, "_first_pose_stamp", 0.0)

    def _survey_time(self, stamp_s: float) -> float:
        return stamp_s - self._mission_start_or_zero()

    def _now(self) -> float:
        """Current ROS time [s] (``/clock`` under ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self, survey_t: float) -> Any:
        return ros_io.seconds_to_stamp(survey_t + self._mission_start_or_zero())

    # Inputs ---------------------------------------------------------------------------

    def _on_sample_batch(self, batch: SampleArray) -> None:
        for msg in batch.samples:
            self._on_sample_msg(msg)

    def _on_sample_msg(self, msg: SampleMsg) -> None:
        self._received += 1
        self._on_sample(msg)

    def _on_sample(self, msg: SampleMsg, replayed: bool = False) -> None:
        stamp = ros_io.stamp_to_seconds(msg.header.stamp)
        if not replayed and self._early.hold_if_early(self, self._gate, msg):
            return
        verdict = self._gate.admit(msg.x, msg.y, stamp, msg.value, msg.noise_variance,
                                   msg.header.frame_id, self._now())
        self._diag_dirty = True
        if verdict is not None:
            self.get_logger().warn(f"rejected sample ({verdict[0]}): {verdict[1]}",
                                   throttle_duration_sec=5.0)
            return
        t = self._survey_time(stamp)
        self._X.append((msg.x, msg.y, t))
        self._y.append(msg.value)
        cap = self._config.max_planning_samples
        if len(self._y) >= 2 * cap:
            # A plan uses at most the newest `cap` (planning.sample_window): keep only those,
            # chosen by the same rule, once per `cap` samples, so memory stays bounded.
            X, y = planning_samples(np.asarray(self._X, dtype=float),  # noqa: N806
                                    np.asarray(self._y, dtype=float), cap)
            self._samples_trimmed += len(self._y) - cap
            self._X = [tuple(row) for row in X.tolist()]
            self._y = y.tolist()
            self.get_logger().info(
                f"kept the newest {cap} samples for planning ({self._samples_trimmed} older "
                "ones dropped so far; max_planning_samples)", throttle_duration_sec=60.0)
        self._latest_sample_t = max(self._latest_sample_t, t)
        self._last_sample_wall = time.monotonic()
        if self._holding:
            self._holding = False
            self.get_logger().info("samples are arriving again; resuming replanning")

    def _on_pose(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id
        x, y = msg.pose.position.x, msg.pose.position.y
        stamp = ros_io.stamp_to_seconds(msg.header.stamp)
        b = self._param("bounds")
        verdict = None
        if frame != self._param("frame_id"):
            verdict = ("wrong_frame_id",
                       f"frame_id {frame!r}, expected {self._param('frame_id')!r}")
        elif not (math.isfinite(x) and math.isfinite(y) and math.isfinite(stamp)):
            verdict = ("non_finite", f"pose ({x}, {y}) at {stamp}")
        elif not (b[0] <= x <= b[1] and b[2] <= y <= b[3]):
            verdict = ("out_of_domain", f"pose ({x:g}, {y:g}) outside the domain {list(b)}")
        elif self._is_valid is not None and not self._is_valid(x, y):
            verdict = ("on_land", f"pose ({x:g}, {y:g}) is on land")
        if verdict is None and self._param("mission_start") < 0 and \
                not hasattr(self, "_first_pose_stamp"):
            self._first_pose_stamp = stamp
            self._gate.mission_start = stamp
            self.get_logger().info(f"mission start set to the first pose stamp, {stamp:.3f} s")
        pose = _Pose(x, y, self._survey_time(stamp))
        last = self._pose
        if verdict is None and last is not None and pose.t < last.t - _EPS:
            verdict = ("time_reversed",
                       f"pose stamped {pose.t:.3f} s is older than the last one ({last.t:.3f} s)")
        relocalised = False
        if verdict is None and last is not None and not self._reachable(last, pose):
            streak = self._jumped
            self._jumped = streak + [pose] if streak and self._reachable(streak[-1], pose) \
                else [pose]
            if len(self._jumped) >= 3:
                relocalised = True
                self.get_logger().warn(
                    f"accepting the vehicle at ({x:g}, {y:g}) after {len(self._jumped)} "
                    f"consistent poses away from ({last.x:g}, {last.y:g}) (re-localisation?)")
            else:
                jump = math.hypot(x - last.x, y - last.y)
                verdict = ("jump", f"pose ({x:g}, {y:g}) is {jump:.1f} map units from the last "
                           f"one, {pose.t - last.t:.3f} s after it")
        if verdict is not None:
            self._gate.counts[f"pose_rejected_{verdict[0]}"] += 1
            self._diag_dirty = True
            self.get_logger().warn(f"rejected pose ({verdict[0]}): {verdict[1]}",
                                   throttle_duration_sec=5.0)
            return
        self._jumped = []
        if last is not None and not relocalised:
            self._travelled += math.hypot(x - last.x, y - last.y)
        self._pose = pose

    def _reachable(self, a: _Pose, b: _Pose) -> bool:
        """Whether the vehicle can get from ``a`` to ``b`` (speed limit plus the tolerance)."""
        limit = self._config.max_speed * max(b.t - a.t, 0.0) + self._param("pose_jump_tolerance")
        return math.hypot(b.x - a.x, b.y - a.y) <= limit

    # Replanning -----------------------------------------------------------------------

    def _tick(self) -> None:
        for msg in self._early.release(sim_clock_unset(self)):
            self._on_sample(msg, replayed=True)
        if self._done:
            return
        self._check_stale()
        if self._pose is None:
            return
        cfg = self._config
        now_t = self._survey_time(self._now())
        # A (re)started planner joins at the current instant, never at an old one.
        k_now = int(math.floor((max(now_t, self._pose.t) + _EPS) / cfg.replanning_interval))
        if k_now > self._k:
            self._k = k_now
            self._wait_since = None
        k = self._k
        t_k = k * cfg.replanning_interval
        if t_k >= cfg.t_max - _EPS:
            self._done = True
            self.get_logger().info(f"mission time t_max = {cfg.t_max:g} s reached; "
                                   "no further replanning")
            return
        if k == self._planned_k or now_t < t_k - _EPS or self._pose.t < t_k - _EPS:
            return
        if self._holding:
            if self._held_k != k:
                self._held_k = k
                self._publish_hold(k, t_k)
            return
        if self._latest_sample_t < t_k - _EPS:
            wall = time.monotonic()
            if self._wait_since is None:
                self._wait_since = wall
            if wall - self._wait_since < self._param("sample_wait_timeout"):
                return
            self.get_logger().warn(
                f"no sample stamped >= t_{k} = {t_k:g} s after "
                f"{self._param('sample_wait_timeout'):g} s; planning with the "
                f"{len(self._y)} samples received (latest at {self._latest_sample_t:g} s)"
            )
        self._plan(k, t_k)

    def _check_stale(self) -> None:
        if self._holding or self._last_sample_wall is None or self._last_plan_t is None:
            return
        silent = time.monotonic() - self._last_sample_wall
        if silent > self._param("stale_timeout"):
            self._holding = True
            self._held_k = self._k
            self.get_logger().warn(
                f"no sample for {silent:.0f} s (field simulator or sensor down?): holding the "
                f"last plan, made at t = {self._last_plan_t:g} s"
            )
            self._publish_hold(self._k, self._k * self._config.replanning_interval)

    def _publish_hold(self, k: int, t_k: float) -> None:
        silent = time.monotonic() - (self._last_sample_wall or time.monotonic())
        status = PlannerStatus()
        status.header.stamp = self._stamp(t_k)
        status.header.frame_id = self._param("frame_id")
        status.replanning_index = k
        status.planner = self._param("planner")
        status.stop_reason = ""
        status.message = (f"holding last plan (made at t = {self._last_plan_t:g} s): no sample "
                          f"for {silent:.0f} s; field simulator or sensor down?")
        self._pub_status.publish(status)

    def _get_planner(self) -> Any:
        values = self._values()
        config = check_node_parameters(values)
        key = (values["planner"], config, tuple(values["bounds"]), values["seed"])
        if key != self._planner_key:
            if self._planner_key is not None:
                self.get_logger().info(f"parameters changed; now {self._config_summary()}")
            b = values["bounds"]
            self._planner = make_planner(values["planner"], config, np.random.default_rng(0),
                                         bounds=(b[0], b[1], b[2], b[3]),
                                         is_valid=planning_water(self._is_valid,
                                                                 config.step_length),
                                         seed=values["seed"])
            self._planner_key = key
        self._config = config
        return self._planner

    def _plan(self, k: int, t_k: float) -> None:
        planner = self._get_planner()
        cfg = self._config
        pose = self._pose
        assert pose is not None  # noqa: S101 - _tick checked it
        b = self._param("bounds")
        state = SurveyState(
            x=pose.x, y=pose.y, t=t_k,
            samples_X=np.asarray(self._X, dtype=float).reshape(-1, 3),
            samples_y=np.asarray(self._y, dtype=float),
            path_length=self._travelled,
            remaining_distance=max(cfg.max_distance - self._travelled, 0.0),
            t_max=cfg.t_max, bounds=(b[0], b[1], b[2], b[3]),
        )
        tic = time.perf_counter()
        try:
            waypoints = check_waypoints(planner.plan(state), state, cfg.max_speed,
                                        name=planner.name)
        except PLAN_FAILURES as exc:  # e.g. the compiled kernel's RuntimeError / ValueError
            self._planned_k = k
            self.get_logger().error(f"planning at t_{k} = {t_k:g} s failed: {exc}; "
                                    "keeping the last plan")
            self._status(k, t_k, time.perf_counter() - tic, None,
                         f"planning failed: {exc}; keeping the last plan")
            return
        wall = time.perf_counter() - tic
        self._planned_k = k
        # A simulator in lockstep sends nothing while we plan: silence counts from here.
        self._last_sample_wall = max(self._last_sample_wall or 0.0, time.monotonic())
        report = getattr(planner, "last_report", None)
        if waypoints.shape[0] == 0:
            self.get_logger().warn(f"no feasible plan at t_{k} = {t_k:g} s; keeping the last")
            self._status(k, t_k, wall, report, "no feasible plan; keeping the last plan")
            return
        frame = self._param("frame_id")
        offset = self._mission_start_or_zero()
        shifted = waypoints.copy()
        shifted[:, 2] += offset
        self._pub_path.publish(ros_io.waypoints_to_path(shifted, t_k + offset, frame))
        self._pub_goal.publish(ros_io.pose_msg(shifted[0, 0], shifted[0, 1], shifted[0, 2],
                                               frame))
        tree = getattr(planner, "last_tree", None)
        if tree is not None:
            self._pub_tree.publish(self._tree_markers(tree, waypoints, t_k))
        self._last_plan_t = t_k
        message = (f"{waypoints.shape[0]} waypoints to t = {waypoints[-1, 2]:g} s from "
                   f"{len(self._y)} samples")
        fitted = getattr(report, "hyperparameters", None)
        if fitted:  # IIG-ST-adaptive: the refitted planning kernel
            message += "; refit " + ", ".join(
                f"{k} {v:.4g}" for k, v in fitted.items()
                if k in ("spatial_lengthscale", "temporal_lengthscale", "outputscale",
                         "noise_variance"))
        self._status(k, t_k, wall, report, message)
        self.get_logger().info(
            f"t_{k} = {t_k:g} s: {waypoints.shape[0]} waypoints, "
            f"tree {getattr(report, 'tree_size', None)} nodes "
            f"({getattr(report, 'stop_reason', None)}), {wall:.2f} s wall"
        )

    def _status(self, k: int, t_k: float, wall: float, report: Any, message: str) -> None:
        status = PlannerStatus()
        status.header.stamp = self._stamp(t_k)
        status.header.frame_id = self._param("frame_id")
        status.replanning_index = k
        status.planner = self._param("planner")
        status.planning_wall_time = float(wall)
        status.message = message
        if report is not None:
            status.tree_size = int(report.tree_size or 0)
            status.information_gain = float(report.gain or 0.0)
            status.predicted_mean_variance = float(
                report.predicted_variance if report.predicted_variance is not None else math.nan
            )
            status.stop_reason = str(report.stop_reason or "")
        self._pub_status.publish(status)

    def _tree_markers(self, tree: Any, waypoints: np.ndarray, t_k: float) -> MarkerArray:
        frame = self._param("frame_id")
        zs = self._param("tree_z_scale")
        stamp = self._stamp(t_k)
        xyt = np.asarray(tree.xyt, dtype=float)
        parents = np.asarray(tree.parents)

        def point(p: np.ndarray) -> Point:
            return Point(x=float(p[0]), y=float(p[1]), z=float(p[2] * zs))

        edges = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns="edges", id=0)
        nodes = Marker(type=Marker.POINTS, action=Marker.ADD, ns="nodes", id=1)
        plan = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns="plan", id=2)
        for m in (edges, nodes, plan):
            m.header.frame_id, m.header.stamp = frame, stamp
            m.pose.orientation.w = 1.0
        edges.scale.x = 1.0
        edges.color = ColorRGBA(r=0.3, g=0.6, b=1.0, a=0.6)
        nodes.scale.x = nodes.scale.y = 4.0
        nodes.color = ColorRGBA(r=1.0, g=0.8, b=0.2, a=1.0)
        plan.scale.x = 3.0
        plan.color = ColorRGBA(r=1.0, g=0.2, b=0.2, a=1.0)
        for i in range(1, xyt.shape[0]):
            edges.points += [point(xyt[parents[i]]), point(xyt[i])]
        nodes.points = [point(p) for p in xyt]
        plan.points = [point(xyt[0])] + [point(p) for p in waypoints]
        return MarkerArray(markers=[edges, nodes, plan])

    def _publish_diagnostics(self) -> None:
        counts = dict(self._gate.counts)
        counts["samples_in_training_set"] = len(self._y)
        counts["samples_trimmed"] = self._samples_trimmed
        counts["holding_last_plan"] = str(self._holding).lower()
        counts["received"] = self._received
        counts["held_for_clock"] = len(self._early)
        counts.update(self._guard.diagnostics())
        self._pub_diag.publish(diagnostic_array(
            f"{self.get_fully_qualified_name()}: samples", self.get_fully_qualified_name(),
            counts, self.get_clock().now().to_msg(),
            "holding the last plan: no samples" if self._holding else
            f"{self._gate.counts['accepted']} accepted, {self._gate.rejected} rejected",
            level=1 if self._holding else None,
        ))


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner planner``."""
    ros_io.run_or_exit(PlannerNode, "planner", args)


if __name__ == "__main__":
    main()
