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
generator ``np.random.default_rng([seed, k])``, and publishes the plan on ``waypoints``,
``goal_pose``, ``planner/tree`` and ``planner/status``, all latched
(:mod:`~stipp_planner.nodes.plan_outputs`).

Samples pass the same :class:`~stipp_planner.nodes.common.SampleGate` as the mapper's; poses
that are in another frame, non-finite, outside the domain or on land, older than the last one,
or farther than the vehicle can have moved (``pose_jump_tolerance``; three consistent jumped
poses are taken as a re-localisation) are rejected. Every rejection is counted by reason on
``/diagnostics`` and logged, rate-limited.

A fleet (``fleet``: the vehicles' namespaces in replanning order, this node's among them;
``docs/graph.md`` "Multi-robot surveys"): the node also takes the other vehicles' ``samples``,
publishes each plan on ``fleet/plan`` and, with ``fleet_coordination: sequential``, plans in
turn (:mod:`~stipp_planner.nodes.fleet_link`).

If no sample arrives for ``stale_timeout`` s of wall time (a dead simulator or sensor), it holds
its last plan, says so in a status message and in the log, and resumes when samples return.
Parameters changed at run time take effect at the next replanning; invalid ones are rejected
with the reason :class:`~stipp_planner.planning.config.PlannerConfig` gives.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import uuid
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header, String

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.msg import SampleArray
from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.gp.validation import ValueLimits
from stipp_planner.nodes.common import (
    ConfigPublisher,
    EarlySamples,
    SampleGate,
    SamplesAheadOfClock,
    diagnostic_array,
    fleet_namespaces,
    parameter_values,
    sim_clock_unset,
)
from stipp_planner.nodes.diagnostics_summary import PlannerState, planner_summary
from stipp_planner.nodes.fleet_link import TOPIC_FLEET_PLAN, FleetLink
from stipp_planner.nodes.fleet_protocol import PlannerClaims
from stipp_planner.nodes.free_space import free_space
from stipp_planner.nodes.geo_frame import GeoFrame
from stipp_planner.nodes.health_levels import HealthLevels
from stipp_planner.nodes.managed import ManagedNode
from stipp_planner.nodes.mission_start import MissionStart
from stipp_planner.nodes.nav2_goal_sender import Nav2GoalSender, declare_goal_parameters
from stipp_planner.nodes.plan_job import PlanJob, plan_outcome, planner_status
from stipp_planner.nodes.plan_outputs import PlanOutputs
from stipp_planner.nodes.plan_start import PlannerCache, start_job
from stipp_planner.nodes.planner_parameters import (
    CONFIG_PARAMS,
    NODE_PARAMS,
    check_node_parameters,
    config_summary,
    planner_config_from_parameters,
    pose_gate_settings,
    sample_gate_settings,
    schedule_settings,
    survey_t_max,
)
from stipp_planner.nodes.planning_samples import (
    PlanningSamples,
    SampleKey,
    admit_sample,
    sample_key,
)
from stipp_planner.nodes.pose_intake import admit_pose
from stipp_planner.nodes.world_land import land_mask
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.fleet_turns import FleetTurns
from stipp_planner.planning.pose_gate import POSE_REJECT_REASONS, PoseGate
from stipp_planner.planning.replan_scheduler import ReplanScheduler
from stipp_planner.planning.stamp_watch import StampWatch

__all__ = ["POSE_REJECT_REASONS", "PlannerNode", "check_node_parameters", "main",
           "planner_config_from_parameters"]

