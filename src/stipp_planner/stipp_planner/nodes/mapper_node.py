"""The ``mapper`` node: the spatiotemporal GP posterior of the field from ``samples``.

Booth & Carpin, Methods A-B (eq. 4-7): the field is a GP over ``(x, y, t)`` with the separable
kernel ``sigma^2 k_s k_t``; the map is its posterior given every sample so far
(:class:`~stipp_planner.gp.posterior.SpatioTemporalGP`, exact, updated incrementally).

Topics and services (relative names, ``docs/graph.md``):

* subscribes ``samples`` (stipp_msgs/Sample) and ``sample_batches`` (stipp_msgs/SampleArray:
  bursts from drivers that sample fast), best effort + volatile by default so any robot
  publisher connects; ``qos_overrides./<ns>/samples.subscription.*`` parameters change it, and
  the simulated graph asks reliable + transient local, so a late mapper gets the history;
  every sample, single or in a batch, passes the
  :class:`~stipp_planner.nodes.common.SampleGate` (finite, inside the domain and off land,
  stamp in ``[mission_start - tol, now + tol]``, noise variance > 0, ``frame_id``, no duplicate,
  and plausible: ``|value| <= max_abs_value``, ``|x|, |y| <= max_abs_coordinate``, so a
  ``DBL_MAX`` or a fill sentinel in the durable history cannot poison a restart) or is counted
  as rejected by reason on ``/diagnostics`` and never reaches the GP; a block the GP still
  refuses is split so only the refused samples are dropped (``gp_refused``);
* publishes ``posterior`` (stipp_msgs/FieldGrid, latched): mean and variance at the current
  survey time on the ``grid_nx x grid_ny`` evaluation grid, at most every ``posterior_period``;
* publishes ``map_view/*`` (OccupancyGrid mean and std, 32FC1 images, the samples as a
  PointCloud2, the mean variance): the same posterior as standard messages for RViz and
  Foxglove, at most every ``map_view_period`` (:mod:`~stipp_planner.nodes.map_view`);
* publishes ``gp/hyperparameters`` (latched) at start and after every refit, and
  ``training_set`` (stipp_msgs/SampleArray, latched): every accepted sample, at most every
  ``training_set_period`` and only while it has a subscriber (a late one gets it within a
  period);
* serves ``query_posterior`` (stipp_msgs/QueryPosterior): posterior at arbitrary space-time
  points, each flagged in ``out_of_domain`` if it lies outside the bounds, on land or before
  t = 0 (its values are the prior's); a malformed request gets an ``error`` string, never a
  crash;
* optional online refits (``refit_period`` s of ROS time, 0 = off): the hyperparameters are
  re-estimated from the training set by exact marginal likelihood, warm-started.

The subscription callbacks only queue the messages with their arrival time; every
``update_period`` the queue is admitted through the gate and the accepted samples are appended to
the GP in one block, so a burst costs one Cholesky extension instead of thousands. Each sample's
update latency (arrival to being in the GP) and the compute time per sample are published on
``/diagnostics`` (p50 / p99 over the last 10,000 samples).

Every callback runs inside a :class:`~stipp_contract.callback_guard.CallbackGuard` (an unexpected
exception is logged once per kind, counted as ``callback_errors`` and the node keeps serving);
a failed refit keeps the last good hyperparameters; a posterior grid whose arrays would exceed
``max_memory_mb`` is refused at start and re-checked before each posterior.

Long missions: ``bounded: true`` replaces the exact GP by
:class:`~stipp_planner.gp.bounded.BoundedSpatioTemporalGP` (temporal window where the time
correlation falls below ``bounded_epsilon``, merging of samples within ``bounded_merge_fraction``
of the length scales, at most ``bounded_max_observations``), and the training set, the duplicate
memory and ``training_set`` keep only the window, so memory and update cost stay bounded.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from stipp_contract import ros_io
from stipp_contract.callback_guard import CallbackGuard
from stipp_contract.resources import DEFAULT_MAX_MEMORY_MB
from stipp_msgs.msg import FieldGrid, SampleArray
from stipp_msgs.msg import GPHyperparameters as HyperMsg
from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.srv import QueryPosterior
from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.gp.bounded import BoundedSpatioTemporalGP
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP
from stipp_planner.nodes.accepted_samples import AcceptedSamples
from stipp_planner.nodes.blas_threads import limit_blas_threads
from stipp_planner.nodes.common import (
    ConfigPublisher,
    EarlySamples,
    SampleGate,
    SamplesAheadOfClock,
    diagnostic_array,
    fleet_namespaces,
    hyperparameters_msg,
    parameter_values,
    sim_clock_unset,
)
from stipp_planner.nodes.diagnostics_summary import mapper_summary
from stipp_planner.nodes.free_space import free_space
from stipp_planner.nodes.geo_frame import GeoFrame
from stipp_planner.nodes.gp_feed import GPFeed
from stipp_planner.nodes.health_levels import HealthLevels
from stipp_planner.nodes.managed import ManagedNode
from stipp_planner.nodes.map_view import MapView
from stipp_planner.nodes.mapper_parameters import (
    BOUNDED_PARAMS,
    HYPER_PARAMS,
    check_bounds,
    check_grid_memory,
    check_mapper_parameters,
    hyperparameters_from_values,
    limits_from_values,
    policy_from_values,
)
from stipp_planner.nodes.online_refit import OnlineRefit
from stipp_planner.nodes.posterior_query import answer_query, query_problem
from stipp_planner.nodes.sample_cdr import decode_sample_array
from stipp_planner.nodes.sample_inbox import SampleInbox
from stipp_planner.nodes.world_land import land_mask

__all__ = ["MapperNode", "check_bounds", "hyperparameters_from_values", "main"]

#: Most messages one ``samples`` callback takes (0.2 s of a 1 kHz sensor).
_MAX_DRAIN = 200
#: Most received samples admitted through the gate per update (the rest wait for the next);
#: an eighth of it after decoding that used its budget [s], so no update holds the executor
#: near 1 s (issue 25, item 3).
_MAX_ADMIT, _DECODE_BUDGET = 4_000, 0.25
# Sim time: samples at most this far ahead of a lagging /clock are held, not rejected [s]
# (a lockstep burst is one replanning interval, 10 s by default).
_CLOCK_LAG_HORIZON = 60.0
class MapperNode(ManagedNode):
    """Spatiotemporal GP mapper (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("mapper", **kwargs)  # a managed node: autostart runs _allocate

    def _allocate(self) -> None:
        """Configure: parameters, publishers, subscriptions, timers, state (nodes.managed)."""
        self._declare_parameters()
        self._geo = GeoFrame(self)  # pose_source, datum, area (docs/gps.md)
        values = self._values()
        self._hyper = hyperparameters_from_values(values)
        self._bounds = check_bounds(values["bounds"])
        check_grid_memory(values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._note_parameter_change)
        self._build_state(values)
        self._wire(values)

    def _declare_parameters(self) -> None:
        """The parameter table: every parameter, typed, with its description and range."""
        d = ros_io.declare
        d(self, "frame_id", "map", "map frame samples must be expressed in")
        d(self, "bounds", [0.0, 500.0, 0.0, 500.0],
          "survey domain [xmin, xmax, ymin, ymax] [map units]; also the posterior grid's extent")
        d(self, "land_mask", "", "land cells samples may not lie on: '' (none) | 'ocean' | "
          "'netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]' (a user's raster)",
          read_only=True)
        d(self, "use_map", True,
          "reject samples on blocked cells of the latched nav_msgs/OccupancyGrid on 'map'")
        d(self, "map_occupied_threshold", 65,
          "map cells with a value above this are blocked [0..100]", 0, 100)
        d(self, "map_unknown_is_free", False,
          "treat unknown map cells (-1) and points off the map as free (default: blocked)")
        d(self, "mission_start", -1.0,
          "ROS time of survey time 0 [s]; negative: 0 under use_sim_time, else the stamp of "
          "the first admissible sample (a wall-clock robot)",
          -1.0, 1e12)
        d(self, "stamp_tolerance", 1.0,
          "slack on the admissible stamp window [mission_start, now] [s]", 0.0, 1e9)
        d(self, "spatial_lengthscale", 30.0, "GP spatial length scale l_s [map units]",
          1e-9, 1e12)
        d(self, "temporal_lengthscale", 20.0, "GP temporal length scale l_t [s]", 1e-9, 1e12)
        d(self, "outputscale", 1.0, "GP prior variance sigma^2 [field units^2]", 1e-12, 1e12)
        d(self, "noise_variance", 0.01,
          "GP noise variance sigma_n^2 [field units^2] (used for samples without their own when "
          "use_sample_noise is false)", 1e-12, 1e12)
        d(self, "spatial_kernel", "matern", "spatial kernel: matern | rbf")
        d(self, "spatial_nu", 1.5, "Matern smoothness of the spatial kernel: 0.5 | 1.5 | 2.5",
          0.5, 2.5)
        d(self, "temporal_kernel", "rbf", "temporal kernel: rbf | matern | none")
        d(self, "temporal_nu", 1.5, "Matern smoothness of the temporal kernel: 0.5 | 1.5 | 2.5",
          0.5, 2.5)
        d(self, "prior_mean", 0.0, "constant prior mean of the field [field units]", -1e12, 1e12)
        d(self, "use_sample_noise", True,
          "use each sample's noise_variance (true) or the noise_variance parameter (false)")
        d(self, "grid_nx", 25, "posterior grid cells along x (paper: 25)", 1, 10_000)
        d(self, "grid_ny", 25, "posterior grid cells along y (paper: 25)", 1, 10_000)
        d(self, "posterior_period", 1.0, "least wall time between two posterior messages [s]",
          0.01, 1e6)
        d(self, "training_set_period", 1.0,
          "least wall time between two training_set messages [s]", 0.01, 1e6)
        d(self, "update_period", 0.01, "wall time between two GP block updates [s]", 0.001, 10.0)
        d(self, "refit_period", 0.0,
          "ROS time between online hyperparameter refits [s]; 0 disables them", 0.0, 1e9)
        d(self, "refit_iterations", 30, "optimiser iterations per refit", 1, 100_000)
        d(self, "refit_min_samples", 5, "samples needed before the first refit", 2, 100_000_000)
        d(self, "max_query_points", 100_000, "largest query_posterior request [points]",
          1, 100_000_000)
        d(self, "fleet", "", "one map for a fleet: the vehicles' namespaces, e.g. '/robot_0 "
          "/robot_1'; their <ns>/samples are subscribed instead of samples; '': one vehicle",
          read_only=True)
        d(self, "bounded", False,
          "bounded-cost GP for long missions (temporal window, cell merging, cap) instead of "
          "the exact posterior")
        d(self, "bounded_epsilon", 1e-3,
          "bounded: drop samples whose time correlation with now is below this", 1e-12, 0.5)
        d(self, "bounded_merge_fraction", 0.1,
          "bounded: merge samples within this fraction of (l_s, l_t); 0 = no merging", 0.0, 1.0)
        d(self, "bounded_max_observations", 1500,
          "bounded: most observations kept in the GP", 10, 1_000_000)
        d(self, "max_abs_value", 1e6,
          "samples with |value| above this are rejected as implausible (DBL_MAX, fill "
          "sentinels such as -3.4e38 or 9.97e36) [field units]", 1e-12, 1e30)
        d(self, "max_abs_coordinate", 1e9,
          "samples with |x| or |y| above this are rejected as implausible [map units]",
          1e-9, 1e15)
        d(self, "max_memory_mb", DEFAULT_MAX_MEMORY_MB,
          "refuse a posterior grid whose arrays would need more than this [MiB]", 1.0, 1e9)
        d(self, "blas_threads", 1, "BLAS threads per library (0: its own choice)", 0, 256,
          read_only=True)

    def _build_state(self, values: dict[str, Any]) -> None:
        """The gate, the GP and the queues, from the parameter values."""
        self._guard = CallbackGuard(self.get_logger())
        limit_blas_threads(values["blas_threads"])
        self._posterior_skipped = 0
        self._health = HealthLevels()
        # Admitted samples on their way into the GP, in pieces that fit (nodes.gp_feed).
        self._feed = GPFeed(values["max_memory_mb"], values["grid_nx"] * values["grid_ny"])

        self._land = self._geo.within_area(land_mask(values["land_mask"]))
        self._map_msg: Any = None
        self._gate = SampleGate(bounds=self._bounds, frame_id=values["frame_id"],
                                mission_start=max(values["mission_start"], 0.0),
                                stamp_tolerance=values["stamp_tolerance"],
                                is_valid=self._land,
                                limits=limits_from_values(values))
        # On simulated time survey time 0 is ROS time 0, also for a mapper started late.
        self._mission_start_fixed = values["mission_start"] >= 0 or values["use_sim_time"]
        self._gp = self._new_gp(self._hyper)
        self._gp_key = self._model_key()
        self._inbox = SampleInbox()  # received (and batches undecoded), not yet admitted
        self._params_changed = False
        self._next_reject_log = 0.0
        self._early = EarlySamples()
        self._ahead = SamplesAheadOfClock(_CLOCK_LAG_HORIZON)
        self._on_sim_time = bool(values["use_sim_time"])
        self._accepted = AcceptedSamples()
        self._data_version = 0
        self._posterior_version = (-1, math.nan)
        self._training_version = -1
        self._refit = OnlineRefit()  # when refits are due, and their failures

    def _wire(self, values: dict[str, Any]) -> None:
        """Publishers, subscriptions, the service and timers (every callback in the guard)."""
        self._pub_posterior = self.create_publisher(FieldGrid, ros_io.TOPIC_POSTERIOR,
                                                    ros_io.QOS_LATCHED)
        self._pub_hyper = self.create_publisher(HyperMsg, ros_io.TOPIC_HYPERPARAMETERS,
                                                ros_io.QOS_LATCHED)
        self._pub_training = self.create_publisher(SampleArray, ros_io.TOPIC_TRAINING_SET,
                                                   ros_io.QOS_LATCHED)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._view = MapView(self, self._guard.wrap)  # map_view/*: before survey/config
        ConfigPublisher(self).publish()
        guard = self._guard.wrap  # every callback inside the exception boundary
        # One map for a fleet: every vehicle's samples (docs/graph.md, multi-robot surveys).
        topics = [f"{ns}/{ros_io.TOPIC_SAMPLES}" for ns in fleet_namespaces(values["fleet"])]
        self._samples_subs = []
        for topic in topics or [ros_io.TOPIC_SAMPLES]:
            holder: list[Any] = []
            holder.append(ros_io.robot_subscription(
                self, SampleMsg, topic,
                guard(f"samples ({topic})", lambda m, h=holder: self._receive(m, h[0])),
                ros_io.QOS_SAMPLES_SUBSCRIPTION))
            self._samples_subs.append(holder[0])
        if topics:
            self.get_logger().info(f"one map for a fleet of {len(topics)}: {', '.join(topics)}")
        # Raw: the batch is decoded by sample_cdr, ~10x cheaper than rclpy's message objects.
        ros_io.robot_subscription(self, SampleArray, ros_io.TOPIC_SAMPLE_BATCHES,
                                  guard("sample_batches", self._receive_batch),
                                  ros_io.QOS_SAMPLES_SUBSCRIPTION, raw=True)
        self.create_subscription(OccupancyGrid, ros_io.TOPIC_MAP, guard("map", self._on_map),
                                 ros_io.QOS_MAP)
        self.create_service(QueryPosterior, ros_io.SERVICE_QUERY_POSTERIOR,
                            self._guard.service("query_posterior", self._on_query))
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(values["update_period"], guard("update", self._update), clock=wall)
        self.create_timer(values["posterior_period"], guard("posterior", self._publish_posterior),
                          clock=wall)
        self.create_timer(values["training_set_period"],
                          guard("training_set", self._publish_training_set), clock=wall)
        self.create_timer(1.0, guard("diagnostics", self._publish_diagnostics), clock=wall)
        self.create_timer(0.5, guard("refit", self._maybe_refit), clock=wall)
        self._publish_hyperparameters()
        refits = f"every {values['refit_period']:g} s" if values["refit_period"] else "off"
        self.get_logger().info(
            f"mapper ready: domain {self._bounds}, grid {values['grid_nx']}x{values['grid_ny']}, "
            f"l_s {self._hyper.spatial_lengthscale:g}, l_t {self._hyper.temporal_lengthscale:g}, "
            f"refits {refits}"
        )

    # Parameters -----------------------------------------------------------------------

    def _values(self, changes: list[Parameter] | None = None) -> dict[str, Any]:
        return parameter_values(self, changes)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = self._values(params)
        try:
            check_mapper_parameters(values)
        except (InvalidInputError, ConfigError) as exc:
            self.get_logger().warn(f"rejected parameter update: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _note_parameter_change(self, _params: list[Parameter]) -> None:
        self._params_changed = True

    def _model_key(self) -> tuple[Any, ...]:
        v = self._values()
        return (tuple(v[k] for k in HYPER_PARAMS), v["prior_mean"], v["use_sample_noise"],
                tuple(v[k] for k in BOUNDED_PARAMS))

    def _new_gp(self, hyper: GPHyperparameters) -> Any:
        v = self._values()
        if v["bounded"]:
            return BoundedSpatioTemporalGP(hyper, policy_from_values(v), mean=v["prior_mean"])
        return SpatioTemporalGP(hyper, mean=v["prior_mean"])

    def _apply_parameter_changes(self) -> None:
        """Rebuild the GP (from the whole training set) if its parameters changed."""
        if not self._params_changed:  # reading every parameter per update costs, at 100 Hz
            return
        self._params_changed = False
        key = self._model_key()
        v = self._values()
        self._bounds = check_bounds(v["bounds"])
        self._gate.bounds = self._bounds
        self._gate.frame_id = v["frame_id"]
        self._gate.stamp_tolerance = v["stamp_tolerance"]
        self._gate.limits = limits_from_values(v)
        self._gate.is_valid = self._free_space(v)
        if self._mission_start_fixed:
            self._gate.mission_start = max(v["mission_start"], 0.0)
        if key == self._gp_key:
            return
        self._hyper = hyperparameters_from_values(v)
        self._rebuild(self._hyper)
        self._gp_key = key
        self._publish_hyperparameters()
        self.get_logger().info(f"GP parameters changed; rebuilt the posterior from "
                               f"{len(self._accepted)} samples")

    def _free_space(self, v: dict[str, Any]) -> Any:
        """The land mask when one is set, else the latched map (use_map): ``free_space``."""
        key = (id(self._map_msg), v["use_map"], v["map_occupied_threshold"],
               v["map_unknown_is_free"])
        if key != getattr(self, "_free_key", None):
            self._free_key, self._free = key, self._make_free_space(v)
        return self._free

    def _make_free_space(self, v: dict[str, Any]) -> Any:
        region, problem = free_space(
            self._land, self._map_msg, ros_io.occupancy_region, use_map=v["use_map"],
            occupied_threshold=v["map_occupied_threshold"],
            unknown_is_free=v["map_unknown_is_free"], bounds=self._bounds, land_first=True)
        if problem is not None:
            self._gate.counts["map_rejected"] += 1
            self.get_logger().warn(f"rejected map: {problem}; mapping without it",
                                   throttle_duration_sec=10.0)
        return region

    def _on_map(self, msg: Any) -> None:
        self._map_msg = msg
        self._gate.is_valid = self._free_space(self._values())
        self.get_logger().info(f"map {msg.info.width} x {msg.info.height} cells of "
                               f"{msg.info.resolution:g} map units")

    def _rebuild(self, hyper: GPHyperparameters) -> None:
        gp = self._new_gp(hyper)
        if len(self._accepted):
            X, y, noise = self._accepted.arrays(self._gate.mission_start)  # noqa: N806
            use_noise = self.get_parameter("use_sample_noise").value
            gp.add_observations(X, y, noise if use_noise else None)
        self._gp = gp
        self._data_version += 1

    # Samples --------------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _receive(self, msg: SampleMsg, sub: Any) -> None:
        """Subscription callback: queue only (admission and the GP run in :meth:`_update`).

        rclpy's executor rebuilds its wait set for every message it hands over (~0.2 ms here,
        more than the rest of a sample's work at 1 kHz), so the callback also takes the
        messages that are already waiting, the way the executor takes them (at most
        ``_MAX_DRAIN``, so the timers still run under any load).
        """
        arrived, msgs = time.monotonic(), [msg]
        try:
            with sub.handle:
                while len(msgs) < _MAX_DRAIN:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    msgs.append(got[0])
        finally:
            self._inbox.put(msgs, arrived)

    def _receive_batch(self, raw: bytes) -> None:
        """Subscription callback of ``sample_batches`` (serialized): queue, decode later."""
        self._inbox.put_batch(raw, time.monotonic())

    def _unpack_batches(self) -> None:
        """Decode the queued batches into the inbox; a malformed one is counted and logged."""
        for exc in self._inbox.unpack(lambda raw: decode_sample_array(
                raw, fallback=lambda b: deserialize_message(b, SampleArray)), _DECODE_BUDGET):
            self.get_logger().warn(f"rejected a sample_batches message: {exc}",
                                   throttle_duration_sec=5.0)

    def _on_sample(self, msg: SampleMsg, replayed: bool = False,
                   arrived: float | None = None, now: float | None = None) -> None:
        """Admit one sample through the gate (``now``: ROS time, read once per update)."""
        now = self._now() if now is None else now
        stamp = ros_io.stamp_to_seconds(msg.header.stamp)
        if not replayed and self._early.hold_if_early(self, self._gate, msg):
            return
        if self._on_sim_time and self._ahead.hold_if_ahead(stamp, now,
                                                          self._gate.stamp_tolerance, msg):
            return  # released by _update once the clock reaches it
        if not self._mission_start_fixed and self._gate.counts["accepted"] == 0:
            # Only a stamp near this node's clock may start the mission (planning.stamp_watch).
            self._gate.awaiting_start = True
            probe = self._gate.check(msg.x, msg.y, stamp, msg.value, msg.noise_variance,
                                     msg.header.frame_id, now, msg.header.stamp.nanosec)
            if probe is None or probe[0] == "stamp_before_mission":
                self._gate.mission_start, self._gate.awaiting_start = stamp, False
                self.get_logger().info(f"mission start set to the first sample, {stamp:.3f} s")
        verdict = self._gate.admit(msg.x, msg.y, stamp, msg.value, msg.noise_variance,
                                   msg.header.frame_id, now, msg.header.stamp.nanosec)
        if verdict is not None:
            # Throttled here, not by rclpy: its logger inspects the caller (os.path.realpath)
            # on every call, which a burst of bad samples would pay per sample.
            if time.monotonic() >= self._next_reject_log:
                self._next_reject_log = time.monotonic() + 5.0
                self.get_logger().warn(f"rejected sample ({verdict[0]}): {verdict[1]}")
            return
        self._feed.pending.append((msg, time.monotonic() if arrived is None else arrived))

    def _update(self) -> None:
        """Admit the received samples and append the accepted ones to the GP in one block."""
        self._apply_parameter_changes()
        self._unpack_batches()
        # At most _MAX_ADMIT per update: a huge batch is admitted across callbacks.
        slow = self._inbox.unpack_seconds >= _DECODE_BUDGET
        inbox = self._inbox.take(_MAX_ADMIT // 8 if slow else _MAX_ADMIT)
        self._on_sim_time = bool(self.get_parameter("use_sim_time").value)
        if self._ahead:
            now = self._now()
            for msg in self._ahead.release(now, self._gate.stamp_tolerance):
                self._on_sample(msg, replayed=True, now=now)
        if inbox:
            # The clock is read once per update, not per sample; with it running no sample is
            # held (hold_if_early would say no to each), so the per-sample check is skipped.
            running, now = not sim_clock_unset(self), self._now()
            for msg, arrived in inbox:
                self._on_sample(msg, replayed=running, arrived=arrived, now=now)
        for msg in self._early.release(sim_clock_unset(self)):
            self._on_sample(msg, replayed=True)
        if self._early.overdue() > 0:
            self.get_logger().warn(
                f"use_sim_time is true but /clock has not run for "
                f"{self._early.overdue() + self._early.max_wait:.0f} s: holding "
                f"{len(self._early)} samples until it does", throttle_duration_sec=10.0)
        if not self._feed.pending:
            return
        v = self._values()
        if self._feed.feed(self._gp, self._gate, self._accepted, v["use_sample_noise"],
                           v["max_memory_mb"], v["grid_nx"] * v["grid_ny"], self.get_logger()):
            self._data_version += 1

    # Outputs --------------------------------------------------------------------------

    def _survey_now(self) -> float:
        return max(self._now() - self._gate.mission_start, 0.0)

    def _publish_posterior(self) -> None:
        self._update()
        t = self._survey_now()
        version = (self._data_version, t)
        if version == self._posterior_version:
            return
        v = self._values()
        try:
            check_grid_memory(v, self._gp.n_observations)
        except ConfigError as exc:
            self._posterior_skipped += 1
            self._posterior_version = version
            self.get_logger().error(f"posterior not published: {exc}", throttle_duration_sec=30.0)
            return
        grid = QueryGrid.regular(self._bounds, (t, t), nx=v["grid_nx"], ny=v["grid_ny"], nt=1)
        mean, var = self._gp.predict_grid(grid)
        msg = ros_io.field_grid_msg(mean[0], var[0], self._bounds, t, v["frame_id"],
                                    stamp=t + self._gate.mission_start)
        self._pub_posterior.publish(msg)
        self._posterior_version = version
        if self._view.enabled:
            X, y, _ = self._accepted.arrays(self._gate.mission_start)  # noqa: N806
            self._view.offer(mean[0], var[0], self._bounds, v["frame_id"],
                             t + self._gate.mission_start, X, y)

    def _publish_training_set(self) -> None:
        self._update()
        if self._training_version == self._data_version:
            return
        # Building the messages of a window of 1 kHz samples costs ~0.3 s; a late subscriber
        # still gets the newest set within one period (the version stays unpublished).
        if self._pub_training.get_subscription_count() == 0:
            return
        msg = SampleArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.get_parameter("frame_id").value
        msg.samples = self._accepted.messages()
        self._pub_training.publish(msg)
        self._training_version = self._data_version

    def _publish_hyperparameters(self) -> None:
        self._pub_hyper.publish(hyperparameters_msg(self._hyper, self.get_clock().now().to_msg()))

    def _publish_diagnostics(self) -> None:
        counts, message, level = mapper_summary(
            self._gate, self._gp, self._feed, self._inbox, self._guard, self._health,
            geo_counts=self._geo.counts, held_for_clock=len(self._early) + len(self._ahead),
            refit_failures=self._refit.failures, posterior_skipped=self._posterior_skipped,
            map_view_skipped=self._view.skipped, wall=time.monotonic(), now=self._now(),
            values=self._values())
        name = self.get_fully_qualified_name()
        self._pub_diag.publish(diagnostic_array(f"{name}: samples", name, counts,
                                                self.get_clock().now().to_msg(), message,
                                                level=level))

    # Service --------------------------------------------------------------------------

    def _on_query(self, request: QueryPosterior.Request,
                  response: QueryPosterior.Response) -> QueryPosterior.Response:
        response.mean, response.variance, response.out_of_domain = [], [], []
        x, y, t = (np.asarray(a, dtype=float) for a in (request.x, request.y, request.t))
        limit = self.get_parameter("max_query_points").value
        response.error = query_problem(x, y, t, limit, self._gate.limits.max_abs_coordinate)
        if not response.error:
            self._update()
            response.mean, response.variance, response.out_of_domain, response.error = \
                answer_query(self._gp, x, y, t, self._bounds, self._gate.is_valid,
                             self.get_logger())
        if response.error:
            self.get_logger().warn(f"rejected query_posterior: {response.error}",
                                   throttle_duration_sec=5.0)
        return response

    # Refits ---------------------------------------------------------------------------

    def _maybe_refit(self) -> None:
        v = self._values()
        if not self._refit.due(v["refit_period"], self._gp.n_observations,
                               v["refit_min_samples"], self._survey_now()):
            return
        fit = self._refit.fitter(self.get_logger())
        if fit is None:
            return
        self._update()
        X, y = np.array(self._gp.X), np.array(self._gp.y)  # noqa: N806
        tic = time.perf_counter()
        hyper = self._refit.run(fit, X, y, self._hyper, v["refit_iterations"], self._rebuild,
                                self.get_logger())
        if hyper is None:
            return
        self._hyper = hyper
        self._publish_hyperparameters()
        self.get_logger().info(
            f"refit on {y.size} samples in {time.perf_counter() - tic:.2f} s: "
            f"l_s {hyper.spatial_lengthscale:.3g}, l_t {hyper.temporal_lengthscale:.3g}, "
            f"sigma^2 {hyper.outputscale:.3g}, sigma_n^2 {hyper.noise_variance:.3g}"
        )


def main(args: list[str] | None = None) -> None:
    """``ros2 run stipp_planner mapper``."""
    ros_io.run_or_exit(MapperNode, "mapper", args)


if __name__ == "__main__":
    main()
