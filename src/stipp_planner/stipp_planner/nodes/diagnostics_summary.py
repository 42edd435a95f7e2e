"""What the planner and the mapper put on ``/diagnostics``: counters, level and message.

Every node publishes one ``diagnostic_msgs/DiagnosticStatus`` a second
(:func:`~stipp_planner.nodes.common.diagnostic_array`): its counters (every rejection by
reason, queue lengths, latencies; ``docs/reliability.md``), a level from
:class:`~stipp_planner.nodes.health_levels.HealthLevels` and a message naming the worst
problems. :func:`mapper_summary` and :func:`planner_summary` assemble them from the nodes'
gates and stores; the nodes only publish the result.

No rclpy: the nodes hand in their gates and stores and what they read from the graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from stipp_contract.callback_guard import CallbackGuard
from stipp_planner.gp.bounded import BoundedSpatioTemporalGP
from stipp_planner.nodes.common import SampleGate
from stipp_planner.nodes.gp_feed import GPFeed
from stipp_planner.nodes.health_levels import HealthLevels, Vitals
from stipp_planner.nodes.planning_samples import PlanningSamples
from stipp_planner.nodes.sample_inbox import SampleInbox
from stipp_planner.planning.fleet_turns import FleetTurns
from stipp_planner.planning.replan_scheduler import ReplanScheduler

__all__ = ["PlannerState", "Summary", "mapper_memory_mb", "mapper_summary", "planner_summary"]

#: ``(counters, message, level)`` of one diagnostics status.
Summary = tuple[dict[str, Any], str, int]


def mapper_memory_mb(n: int, grid_cells: int) -> float:
    """The mapper's model memory: Cholesky factor and the grid's cross-covariances [MiB].

    Args:
        n: Observations in the GP.
        grid_cells: ``grid_nx * grid_ny``.
    """
    return (8.0 * n * n + 24.0 * n * grid_cells) / 2**20


def _percentiles(counts: dict[str, Any], key: str, values: Any) -> None:
    """``<key>_p50`` and ``<key>_p99`` of ``values`` [s] in milliseconds (nan if none)."""
    p50, p99 = (np.percentile(values, [50, 99]) * 1e3 if values else (math.nan,) * 2)
    counts[f"{key}_p50"], counts[f"{key}_p99"] = f"{p50:.3f}", f"{p99:.3f}"


def mapper_summary(gate: SampleGate, gp: Any, feed: GPFeed, inbox: SampleInbox,
                   guard: CallbackGuard, health: HealthLevels, *, geo_counts: dict[str, int],
                   held_for_clock: int, refit_failures: int, posterior_skipped: int,
                   map_view_skipped: int, wall: float, now: float,
                   values: dict[str, Any]) -> Summary:
    """The mapper's diagnostics (see the module docstring).

    Args:
        gate: Its sample gate (counts by outcome).
        gp: Its GP (exact or bounded).
        feed: Its GP feed (pending, pieces, latencies).
        inbox: Its inbox (received, batches).
        guard: Its callback guard (errors, longest callback).
        health: Its health levels (decides the level).
        geo_counts: Its geo frame's counters.
        held_for_clock: Samples held for a lagging or unset ``/clock``.
        refit_failures: Failed hyperparameter refits.
        posterior_skipped: Posteriors not published for the memory bound.
        map_view_skipped: ``map_view`` grids skipped (larger than ``map_view_max_cells``).
        wall: Wall time (monotonic) [s].
        now: ROS time [s].
        values: Its parameter values (``max_memory_mb``, ``grid_nx``, ``grid_ny``).

    Returns:
        ``(counters, message, level)``.
    """
    counts: dict[str, Any] = dict(gate.counts)
    counts.update(geo_counts)
    bounded = isinstance(gp, BoundedSpatioTemporalGP)
    counts["samples_in_gp"] = gp.stats["absorbed"] if bounded else gp.n_observations
    counts["gp_observations"] = gp.n_observations
    counts["refit_failures"] = refit_failures
    # Readings whose noise the exact GP's conditioning guard raised (gp.conditioning).
    counts["gp_conditioning_raised"] = getattr(gp, "conditioning_raised", 0)
    # How far the map is behind the stream (time in DDS queues and the inbox included).
    counts["newest_sample_age_s"] = f"{now - feed.newest_stamp:.3f}"
    counts["rejected_batches"] = inbox.bad_batches
    # accepted = samples_in_gp + pending after every callback (a test checks it); the
    # received but not yet admitted wait in the inbox (and undecoded batches).
    counts["pending"] = len(feed.pending)
    counts["inbox"] = len(inbox)
    counts["gp_pieces"] = feed.pieces
    counts["callback_longest_ms"] = f"{1e3 * guard.longest:.1f}"
    counts["batches_queued"] = inbox.batches_queued
    counts["held_for_clock"] = held_for_clock
    # received = accepted + every rejection reason + held_for_clock + inbox (a test checks it)
    counts["received"] = inbox.received
    counts["posterior_skipped_memory"] = posterior_skipped
    counts["map_view_skipped"] = map_view_skipped
    counts.update(guard.diagnostics())
    _percentiles(counts, "update_latency_ms", feed.latency)
    _percentiles(counts, "update_compute_ms_per_sample", feed.compute)
    if bounded:
        for key, value in gp.summary().items():
            counts[f"bounded_{key}"] = f"{value:.6g}" if isinstance(value, float) else value
    level, reasons = health.decide(wall, Vitals(
        received=gate.counts["accepted"] + gate.rejected,
        rejected=gate.rejected, max_memory_mb=values["max_memory_mb"],
        memory_mb=mapper_memory_mb(gp.n_observations, values["grid_nx"] * values["grid_ny"])))
    message = "; ".join(reasons) or \
        f"{gate.counts['accepted']} accepted, {gate.rejected} rejected"
    return counts, message, level


@dataclass(frozen=True)
class PlannerState:
    """What the planner node is doing, for one diagnostics message.

    Attributes:
        planning: Whether a plan is running.
        standby: Whether it stands by for an older planner of the same vehicle.
        rivals: The rival verdict ('' if this is the only planner on ``waypoints``).
        received: Samples received (all paths).
        held_for_clock: Samples held for a lagging or unset ``/clock``.
        waypoints_publishers: Publishers on ``waypoints`` (this planner included).
        clock_problem: Why the pose stamps do not follow the clock ('' if they do).
        pose_stamps_far: Pose stamps far from the clock so far.
        last_plan_wall: Wall time of the last planning call [s] (None: none yet).
        stale_timeout: The ``stale_timeout`` parameter [s].
        max_wall_time: The ``max_wall_time`` parameter [s].
    """

    planning: bool
    standby: bool
    rivals: str
    received: int
    held_for_clock: int
    waypoints_publishers: int
    clock_problem: str
    pose_stamps_far: int
    last_plan_wall: float | None
    stale_timeout: float
    max_wall_time: float


def planner_summary(gate: SampleGate, samples: PlanningSamples, schedule: ReplanScheduler,
                    turns: FleetTurns | None, health: HealthLevels, wall: float,
                    state: PlannerState, *, pose_counts: dict[str, int],
                    geo_counts: dict[str, int], guard_counts: dict[str, int],
                    goal_counts: dict[str, Any]) -> Summary:
    """The planner's diagnostics (see the module docstring).

    Args:
        gate: Its sample gate (counts by outcome).
        samples: Its planning samples.
        schedule: Its replanning schedule (holding, silence, done).
        turns: Its fleet turns (None: a single vehicle or independent coordination).
        health: Its health levels (decides the level).
        wall: Wall time (monotonic) [s].
        state: What the node is doing.
        pose_counts: Its pose gate's counters.
        geo_counts: Its geo frame's counters.
        guard_counts: Its callback guard's counters.
        goal_counts: Its nav2 goal sender's counters.

    Returns:
        ``(counters, message, level)``; the message is the rival verdict, else the pose clock
        problem, else the health reasons, else the sample counts.
    """
    counts: dict[str, Any] = dict(gate.counts)
    counts.update(pose_counts)
    counts.update(geo_counts)
    counts["samples_in_training_set"] = len(samples)
    counts["samples_trimmed"] = samples.trimmed
    counts["samples_recovered_from_training_set"] = samples.recovered
    counts["holding_last_plan"] = str(schedule.holding).lower()
    counts["planning"] = str(state.planning).lower()
    counts["waypoints_publishers"] = state.waypoints_publishers
    counts["standby"] = str(state.standby).lower()
    counts["received"] = state.received
    counts["held_for_clock"] = state.held_for_clock
    if turns is not None:
        counts["fleet_turns_skipped"] = turns.skipped_total
        counts["fleet_silent"] = len(turns.silent)
    counts.update(guard_counts)
    counts.update(goal_counts)
    holding, rivals = schedule.holding, state.rivals
    message = ("holding the last plan: no samples" if holding else
               f"{gate.counts['accepted']} accepted, {gate.rejected} rejected")
    counts["pose_stamps_far_from_clock"] = state.pose_stamps_far
    level, reasons = health.decide(wall, Vitals(
        received=gate.counts["accepted"] + gate.rejected,
        rejected=gate.rejected, silence=schedule.silence(wall),
        stale_timeout=state.stale_timeout, mission_over=schedule.done,
        plan_wall=state.last_plan_wall, max_wall_time=state.max_wall_time))
    if reasons:
        message = "; ".join(reasons)
    if state.clock_problem:
        message = state.clock_problem
    if rivals:
        message = rivals
    return counts, message, max(level, 1 if holding or rivals or state.clock_problem else 0)