#: Latched ``std_msgs/String`` "<start ns> <id>" every planner publishes: two planners on one
#: vehicle see each other, and the one that started later stands by.
TOPIC_CLAIM = "planner/claim"
#: Re-plans of one instant after rejections by the vehicle, each with its own random tree.
_MAX_REPLANS = 2
class PlannerNode(ManagedNode):
    """Receding-horizon informative planner (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        self._stopping = threading.Event()  # destroy_node reads these in every state
        self._job: PlanJob | None = None
        super().__init__("planner", **kwargs)  # a managed node: autostart runs _allocate

    def _allocate(self) -> None:
        """Configure: parameters, publishers, subscriptions, timers, state (nodes.managed)."""
        self._declare_parameters()
        self._build_state()
        self._wire()

    def _declare_parameters(self) -> None:
        """The parameter table: every parameter, typed, with its description and range.

        The node's own (:data:`~stipp_planner.nodes.planner_parameters.NODE_PARAMS`), the
        planner settings (``CONFIG_PARAMS``), then those of the GPS frame and the Nav2 output.
        """
        defaults = PlannerConfig()
        d = ros_io.declare
        for name, (default, desc, low, high, read_only) in NODE_PARAMS.items():
            d(self, name, default, desc, low, high, read_only=read_only)
        for name, (desc, low, high) in CONFIG_PARAMS.items():
            default = getattr(defaults, name)
            if name == "stop_rules":
                default = list(default)
            d(self, name, default, desc, low, high)
        self._geo = GeoFrame(self, plan_output=True)  # pose_source, datum, area (docs/gps.md)
        declare_goal_parameters(self)
        self._config = check_node_parameters(self._values())
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _build_state(self) -> None:
        """The gates, the schedule and the stores, from the parameters."""
        self._land = land_mask(self._param("land_mask"), self._param("clearance"))
        self._map_msg: Any = None
        self._is_valid = self._geo.within_area(self._land)
        self._guard = CallbackGuard(self.get_logger())
        self._received = 0
        self._mission = MissionStart(self._param("mission_start"), self._sim_time())
        v = self._values()
        self._gate = SampleGate(**sample_gate_settings(v),
                                mission_start=self._mission.value or 0.0, is_valid=self._is_valid,
                                limits=ValueLimits(max_abs_value=v["max_abs_value"],
                                                   max_abs_coordinate=v["max_abs_coordinate"]))
        self._poses = PoseGate(**pose_gate_settings(v, self._config), is_valid=self._is_valid)
        self._pose_clock = StampWatch("vehicle/pose", self._param("stamp_tolerance"),
                                      2.0 * self._config.replanning_interval)
        self._clock_problem_at = -math.inf
        self._health = HealthLevels()
        self._last_plan_wall: float | None = None
        self._schedule = ReplanScheduler(**schedule_settings(v, self._config))
        self._early = EarlySamples()
        self._samples = PlanningSamples()  # in (stamp, vehicle) order, whichever path
        # Sim time: samples ahead of a lagging /clock, as (message, vehicle); more than two
        # replanning intervals ahead is not a lag.
        self._ahead = SamplesAheadOfClock(2.0 * self._config.replanning_interval)
        self._params_changed = False
        self._job: PlanJob | None = None
        self._stopping = threading.Event()
        self._planners = PlannerCache()
        self._claims = PlannerClaims((time.time_ns(), uuid.uuid4().hex))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

    def _wire(self) -> None:
        """Publishers, subscriptions and timers (every callback inside the guard)."""
        # Load torch and the compiled gain now, before the subscriptions exist: a node that
        # took seconds to start spinning after subscribing would join the mission late.
        from stipp_planner.gp import native

        self.get_logger().info(f"information gain: {native.describe()}")

        self._out = PlanOutputs(self)  # waypoints, goal_pose, planner/tree, planner/status
        self._goals = Nav2GoalSender(self, self._out.status)  # output: a Nav2 action
        self._pub_claim = self.create_publisher(String, TOPIC_CLAIM, ros_io.QOS_LATCHED)
        self._pub_claim.publish(String(data=self._claims.message))
        from diagnostic_msgs.msg import DiagnosticArray

        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        ConfigPublisher(self, planner_param="planner", seed_param="seed").publish()
        guard = self._guard.wrap  # every callback inside the exception boundary
        ros_io.robot_subscription(self, SampleMsg, ros_io.TOPIC_SAMPLES,
                                  guard("samples", self._on_sample_msg),
                                  ros_io.QOS_SAMPLES_SUBSCRIPTION)
        # Drivers that sample fast send bursts; each sample is admitted like a single one.
        ros_io.robot_subscription(self, SampleArray, ros_io.TOPIC_SAMPLE_BATCHES,
                                  guard("sample_batches", self._on_sample_batch),
                                  ros_io.QOS_SAMPLES_SUBSCRIPTION)
        self._geo.subscribe_position(guard, self._on_pose)  # vehicle/pose or vehicle/fix
        # Recovery by a reliable path of our own: the mapper's latched training set brings
        # what a restarted planner (or a lossy best-effort link) missed.
        self.create_subscription(SampleArray, ros_io.TOPIC_TRAINING_SET,
                                 guard("training_set", self._on_training_set), ros_io.QOS_LATCHED)
        self.create_subscription(OccupancyGrid, ros_io.TOPIC_MAP, guard("map", self._on_map),
                                 ros_io.QOS_MAP)
        self.create_subscription(Header, ros_io.TOPIC_REJECTED,
                                 guard("waypoints_rejected", self._on_rejected), 10)
        self.create_subscription(String, TOPIC_CLAIM, guard("claim", self._on_claim),
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._setup_fleet(guard)
        # After the subscriptions: declaring their qos_overrides parameters is no change.
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.create_timer(0.05, guard("tick", self._tick), clock=self._wall)
        self.create_timer(1.0, guard("diagnostics", self._publish_diagnostics), clock=self._wall)
        self.create_timer(1.0, guard("rivals", self._check_rivals), clock=self._wall)
        self.get_logger().info(
            f"planner {self._config_summary()} ready; waiting for samples and vehicle/pose"
        )

    # Fleet ----------------------------------------------------------------------------

    def _setup_fleet(self, guard: Any) -> None:
        """Every other vehicle's samples and plans (``fleet``); this vehicle's ``fleet/plan``."""
        self._fleet_link = link = FleetLink(
            fleet_namespaces(self._param("fleet")), self.get_namespace().rstrip("/") or "/",
            self._param("fleet_coordination"), self._param("fleet_turn_timeout"),
            self._config.replanning_interval)
        self._fleet, self._rank, self._arrivals = link.fleet, link.rank, link.arrivals
        if not link.fleet:
            return
        self._out.add_fleet(self)
        plans_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for j, ns in link.others():
            ros_io.robot_subscription(
                self, SampleMsg, f"{ns}/{ros_io.TOPIC_SAMPLES}",
                guard(f"samples of {ns}", lambda m, j=j: self._on_sample_msg(m, j)),
                ros_io.QOS_SAMPLES_SUBSCRIPTION)
            self.create_subscription(Path, f"{ns}/{TOPIC_FLEET_PLAN}",
                                     guard(f"plan of {ns}", lambda m, j=j: self._on_plan(m, j)),
                                     plans_qos)
        self.get_logger().info(link.describe(self._param("fleet_coordination")))

    @property
    def _turns(self) -> FleetTurns | None:
        return self._fleet_link.turns

    def _on_plan(self, msg: Path, j: int) -> None:
        if self._turns is None:
            return
        t_k = self._mission.survey_time(ros_io.stamp_to_seconds(msg.header.stamp))
        pts = ros_io.path_to_waypoints(msg).reshape(-1, 3).copy()
        pts[:, 2] -= self._mission.start
        if not self._fleet_link.plan_heard(j, t_k, pts, time.monotonic(), self.get_logger()):
            self._gate.counts["fleet_plans_rejected"] = \
                self._gate.counts.get("fleet_plans_rejected", 0) + 1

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

    def _on_parameters_set(self, _params: list[Parameter]) -> None:
        # Applied by _tick between plans: a running plan keeps the settings it started with.
        self._params_changed = True

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _config_summary(self) -> str:
        return config_summary(self._param("planner"), self._config, self._param("open_ended"))

    def _apply_parameters(self) -> None:
        """Rebuild the gates and the schedule from the parameters (between plans)."""
        self._params_changed = False
        self._config = check_node_parameters(self._values())
        self._is_valid = self._geo.within_area(self._free_space())
        v = self._values()
        old_start = self._mission.start
        if self._mission.update(v["mission_start"], self._sim_time()):
            self.get_logger().info("mission_start is negative: the next pose starts the mission")
        self._gate = dataclasses.replace(self._gate, **sample_gate_settings(v),
                                         is_valid=self._is_valid,
                                         mission_start=self._mission.value or 0.0)
        self._poses = self._poses.rebuilt(**pose_gate_settings(v, self._config),
                                          is_valid=self._is_valid)
        self._pose_clock.tolerance = self._param("stamp_tolerance")
        self._pose_clock.window = 2.0 * self._config.replanning_interval
        self._schedule = self._schedule.rebuilt(**schedule_settings(v, self._config))
        self._ahead.horizon = 2.0 * self._config.replanning_interval
        if self._mission.value is not None and abs(self._mission.start - old_start) > 1e-9:
            self._schedule.shift(self._mission.start - old_start)
            self.get_logger().info(f"mission start moved to {self._mission.start:.3f} s")
        self.get_logger().info(f"parameters applied; now {self._config_summary()}")

    def _free_space(self) -> Any:
        """The latched map's free space (use_map), unless a ``land_mask`` names the world.

        A simulated world's own mask (``ocean``, a raster) stays what the tree plans on, so a
        graph survey repeats the headless one that uses it; a robot gives the map.
        """
        region, problem = free_space(
            self._land, self._map_msg, ros_io.occupancy_region, use_map=self._param("use_map"),
            occupied_threshold=self._param("map_occupied_threshold"),
            unknown_is_free=self._param("map_unknown_is_free"), bounds=self._param("bounds"),
            clearance=self._param("clearance"), land_first=True)
        if problem is not None:
            self._gate.counts["map_rejected"] += 1
            self.get_logger().warn(f"rejected map: {problem}; planning without it",
                                   throttle_duration_sec=10.0)
        return region

    def _on_rejected(self, msg: Header) -> None:
        """The vehicle rejected a plan of ours: plan that instant again at once (at most 2x)."""
        if self._claims.standby:
            return
        t_k = self._mission.survey_time(ros_io.stamp_to_seconds(msg.stamp))
        k = self._schedule.instant_at(t_k)
        if k is None or self._schedule.attempt >= _MAX_REPLANS:
            return
        if self._schedule.replan_now(k):
            self.get_logger().warn(f"the plan of t_{k} = {t_k:g} s was rejected "
                                   f"({msg.frame_id}); replanning it at once (attempt "
                                   f"{self._schedule.attempt})")

    def _on_map(self, msg: OccupancyGrid) -> None:
        self._map_msg = msg
        self._params_changed = True  # applied between plans
        self.get_logger().info(f"map {msg.info.width} x {msg.info.height} cells of "
                               f"{msg.info.resolution:g} map units")

    # Time -----------------------------------------------------------------------------

    def _sim_time(self) -> bool:
        return bool(self._param("use_sim_time"))

    def _now(self) -> float:
        """Current ROS time [s] (``/clock`` under ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self, survey_t: float) -> Any:
        return ros_io.seconds_to_stamp(survey_t + self._mission.start)

    # Inputs ---------------------------------------------------------------------------

    def _on_sample_batch(self, batch: SampleArray) -> None:
        for msg in batch.samples:
            self._on_sample_msg(msg)

    def _on_sample_msg(self, msg: SampleMsg, vehicle: int | None = None) -> None:
        self._received += 1
        self._on_sample(msg, self._rank if vehicle is None else vehicle)

    def _on_sample(self, msg: SampleMsg, vehicle: int, replayed: bool = False) -> None:
        """One sample of ``vehicle`` (its rank in the fleet; this vehicle's own otherwise)."""
        if not replayed and self._early.hold_if_early(self, self._gate, msg, (msg, vehicle)):
            return
        if not replayed and self._sim_time() and self._ahead.hold_if_ahead(
                ros_io.stamp_to_seconds(msg.header.stamp), self._now(),
                self._param("stamp_tolerance"), (msg, vehicle)):
            return
        key = sample_key(msg)
        if self._samples.take_recovered(key):  # the training_set brought it first: no rejection
            return
        self._admit(msg, key, vehicle)

    def _release_ahead_of_clock(self) -> None:
        for m, v in self._ahead.release(self._now(), self._param("stamp_tolerance")):
            self._on_sample(m, v, replayed=True)

    def _on_training_set(self, msg: SampleArray) -> None:
        fresh = [m for m in msg.samples if not self._samples.knows(sample_key(m))]
        for m in fresh:
            # Its vehicle is unknown: after the known ones of the same instant.
            if self._admit(m, sample_key(m), len(self._fleet)):
                self._samples.note_recovered(sample_key(m))
        if fresh:
            self.get_logger().info(
                f"{len(fresh)} samples from the mapper's training_set that samples had not "
                f"brought ({self._samples.recovered} recovered so far)",
                throttle_duration_sec=10.0)

    def _admit(self, msg: SampleMsg, key: SampleKey, vehicle: int) -> bool:
        stamp = admit_sample(self._gate, self._samples, msg, key, vehicle, self._now(),
                             self._config.max_planning_samples, len(self._fleet),
                             self.get_logger())
        if stamp is None:
            return False
        arrived = self._arrivals.arrived(vehicle, stamp)  # a fleet's complete instant
        if self._schedule.sample_arrived(self._mission.survey_time(arrived), time.monotonic()):
            self.get_logger().info("samples are arriving again; resuming replanning")
        return True

    def _check_stamps(self) -> str:
        """Report (WARN status, log) a pose source whose stamps do not follow the clock."""
        problem = self._pose_clock.problem(self._now())
        if problem and time.monotonic() - self._clock_problem_at >= 10.0:
            self._clock_problem_at = time.monotonic()
            self.get_logger().warn(problem)
            self._status(self._schedule.k, self._schedule.t_k, 0.0, None, f"WARN {problem}")
        return problem or ""

    def _on_pose(self, msg: PoseStamped) -> None:
        now = None if sim_clock_unset(self) else self._now()
        stamp = admit_pose(self._poses, self._pose_clock, msg, now, self._mission.value is None,
                           self.get_logger())
        if stamp is None:
            return
        old = self._mission.start
        if self._mission.first_pose(stamp):
            self._gate.mission_start = stamp
            self._schedule.shift(stamp - old)
            self.get_logger().info(f"mission start set to the first pose stamp, {stamp:.3f} s")

    # Replanning -----------------------------------------------------------------------

    def _tick(self) -> None:
        for msg, vehicle in self._early.release(sim_clock_unset(self)):
            self._on_sample(msg, vehicle, replayed=True)
        self._release_ahead_of_clock()
        if self._job is not None:
            if not self._job.done.is_set():
                return
            job, self._job = self._job, None
            self._finish(job)
        if self._params_changed:
            self._apply_parameters()
        wall = time.monotonic()
        silent = self._schedule.check_stale(wall)
        if silent is not None:
            self.get_logger().warn(
                f"no sample for {silent:.0f} s (field simulator or sensor down?): holding the "
                f"last plan, made at t = {self._schedule.last_plan_t:g} s")
            self._publish_hold(self._schedule.k, self._schedule.t_k)
        pose = self._poses.last
        if self._mission.value is None:
            return
        survey_time = self._mission.survey_time
        decision = self._schedule.decide(survey_time(self._now()),
                                         None if pose is None else survey_time(pose.stamp), wall)
        if decision.action == "done":
            self.get_logger().info(f"mission time t_max = {self._config.t_max:g} s reached; "
                                   "no further replanning")
            self._goals.end_mission()
        elif decision.action == "hold":
            self._publish_hold(decision.k, decision.t_k)
        elif decision.action == "plan":
            if not self._fleet_link.my_turn(decision.k, self._param("fleet_turn_timeout"),
                                            time.monotonic(), self.get_logger()):
                return
            if decision.waited_out:
                latest = self._schedule.latest_sample_t
                self.get_logger().warn(
                    f"no sample stamped >= t_{decision.k} = {decision.t_k:g} s after "
                    f"{self._param('sample_wait_timeout'):g} s; planning with the "
                    f"{len(self._samples)} samples received (latest at {latest:g} s)")
            self._start_plan(decision.k, decision.t_k)

    def _publish_hold(self, k: int, t_k: float) -> None:
        wall = self._schedule.last_sample_wall
        silent = time.monotonic() - (wall if wall is not None else time.monotonic())
        last = self._schedule.last_plan_t
        self._status(k, t_k, 0.0, None,
                     f"holding last plan (made at t = {last if last is not None else math.nan:g}"
                     f" s): no sample for {silent:.0f} s; field simulator or sensor down?")

    def _start_plan(self, k: int, t_k: float) -> None:
        values = self._values()
        planner = self._planners.get(
            values["planner"], self._config, values["bounds"], values["seed"], self._is_valid,
            values["query_window"] if values["open_ended"] else None)
        planner.attempt = self._schedule.attempt
        planner.clock = self._plan_clock
        pose = self._poses.last
        assert pose is not None  # noqa: S101 - the scheduler checked it
        self._job = start_job(planner, k, t_k, pose, self._samples.arrays(self._mission.start),
                              self._poses.travelled, self._config.max_distance,
                              survey_t_max(values, self._config),
                              values["bounds"], values["planner"], self._turns,
                              values["fleet_min_separation"])

    def _plan_clock(self) -> float:
        """The tree's wall clock: it jumps past any max_wall_time once the node shuts down."""
        return time.perf_counter() + (1e18 if self._stopping.is_set() else 0.0)

    def destroy_node(self) -> None:
        """End a running plan (its tree stops at the next iteration) before the node goes."""
        self._stopping.set()
        job = self._job
        if job is not None and not job.done.wait(10.0):
            self.get_logger().warn("the running plan did not end within 10 s of shutdown")
        super().destroy_node()

    def _finish(self, job: PlanJob) -> None:
        self._last_plan_wall = job.wall
        self._schedule.planned(job.k, time.monotonic())
        out = plan_outcome(job, self._claims.standby, self._claims.rivals)
        for level, text in out.logs:
            getattr(self.get_logger(), level)(text)
        if out.publish:
            self._publish_plan(job)
        self._status(job.k, job.t_k, job.wall, out.report, out.message, job.name)
        if out.fleet_points is not None:
            self._out.fleet_plan(out.fleet_points, job.t_k, self._mission.start,
                                 self._param("frame_id"))
        if out.done_log is not None:
            self.get_logger().info(out.done_log)

    def _publish_plan(self, job: PlanJob) -> None:
        """A plan on waypoints, goal_pose, Nav2, fleet/plan and planner/tree (ROS time)."""
        waypoints, t_k, offset = job.waypoints, job.t_k, self._mission.start
        frame = self._param("frame_id")
        path = self._out.plan(waypoints, t_k, offset, frame, (job.state.x, job.state.y))
        self._geo.publish_plan(path)
        self._out.goal.publish(path.poses[0])
        self._goals.send_plan(job.k, path)
        self._out.fleet_plan(waypoints, t_k, offset, frame)
        tree = getattr(job.planner, "last_tree", None)
        if tree is not None:
            self._out.tree_markers(tree, waypoints, frame, self._stamp(t_k),
                                   self._param("tree_z_scale"), self._rank,
                                   max(len(self._fleet), 1))
        self._schedule.published(t_k)

    def _status(self, k: int, t_k: float, wall: float, report: Any, message: str,
                planner: str | None = None) -> None:
        status = planner_status(self._stamp(t_k), self._param("frame_id"), k,
                                planner if planner is not None else self._param("planner"),
                                wall, message, self._claims.rivals, report)
        self._goals.fill(status)
        self._out.publish_status(status)

    # One planner per vehicle ----------------------------------------------------------

    def _on_claim(self, msg: String) -> None:
        try:
            self._claims.heard(msg.data)
        except ValueError:
            self.get_logger().warn(f"ignored a malformed {TOPIC_CLAIM} message {msg.data!r}",
                                   throttle_duration_sec=60.0)

    def _check_rivals(self) -> None:
        """Another publisher on ``waypoints``: report it; the younger stipp planner stands by."""
        topic = self.resolve_topic_name(ros_io.TOPIC_WAYPOINTS)
        infos = self.get_publishers_info_by_topic(topic)
        if self._claims.check(topic, (f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                      for i in infos), self.get_logger()):
            self._status(self._schedule.k, self._schedule.t_k, 0.0, None,
                         self._claims.rivals or "one planner on waypoints again")

    def _publish_diagnostics(self) -> None:
        clock_problem = self._check_stamps()
        counts, message, level = planner_summary(
            self._gate, self._samples, self._schedule, self._turns, self._health,
            time.monotonic(), PlannerState(
                planning=self._job is not None, standby=self._claims.standby,
                rivals=self._claims.rivals, received=self._received,
                held_for_clock=len(self._early) + len(self._ahead),
                waypoints_publishers=self.count_publishers(ros_io.TOPIC_WAYPOINTS),
                clock_problem=clock_problem, pose_stamps_far=self._pose_clock.far,
                last_plan_wall=self._last_plan_wall,
                stale_timeout=self._param("stale_timeout"),
                max_wall_time=self._config.max_wall_time),
            pose_counts=self._poses.counts, geo_counts=self._geo.counts,
            guard_counts=self._guard.diagnostics(), goal_counts=self._goals.diagnostics())
        name = self.get_fully_qualified_name()
        self._pub_diag.publish(diagnostic_array(f"{name}: samples", name, counts,
                                                self.get_clock().now().to_msg(), message,
                                                level=level))


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner planner``."""
    ros_io.run_or_exit(PlannerNode, "planner", args)


if __name__ == "__main__":
    main()
