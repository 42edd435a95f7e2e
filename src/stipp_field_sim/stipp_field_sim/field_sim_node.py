"""The ``field_sim`` node: the simulated world of a survey, with its clock.

Booth & Carpin, Sec. "Experimental setting" (advection-diffusion of two fluid parcels in a
500 x 500 domain; a vehicle moving at most 100 map units per 5 time units, sampling every 5,
replanning every 10, for 100 time units) and Sec. "Ocean particulate mapping scenario" (weekly
ocean rasters, a Wave Glider). The world is the core's :class:`~stipp_field_sim.field.ScalarField`
(:func:`~stipp_field_sim.advection_diffusion.simulate` or
:func:`~stipp_field_sim.ocean.default_ocean_field`), sampled by a
:class:`~stipp_field_sim.sensor.PointSensor` (noise from ``np.random.default_rng(seed)``) on a
:class:`~stipp_field_sim.vehicle.Vehicle` that follows the planner's ``waypoints``.

Publishes ``/clock`` (it owns simulated time: run the other nodes with ``use_sim_time``),
``samples``, ``vehicle/pose``, ``map`` (nav_msgs/OccupancyGrid, latched: the domain at the
field's cell size, 100 on land), ``ground_truth`` (a FieldGrid snapshot at each of the ``grid_nt``
evaluation times of ``[0, t_max]``, when sim time reaches it), ``survey/config`` (latched:
scenario, seed, this node's parameters as YAML) and rejection counters on ``/diagnostics``.
Subscribes ``waypoints`` (nav_msgs/Path): an empty path, NaN, a pose outside the domain, a leg
across land, times going backwards, a wrong frame or a stale stamp is rejected with a logged
reason and the previous plan is kept.

Before ``t = 0`` advances it waits (at most ``planner_wait_timeout`` s) for a ``waypoints``
publisher, in both clock modes. Clock modes (``docs/graph.md``, lockstep protocol):

* ``lockstep``: at every replanning instant ``t_k`` it waits (at most ``lockstep_timeout`` s of
  wall time) for a Path stamped ``t_k``, then
  advances sim time in ``clock_step`` steps to ``t_{k+1}`` as fast as it can: surveys through the
  graph are deterministic and repeat the headless runner
  (:func:`stipp_planner.simulation.simulated_survey.run_survey`) sample for sample.
* ``realtime``: sim time runs at ``realtime_factor`` x wall time; plans apply when they arrive.

At ``t_max`` (or when the distance budget is spent) it publishes a final pose, logs
"survey complete" and, if ``exit_when_done``, exits with code 0.

A fleet (``robots`` N > 1, multi-robot extension; ``docs/graph.md``, "Multi-robot surveys"):
N vehicles in the namespaces ``robot_0 .. robot_{N-1}`` under the node's own, each with its own
``samples``, ``vehicle/pose``, ``waypoints`` and ``waypoints/rejected`` (``/clock``,
``ground_truth``, ``map`` and ``survey/config`` stay shared), started on a circle around the
domain centre (:func:`~stipp_field_sim.fleet_starts.circle_starts`, the headless fleet's rule).
One sensor for the fleet: the noise is drawn in vehicle order over each replanning interval, as
the headless fleet survey draws it. In lockstep each instant waits for every vehicle's plan; a
vehicle whose plan timed out keeps its last plan and is not waited for again until a plan of it
arrives.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from types import SimpleNamespace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_contract.errors import ConfigError, InvalidInputError, StippError
from stipp_contract.fleet_names import robot_names
from stipp_contract.resources import DEFAULT_MAX_MEMORY_MB, check_memory, grid_message_bytes
from stipp_contract.sample import Sample
from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig
from stipp_field_sim.field import ScalarField
from stipp_field_sim.nav2_vehicle_server import topic_handler, vehicle_action_servers
from stipp_field_sim.resources import advection_diffusion_bytes
from stipp_field_sim.sensor import PointSensor
from stipp_field_sim.vehicle import Budget, Vehicle
from stipp_field_sim.worlds import (
    SCENARIOS,
    WorldSpec,
    make_world,
    place_fleet_starts,
    place_start,
)
from stipp_msgs.msg import FieldGrid, SurveyConfig
from stipp_msgs.msg import Sample as SampleMsg

__all__ = ["FieldSimNode", "PATH_REJECT_REASONS", "main"]

_EPS = 1e-9
# The final /clock is repeated this many times, this far apart [s], before exit_when_done exits.
_FINAL_CLOCK_REPEATS, _FINAL_CLOCK_SPACING = 10, 0.1
CLOCK_MODES = ("lockstep", "realtime")
#: Every reason a Path can be rejected for.
PATH_REJECT_REASONS = ("empty", "wrong_frame_id", "non_finite", "time_reversed", "stale",
                       "out_of_domain_or_land", "second_source")


class _Robot:
    """One simulated vehicle and its topics (``ns`` relative to the node's namespace)."""

    def __init__(self, node: Node, index: int, ns: str, plans_qos: QoSProfile,
                 callback: Any) -> None:
        self.index, self.ns = index, ns
        self.vehicle: Vehicle | None = None
        self.plan_stamp = -math.inf
        self.sources = 0
        self.silent = False
        self.pub_samples = node.create_publisher(SampleMsg, self.topic(ros_io.TOPIC_SAMPLES),
                                                 ros_io.QOS_SAMPLES)
        self.pub_pose = node.create_publisher(PoseStamped, self.topic(ros_io.TOPIC_POSE),
                                              ros_io.QOS_POSE)
        # Tells the planner a plan was rejected, so it replans at once (no lockstep timeout).
        self.pub_rejected = node.create_publisher(Header, self.topic(ros_io.TOPIC_REJECTED), 10)
        node.create_subscription(Path, self.topic(ros_io.TOPIC_WAYPOINTS),
                                 lambda msg: callback(self, msg), plans_qos)

    def topic(self, name: str) -> str:
        """``name`` in this vehicle's namespace (relative)."""
        return f"{self.ns}/{name}" if self.ns else name

    @property
    def label(self) -> str:
        """For logs: ``robot_i: `` (nothing for a single vehicle)."""
        return f"{self.ns}: " if self.ns else ""


def check_parameters(values: dict[str, Any]) -> None:
    """Cross-parameter rules of the field_sim node.

    Raises:
        ConfigError: On the first violated rule, naming the parameters.
    """
    if values["scenario"] not in SCENARIOS:
        raise ConfigError(f"scenario must be one of {list(SCENARIOS)}, got {values['scenario']!r}")
    if values["clock_mode"] not in CLOCK_MODES:
        raise ConfigError(
            f"clock_mode must be one of {list(CLOCK_MODES)}, got {values['clock_mode']!r}"
        )
    ratio = values["replanning_interval"] / values["sampling_interval"]
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(
            f"replanning_interval ({values['replanning_interval']:g}) must be a positive multiple "
            f"of sampling_interval ({values['sampling_interval']:g})"
        )
    if values["clock_step"] > values["sampling_interval"] + 1e-12:
        raise ConfigError(f"clock_step ({values['clock_step']:g}) must not exceed "
                          f"sampling_interval ({values['sampling_interval']:g})")
    if not values["noise_variance"] > 0:
        raise ConfigError(f"noise_variance must be > 0, got {values['noise_variance']!r}")
    check_world_memory(values)


def check_world_memory(values: dict[str, Any]) -> None:
    """Refuse sizes whose arrays would exceed ``max_memory_mb``, before allocating any.

    Raises:
        ResourceLimitError: With the estimate and the limit (:mod:`stipp_field_sim.resources`).
    """
    limit = values.get("max_memory_mb", DEFAULT_MAX_MEMORY_MB)
    if values["scenario"] == "advection_diffusion":
        sim = SimpleNamespace(resolution=values["ad_resolution"],
                              output_resolution=values["ad_output_resolution"],
                              t_end=values["t_max"], dt=values["ad_dt"])
        check_memory(advection_diffusion_bytes(sim), limit,
                     f"the advection-diffusion world (ad_resolution {values['ad_resolution']}, "
                     f"t_max {values['t_max']:g} / ad_dt {values['ad_dt']:g} frames of "
                     f"{values['ad_output_resolution']}^2 cells)",
                     "ad_resolution, ad_output_resolution or t_max (or raise ad_dt)")
    check_memory(grid_message_bytes(values["grid_nx"], values["grid_ny"], layers=1), limit,
                 f"a {values['grid_nx']} x {values['grid_ny']} ground-truth grid",
                 "grid_nx or grid_ny")


class FieldSimNode(Node):
    """Simulated world and clock of a survey (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("field_sim", **kwargs)
        d = ros_io.declare
        d(self, "scenario", "advection_diffusion",
          "world: advection_diffusion | ocean | netcdf (your own raster: see netcdf, variable)",
          read_only=True)
        d(self, "netcdf", "", "scenario netcdf: the CF NetCDF raster file", read_only=True)
        d(self, "variable", "", "scenario netcdf: the data variable", read_only=True)
        d(self, "bbox", [math.nan] * 4,
          "scenario netcdf: crop [lon0, lon1, lat0, lat1] [deg]; four NaNs: the whole raster",
          read_only=True)
        d(self, "start_date", "", "scenario netcdf: survey time 0 (ISO date); '': first raster",
          read_only=True)
        d(self, "end_date", "", "scenario netcdf: last time kept (ISO date); '': last raster",
          read_only=True)
        d(self, "time_spacing_days", 0.0,
          "scenario netcdf: override the rasters' spacing [days]; 0: as decoded", 0.0, 1e9,
          read_only=True)
        d(self, "resample_days", 0.0, "scenario netcdf: resample in time [days]; 0: native",
          0.0, 1e9, read_only=True)
        d(self, "static_days", 0.0,
          "scenario netcdf: hold a single raster constant this long [days]; 0: an error",
          0.0, 1e12, read_only=True)
        d(self, "fill_value", math.nan, "scenario netcdf: one more fill sentinel of the "
          "variable, missing data; NaN: none (-999, -9999, -32768, 9.96921e36 are anyway)",
          read_only=True)
        d(self, "seed", 0, "seed of the sensor noise, np.random.default_rng(seed)", 0, 2**62,
          read_only=True)
        d(self, "field_seed", 0, "seed of the advection-diffusion perturbation", 0, 2**31,
          read_only=True)
        d(self, "planner", "", "name of the planner of this survey (recorded in survey/config)")
        d(self, "noise_variance", 0.01, "sensor noise variance [field units^2], > 0",
          1e-12, 1e12, read_only=True)
        d(self, "clock_mode", "lockstep", "lockstep | realtime", read_only=True)
        d(self, "vehicle_input", "waypoints", "what the vehicles follow: waypoints (the topic) | "
          "navigate_through_poses | follow_waypoints (served as Nav2 actions)", read_only=True)
        d(self, "realtime_factor", 1.0, "sim seconds per wall second in realtime mode",
          1e-3, 1e4)
        d(self, "lockstep_timeout", 30.0,
          "wall time to wait for the plan of t_k before keeping the last one [s]", 0.0, 1e6)
        d(self, "planner_wait_timeout", 120.0,
          "wall time to wait for a waypoints publisher before starting the survey [s]",
          0.0, 1e6)
        d(self, "clock_step", 0.5, "sim-time step of /clock, pose and motion [s]", 1e-3, 1e6,
          read_only=True)
        d(self, "exit_when_done", False, "exit with code 0 when the survey is complete")
        d(self, "t_max", 100.0, "survey end [s of sim time] (paper: 100)", 1e-6, 1e12,
          read_only=True)
        d(self, "sampling_interval", 5.0, "time between samples [s] (paper: 5)", 1e-6, 1e9,
          read_only=True)
        d(self, "sample_interval", 0.0, "continuous sensing: time between sensor readings on "
          "the legs [s]; 0: sampling_interval (one reading per waypoint)", 0.0, 1e9,
          read_only=True)
        d(self, "replanning_interval", 10.0, "time between replanning instants t_k [s] "
          "(paper: 10)", 1e-6, 1e9, read_only=True)
        d(self, "max_speed", 20.0, "vehicle speed limit [map units / s] (paper: 20)",
          1e-9, 1e12, read_only=True)
        d(self, "max_distance", math.inf, "distance budget [map units]; .inf for none",
          0.0, math.inf, read_only=True)
        d(self, "start_x", math.nan, "start x [map units]; NaN: the domain centre, or the "
          "water nearest it", read_only=True)
        d(self, "start_y", math.nan, "start y [map units]; NaN: the domain centre, or the "
          "water nearest it", read_only=True)
        d(self, "frame_id", "map", "map frame of samples, pose and ground truth", read_only=True)
        d(self, "sensor_id", "field_sim", "sensor_id of the published samples", read_only=True)
        d(self, "grid_nx", 25, "ground-truth grid cells along x (paper: 25)", 1, 10_000,
          read_only=True)
        d(self, "grid_ny", 25, "ground-truth grid cells along y (paper: 25)", 1, 10_000,
          read_only=True)
        d(self, "grid_nt", 50, "ground-truth snapshots over [0, t_max] (paper: 50)", 1, 100_000,
          read_only=True)
        ad = AdvectionDiffusionConfig()  # the core's (paper) defaults
        d(self, "ad_domain_size", ad.domain_size, "advection-diffusion domain side [map units]",
          1e-6, 1e9, read_only=True)
        d(self, "ad_resolution", ad.resolution, "advection-diffusion cells per side", 8, 100_000,
          read_only=True)
        d(self, "ad_output_resolution", ad.output_resolution,
          "stored cells per side (divides ad_resolution)", 1, 100_000, read_only=True)
        d(self, "ad_substeps", ad.substeps, "solver steps per stored frame", 1, 100_000,
          read_only=True)
        d(self, "ad_dt", ad.dt, "time between stored frames [s] (divides t_max)", 1e-6, 1e6,
          read_only=True)
        d(self, "use_cache", True, "cache simulated fields on disk", read_only=True)
        d(self, "max_memory_mb", DEFAULT_MAX_MEMORY_MB,
          "refuse a world (simulation grid, frames, truth grid) that would need more [MiB]",
          1.0, 1e9, read_only=True)
        d(self, "robots", 1, "vehicles: 1 on this node's topics; N > 1 in namespaces robot_0 .. "
          "robot_{N-1}, started on a circle around the domain centre (start_x/start_y then "
          "unused)", 1, 64, read_only=True)
        d(self, "clearance", 0.0, "distance plan legs must keep from land [map units] (the "
          "planner's clearance; one segment check, stipp_contract.segments)", 0.0, 1e12,
          read_only=True)
        check_parameters(self._values())
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._pub_clock = self.create_publisher(ClockMsg, "/clock", 10)
        self._pub_truth = self.create_publisher(FieldGrid, ros_io.TOPIC_GROUND_TRUTH,
                                                ros_io.QOS_HISTORY)
        self._pub_config = self.create_publisher(SurveyConfig, ros_io.TOPIC_SURVEY_CONFIG,
                                                 ros_io.QOS_LATCHED)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._pub_map = self.create_publisher(OccupancyGrid, ros_io.TOPIC_MAP, ros_io.QOS_MAP)
        # Deeper than the planner's latched depth 1: every plan is checked, in order, and the
        # newest valid one wins (a burst of plans must not hide a rejection from the counters).
        plans_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # Every callback but the one-shot world build (which exits 2 on failure) inside the
        # exception boundary: counted as callback_errors on /diagnostics, the node keeps going.
        self._guard = CallbackGuard(self.get_logger())
        on_path = topic_handler(self._p("vehicle_input"),
                                self._guard.wrap("waypoints", self._on_path))
        robots = self._p("robots")  # one vehicle: this node's own topics
        self._robots = [_Robot(self, i, ns, plans_qos, on_path)
                        for i, ns in enumerate([""] if robots <= 1 else robot_names(robots))]

        self._action_servers = vehicle_action_servers(self, self._p("vehicle_input"),
                                                      self._robots, self._on_path, lambda: self._t)
        self._counts = {f"path_rejected_{r}": 0 for r in PATH_REJECT_REASONS}
        self._counts.update(paths_accepted=0, lockstep_timeouts=0, samples_published=0)
        self._field: ScalarField | None = None
        self._sensor: PointSensor | None = None
        self._t = 0.0
        self._k = 0
        self._state = "loading"
        self._wait_since: float | None = None
        self._last_clock_wall = 0.0
        self._last_tick_wall: float | None = None
        self._truth_times = np.zeros(0)
        self._truth_next = 0
        self._t_next = 0.0
        self._planner_seen = False
        self._first_wait: float | None = None
        self.exit_code = 0
        self._loader = self.create_timer(0.01, self._load, clock=self._wall)
        self.create_timer(0.02, self._guard.wrap("tick", self._tick), clock=self._wall)
        self.create_timer(1.0, self._guard.wrap("diagnostics", self._publish_diagnostics),
                          clock=self._wall)

    # Parameters -----------------------------------------------------------------------

    def _values(self, changes: list[Parameter] | None = None) -> dict[str, Any]:
        values = {n: p.value for n, p in self.get_parameters_by_prefix("").items()}
        for p in changes or []:
            values[p.name] = p.value
        return values

    def _p(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            check_parameters(self._values(params))
        except ConfigError as exc:
            self.get_logger().warn(f"rejected parameter update: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # Start ----------------------------------------------------------------------------

    def _load(self) -> None:
        """Build the world (once, after spinning started, so the node is visible meanwhile)."""
        self._loader.cancel()
        v = self._values()
        tic = time.perf_counter()
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                field = make_world(WorldSpec.from_parameters(v))
            for w in caught:  # e.g. an implausible time axis of the user's raster
                self.get_logger().warn(f"{w.category.__name__}: {w.message}")
            half_step = 0.5 * v["max_speed"] * v["sampling_interval"]
            starts = [place_start(field, (v["start_x"], v["start_y"]),
                                  default_clearance=half_step)[0]] if len(self._robots) == 1 else (
                place_fleet_starts(field, len(self._robots), default_clearance=half_step))
            for (x, y) in starts:
                if not bool(field.is_valid(x, y)):
                    raise InvalidInputError(f"the fleet start ({x:g}, {y:g}) is on land or "
                                            f"outside the domain {field.bounds}")
            rng = np.random.default_rng(v["seed"])
            self._sensor = PointSensor(field, v["noise_variance"], rng)
            for robot, (x0, y0) in zip(self._robots, starts, strict=True):
                robot.vehicle = Vehicle(
                    x0, y0, 0.0, v["max_speed"], v["sample_interval"] or v["sampling_interval"],
                    Budget(max_distance=v["max_distance"], t_max=v["t_max"]), field=field,
                    clearance=v["clearance"],
                )
        except StippError as exc:
            self.get_logger().fatal(f"cannot build the {v['scenario']} world: {exc}")
            self._state = "failed"
            self.exit_code = 2
            self.context.try_shutdown()
            return
        self._field = field
        self._truth_times = np.linspace(0.0, v["t_max"], v["grid_nt"]) if v["grid_nt"] > 1 \
            else np.zeros(1)
        self.get_logger().info(
            f"{field.name}: domain {field.bounds}, t in {field.t_range}, built in "
            f"{time.perf_counter() - tic:.1f} s; "
            + "; ".join(f"{r.label}vehicle starts at ({x:g}, {y:g})"
                        for r, (x, y) in zip(self._robots, starts, strict=True))
            + f"; clock {v['clock_mode']}"
        )
        self._publish_config(v)
        # Land and domain as the nav2 map_server would serve them (latched), for planner/mapper.
        self._pub_map.publish(ros_io.occupancy_grid_msg(field.is_valid, field.bounds,
                                                        field.cell_size, v["frame_id"]))
        # The sample at t = 0, taken exactly as the headless executor takes it (vehicle order).
        first = []
        for robot in self._robots:
            assert robot.vehicle is not None  # noqa: S101 - built above
            first.append(list(robot.vehicle.samples) or [robot.vehicle.measure_here(self._sensor)])
        self._publish_instant(first)
        self._enter_instant()

    def _publish_config(self, v: dict[str, Any]) -> None:
        msg = SurveyConfig()
        msg.header.stamp = ros_io.seconds_to_stamp(0.0)
        msg.header.frame_id = v["frame_id"]
        msg.scenario = v["scenario"]
        msg.planner = v["planner"]
        msg.seed = int(v["seed"])
        assert self._field is not None  # noqa: S101 - set by _load
        msg.parameters_yaml = ros_io.parameters_yaml(
            self.get_name(), {**v, "domain_bounds": [float(b) for b in self._field.bounds]})
        self._pub_config.publish(msg)

    # Outputs --------------------------------------------------------------------------

    def _publish_clock(self, t: float) -> None:
        self._pub_clock.publish(ClockMsg(clock=ros_io.seconds_to_stamp(t)))
        self._last_clock_wall = time.monotonic()

    def _publish_instant(self, samples: list[list[Sample]],
                         positions: list[tuple[float, float]] | None = None) -> None:
        """Clock, samples (one list per vehicle), truth and poses at sim time ``self._t``.

        ``positions``: where each vehicle was at ``self._t`` (default: where it is now).
        """
        assert self._field is not None  # noqa: S101
        frame, sensor_id = self._p("frame_id"), self._p("sensor_id")
        self._publish_clock(self._t)
        for robot, new in zip(self._robots, samples, strict=True):
            sid = f"{sensor_id}/{robot.ns}" if robot.ns else sensor_id
            for s in new:
                robot.pub_samples.publish(ros_io.sample_to_msg(s, frame, sid))
                self._counts["samples_published"] += 1
        nx, ny = self._p("grid_nx"), self._p("grid_ny")
        while (self._truth_next < self._truth_times.size
               and self._truth_times[self._truth_next] <= self._t + _EPS):
            te = float(self._truth_times[self._truth_next])
            snap = self._field.snapshot(min(te, self._field.t_range[1]), nx, ny)
            self._pub_truth.publish(ros_io.field_grid_msg(snap, None, self._field.bounds, te,
                                                          frame))
            self._truth_next += 1
        self._publish_poses(positions)

    def _publish_poses(self, positions: list[tuple[float, float]] | None = None) -> None:
        for n, robot in enumerate(self._robots):
            v = robot.vehicle
            if v is None:
                continue
            x, y = (v.x, v.y) if positions is None else positions[n]
            robot.pub_pose.publish(ros_io.pose_msg(x, y, self._t, self._p("frame_id")))

    # Waypoints ------------------------------------------------------------------------

    def _reject(self, robot: _Robot, reason: str, detail: str,
                stamp: float | None = None) -> None:
        self._counts[f"path_rejected_{reason}"] += 1
        if stamp is not None and math.isfinite(stamp) and reason != "second_source":
            robot.pub_rejected.publish(Header(stamp=ros_io.seconds_to_stamp(max(stamp, 0.0)),
                                              frame_id=reason))
        self.get_logger().warn(f"{robot.label}rejected waypoints ({reason}): {detail}; keeping "
                               "the previous plan", throttle_duration_sec=2.0)

    def _on_path(self, robot: _Robot, msg: Path) -> None:
        vehicle = robot.vehicle
        if vehicle is None:
            return
        if robot.silent:  # any plan, even a late one, says its planner is back: wait for it
            robot.silent = False
            self.get_logger().info(f"{robot.label}plans arrive again; waiting for them again")
        reject = self._reject
        stamp = ros_io.stamp_to_seconds(msg.header.stamp)
        wp = ros_io.path_to_waypoints(msg)
        frame = self._p("frame_id")
        frames = {msg.header.frame_id, *(p.header.frame_id for p in msg.poses)}
        if wp.shape[0] == 0:
            return reject(robot, "empty", "the path has no poses")
        if frames != {frame}:
            return reject(robot, "wrong_frame_id", f"frames {sorted(frames)}, expected {frame!r}")
        if not (np.all(np.isfinite(wp)) and math.isfinite(stamp)):
            return reject(robot, "non_finite", "NaN or inf in the path")
        if np.any(np.diff(wp[:, 2]) < 0):
            return reject(robot, "time_reversed", f"pose times {wp[:, 2].tolist()} go backwards")
        if abs(stamp - robot.plan_stamp) < 1e-9 and robot.sources > 1:
            # One planner per vehicle: with two on waypoints, the plan of an instant already
            # followed stays; the other source's plan of the same instant is not followed.
            return reject(robot, "second_source", f"a plan stamped {stamp:g} s is already "
                                f"followed; {robot.sources} publishers on waypoints")
        if stamp < robot.plan_stamp - _EPS:
            return reject(robot, "stale", f"stamp {stamp:g} s is older than the current plan's "
                                f"({robot.plan_stamp:g} s)")
        if self._p("clock_mode") == "lockstep" and stamp < self._t - 1e-6:
            # A late answer to an instant that already timed out.
            return reject(robot, "stale", f"stamp {stamp:g} s, but sim time is {self._t:g} s")
        ahead = wp[wp[:, 2] >= vehicle.t - _EPS]
        if ahead.shape[0] == 0:
            return reject(robot, "stale", f"every pose is before sim time {vehicle.t:g} s")
        try:
            vehicle.set_waypoints(ahead)
        except InvalidInputError as exc:
            return reject(robot, "out_of_domain_or_land", str(exc), stamp)
        robot.plan_stamp = stamp
        self._counts["paths_accepted"] += 1

    # Survey loop ----------------------------------------------------------------------

    def _enter_instant(self) -> None:
        self._state = "waiting"
        self._wait_since = None

    def _vehicles(self) -> list[Vehicle]:
        vehicles = [r.vehicle for r in self._robots]
        assert all(v is not None for v in vehicles)  # noqa: S101 - built by _load
        return vehicles  # type: ignore[return-value]

    @staticmethod
    def _vehicle_done(v: Vehicle) -> bool:
        return v.budget_exhausted or v.remaining_distance <= _EPS

    def _instant_over(self) -> bool:
        """Whether the survey ends at the current instant (as the headless executor decides)."""
        t_max = self._p("t_max")
        vehicles = self._vehicles()
        return (self._t >= t_max - _EPS * max(1.0, t_max)
                or all(self._vehicle_done(v) for v in vehicles)
                or (len(vehicles) == 1 and vehicles[0].t >= t_max - _EPS * max(1.0, t_max)))

    def _tick(self) -> None:
        if self._state in ("loading", "failed"):
            return
        for server in self._action_servers:
            server.step()
        if self._state == "done":
            if time.monotonic() - self._last_clock_wall > 0.5:
                self._publish_clock(self._t)
            return
        if self._state == "waiting":
            if self._instant_over():
                return self._finish()
            if self._waiting_for_planner():
                return
            if self._p("clock_mode") == "realtime" or self._have_plan_or_timeout():
                t_next = min((self._k + 1) * self._p("replanning_interval"), self._p("t_max"))
                self._state, self._t_next = "advancing", t_next
                self._last_tick_wall = time.monotonic()
            else:
                self._publish_clock_throttled()
            return
        self._advance()

    def _waiting_for_planner(self) -> bool:
        """Before t = 0 advances (either mode): wait for ``waypoints`` publishers, bounded.

        A fleet waits for one on every vehicle's ``waypoints``.
        """
        if self._planner_seen:
            return False
        now = time.monotonic()
        if self._first_wait is None:
            self._first_wait = now
            self.get_logger().info("waiting for a planner (a waypoints publisher)"
                                   + (f" on each of {len(self._robots)} vehicles"
                                      if len(self._robots) > 1 else ""))
        missing = [r for r in self._robots
                   if self.count_publishers(r.topic(ros_io.TOPIC_WAYPOINTS)) == 0]
        if not missing:
            self._planner_seen = True
            self._check_sources()
        elif now - self._first_wait >= self._p("planner_wait_timeout"):
            self._planner_seen = True
            self.get_logger().warn(
                f"no waypoints publisher for {', '.join(r.ns or 'the vehicle' for r in missing)} "
                f"after {self._p('planner_wait_timeout'):g} s; starting the survey anyway (a "
                "vehicle holds its position until a plan arrives)")
        else:
            self._publish_clock_throttled()
        return not self._planner_seen

    def _publish_clock_throttled(self) -> None:
        if time.monotonic() - self._last_clock_wall > 0.2:
            self._publish_clock(self._t)  # late joiners learn the time
            # ... and where the vehicles are: a pose subscription may be volatile (robot QoS).
            self._publish_poses()

    def _have_plan_or_timeout(self) -> bool:
        fleet = len(self._robots) > 1
        waiting = [r for r in self._robots if abs(r.plan_stamp - self._t) >= 1e-6
                   and not (fleet and r.silent)]
        if not waiting:
            return True
        now = time.monotonic()
        if self._wait_since is None:
            self._wait_since = now
        if now - self._wait_since < self._p("lockstep_timeout"):
            return False
        for robot in waiting:
            self._counts["lockstep_timeouts"] += 1
            robot.silent = fleet
            self.get_logger().warn(
                f"{robot.label}no plan stamped t_{self._k} = {self._t:g} s after "
                f"{self._p('lockstep_timeout'):g} s; keeping the last plan (stamped "
                f"{robot.plan_stamp:g} s)" + ("; not waiting for this vehicle again until a "
                                             "plan of it arrives" if fleet else ""))
        return True

    def _step_times(self, target: float) -> list[float]:
        """Sim times of the clock steps to ``target``; they land on the sampling instants."""
        step = self._p("clock_step")
        si = self._p("sample_interval") or self._p("sampling_interval")
        live = [v for v in self._vehicles() if not v.budget_exhausted] or self._vehicles()
        # Every vehicle starts at t = 0 with the same interval: instants k * si (Vehicle's rule).
        k_next = round(min(v.next_sample_time for v in live) / si)
        times, t = [], self._t
        while t < target - _EPS:
            t_new = min(t + step, target, k_next * si)
            if self._t_next - t_new < 1e-9 * max(1.0, self._t_next):
                t_new = self._t_next
            if t_new >= k_next * si - _EPS:
                k_next += 1
            times.append(t_new)
            t = t_new
        return times

    def _advance(self) -> None:
        """Lockstep: run to t_{k+1} now; realtime: by the wall time elapsed x factor.

        Each vehicle runs over the steps in turn (vehicle 0 first), so the sensor noise is drawn
        in the headless fleet's order; then each step is published: clock, every vehicle's
        samples, truth, poses.
        """
        assert self._sensor is not None  # noqa: S101
        if self._p("clock_mode") == "lockstep":
            target = self._t_next
        else:
            now = time.monotonic()
            elapsed = now - (self._last_tick_wall or now)
            self._last_tick_wall = now
            target = min(self._t + elapsed * self._p("realtime_factor"), self._t_next)
        times = self._step_times(target)
        vehicles = self._vehicles()
        taken: list[list[list[Sample]]] = []  # [vehicle][step] -> samples
        where: list[list[tuple[float, float]]] = []  # [vehicle][step] -> position
        ends: list[int] = []  # steps each vehicle ran before its budget stopped it
        for v in vehicles:
            per_step: list[list[Sample]] = []
            at: list[tuple[float, float]] = []
            end = len(times)
            for n, t_new in enumerate(times):
                per_step.append([] if v.budget_exhausted else v.run_until(t_new, self._sensor))
                at.append((v.x, v.y))
                if v.budget_exhausted and end == len(times):
                    end = n + 1
            taken.append(per_step)
            where.append(at)
            ends.append(end)
        # Once every vehicle is stopped the clock stops too (where the last one stopped).
        last = max(ends) if all(e < len(times) for e in ends) else len(times)
        for n in range(last):
            self._t = times[n]
            self._publish_instant([per_step[n] for per_step in taken],
                                  [at[n] for at in where])
        stopped = all(v.budget_exhausted for v in vehicles)
        if self._t >= self._t_next - _EPS or stopped:
            self._k += 1
            self._enter_instant()

    def _finish(self) -> None:
        vehicles = self._vehicles()
        self._state = "done"
        self._publish_instant([[] for _ in vehicles])
        lengths = ", ".join(f"{v.path_length:.1f}" for v in vehicles)
        self.get_logger().info(
            f"survey complete at t = {self._t:g} s: {self._counts['samples_published']} samples, "
            f"path length{'s' if len(vehicles) > 1 else ''} {lengths}"
        )
        self._publish_diagnostics()
        pubs = [p for r in self._robots for p in (r.pub_samples, r.pub_pose)]
        # The final /clock too: a node on sim time holds a sample stamped ahead of its clock
        # until the clock reaches it, and no clock follows once this node has exited.
        for pub in (*pubs, self._pub_clock, self._pub_truth, self._pub_config, self._pub_diag):
            pub.wait_for_all_acked(Duration(seconds=5.0))
        # rclpy's clock subscription is best effort (depth 1), so no ack covers it and a busy
        # subscriber can lose the last /clock of a burst: repeat it for a while before exiting.
        for _ in range(_FINAL_CLOCK_REPEATS):
            time.sleep(_FINAL_CLOCK_SPACING)
            self._publish_clock(self._t)
        if self._p("exit_when_done"):
            self.context.try_shutdown()

    def _check_sources(self) -> None:
        """Report a second publisher on a ``waypoints`` (one planner per vehicle)."""
        for robot in self._robots:
            topic = self.resolve_topic_name(robot.topic(ros_io.TOPIC_WAYPOINTS))
            infos = self.get_publishers_info_by_topic(topic)
            n = len(infos)
            if n > 1 and n != robot.sources:
                names = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
                self.get_logger().error(
                    f"{n} publishers on {topic} ({', '.join(names)}): one planner per vehicle; "
                    "following the first plan of each instant and ignoring the others")
            elif n <= 1 < robot.sources:
                self.get_logger().info(f"{topic} has one publisher again")
            robot.sources = n
        self._counts["waypoints_publishers"] = max(r.sources for r in self._robots)
        if len(self._robots) > 1:
            self._counts["silent_vehicles"] = sum(r.silent for r in self._robots)

    def _publish_diagnostics(self) -> None:
        self._check_sources()
        crowded = [r for r in self._robots if r.sources > 1]
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=(
            f"{self.get_fully_qualified_name()}: waypoints"),
            hardware_id=self.get_fully_qualified_name(),
            message=f"{self._state} at t = {self._t:g} s" + "".join(
                f"; {r.sources} publishers on {r.topic('waypoints')}" for r in crowded))
        if crowded:
            status.level = DiagnosticStatus.WARN
        counts = {**self._counts, **self._guard.diagnostics()}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(counts.items())]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = ros_io.seconds_to_stamp(self._t)
        self._pub_diag.publish(msg)


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_field_sim field_sim``; exits 2 if it cannot start or build its world."""
    nodes: list[FieldSimNode] = []

    def make() -> FieldSimNode:
        nodes.append(FieldSimNode())
        return nodes[-1]

    ros_io.run_or_exit(make, "field_sim", args)
    if nodes and nodes[0].exit_code:
        sys.exit(nodes[0].exit_code)


if __name__ == "__main__":
    main()
