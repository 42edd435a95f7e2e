"""One planning call of the planner node, run off the executor, and how it is reported.

Booth & Carpin, Algorithm 1: at each replanning instant ``t_k`` the tree is grown from the
vehicle's position on the samples so far. A call takes up to ``max_wall_time``; the node runs
it on a worker thread (:func:`run_job`) so its executor keeps serving parameters and
diagnostics, and picks up the outcome on its timer. The status message and the log line of a
published plan are composed here (:func:`plan_message`, :func:`plan_log_line`), and every
``planner/status`` message (:func:`planner_status`); what becomes of a finished job (a
failure, no feasible plan, a standby, a plan to publish) is :func:`plan_outcome`.

Pure (no rclpy).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import traceback
from typing import Any

import numpy as np

from stipp_msgs.msg import PlannerStatus
from stipp_planner.errors import StippError
from stipp_planner.planning.fleet_rules import plan_one
from stipp_planner.planning.receding_horizon import SurveyState, check_waypoints
from stipp_planner.planning.separation import SeparationRule

__all__ = ["PLAN_FAILURES", "PlanJob", "PlanOutcome", "fill_report", "plan_log_line",
           "plan_message", "plan_outcome", "planner_status", "run_job"]

#: What a failed plan may raise; the last plan is kept (ours, numpy / scipy / torch numerics,
#: the compiled gain kernel's RuntimeError / ValueError, GPyTorch's NotPSDError).
PLAN_FAILURES: tuple[type[BaseException], ...] = (StippError, ArithmeticError, ValueError,
                                                  RuntimeError)
#: The refitted hyperparameters (IIG-ST-adaptive) a status message names.
_REFIT_NAMES = ("spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance")


@dataclasses.dataclass
class PlanJob:
    """One planning call running on the worker thread, and its outcome."""

    k: int
    t_k: float
    planner: Any
    state: SurveyState
    tic: float
    name: str
    done: threading.Event = dataclasses.field(default_factory=threading.Event)
    waypoints: np.ndarray | None = None
    error: BaseException | None = None
    wall: float = 0.0
    pending: np.ndarray | None = None
    separation: SeparationRule | None = None


def run_job(job: PlanJob) -> None:
    """Plan on the worker thread: the executor keeps serving parameters and diagnostics."""
    try:
        wp = plan_one(job.planner, job.state, job.pending, job.separation)
        job.waypoints = check_waypoints(wp, job.state, job.planner.config.max_speed,
                                        name=job.planner.name)
    except Exception as exc:  # noqa: BLE001 - reported by the node on its own thread
        job.error = exc
    job.wall = time.perf_counter() - job.tic
    job.done.set()


def plan_message(job: PlanJob, waypoints: np.ndarray, report: Any) -> str:
    """The ``planner/status`` message of a published plan (``waypoints``: n x 3, n >= 1)."""
    n = job.state.samples_y.shape[0]
    message = f"{waypoints.shape[0]} waypoints to t = {waypoints[-1, 2]:g} s from {n} samples"
    if job.pending is not None:
        message += f", {job.pending.shape[0]} pending points of the fleet"
    fitted = getattr(report, "hyperparameters", None)
    if fitted:  # IIG-ST-adaptive: the refitted planning kernel
        message += "; refit " + ", ".join(
            f"{k} {v:.4g}" for k, v in fitted.items() if k in _REFIT_NAMES)
    return message


def plan_log_line(job: PlanJob, waypoints: np.ndarray, report: Any) -> str:
    """The log line of a published plan."""
    return (f"t_{job.k} = {job.t_k:g} s: {waypoints.shape[0]} waypoints, "
            f"tree {getattr(report, 'tree_size', None)} nodes "
            f"({getattr(report, 'stop_reason', None)}), {job.wall:.2f} s wall"
            + ("" if job.pending is None else
               f", {job.pending.shape[0]} pending points of the fleet"))


def fill_report(status: Any, report: Any) -> None:
    """Copy a planner's report (tree size, gain, predicted variance, stop) into a status.

    Args:
        status: A ``stipp_msgs/PlannerStatus``; left as it is when ``report`` is ``None``.
        report: The planner's ``last_report``, or ``None`` (a hold, a failure, a standby).
    """
    if report is None:
        return
    status.tree_size = int(report.tree_size or 0)
    status.information_gain = float(report.gain or 0.0)
    status.predicted_mean_variance = float(
        report.predicted_variance if report.predicted_variance is not None else math.nan)
    status.stop_reason = str(report.stop_reason or "")


def planner_status(stamp: Any, frame_id: str, k: int, planner: str, wall: float, message: str,
                   rivals: str, report: Any) -> Any:
    """A ``stipp_msgs/PlannerStatus`` of replanning ``k``.

    Args:
        stamp: ``builtin_interfaces/Time`` of ``t_k`` (ROS time).
        frame_id: The map frame.
        k: Replanning index.
        planner: The planner's name.
        wall: Wall time of the planning call [s] (0: none).
        message: What happened; a rival verdict is appended as a WARNING, but to a standby.
        rivals: The rival verdict ('' if this is the only planner on ``waypoints``).
        report: The planner's ``last_report``, or ``None``.

    Returns:
        The message (the node adds the Nav2 goal fields and publishes it).
    """
    status = PlannerStatus()
    status.header.stamp = stamp
    status.header.frame_id = frame_id
    status.replanning_index = k
    status.planner = planner
    status.planning_wall_time = float(wall)
    if rivals and not message.startswith("standby"):
        message += f"; WARNING {rivals}"
    status.message = message
    fill_report(status, report)
    return status


@dataclasses.dataclass(frozen=True)
class PlanOutcome:
    """What the node does with a finished job, in this order.

    Attributes:
        logs: ``(level, text)`` lines logged first (``error`` or ``warn``).
        publish: Whether the plan goes out (waypoints, goal, Nav2, ``fleet/plan``, tree).
        message: The ``planner/status`` message, published next.
        report: The report the status carries (None for a failure).
        fleet_points: What ``fleet/plan`` carries after the status when the plan does not go
            out (``n x 3``, possibly empty: the turn passes on), or None (nothing).
        done_log: The info line of a published plan, logged last (None otherwise).
    """

    logs: tuple[tuple[str, str], ...]
    publish: bool
    message: str
    report: Any
    fleet_points: np.ndarray | None = None
    done_log: str | None = None


def plan_outcome(job: PlanJob, standby: bool, rivals: str) -> PlanOutcome:
    """A failed plan, no feasible plan, a plan held back in standby, or a plan to publish.

    Args:
        job: The finished job (``done`` set).
        standby: Whether the node stands by for an older planner of its vehicle.
        rivals: The rival verdict (named by a standby's status).
    """
    k, t_k = job.k, job.t_k
    if job.error is not None:
        logs: list[tuple[str, str]] = []
        if not isinstance(job.error, PLAN_FAILURES):
            logs.append(("error",
                         "planning raised " + "".join(traceback.format_exception(job.error))))
        logs.append(("error", f"planning at t_{k} = {t_k:g} s failed: {job.error}; "
                              "keeping the last plan"))
        return PlanOutcome(tuple(logs), False,
                           f"planning failed: {job.error}; keeping the last plan", None,
                           np.zeros((0, 3)))
    waypoints = job.waypoints
    assert waypoints is not None  # noqa: S101 - set when error is None
    report = getattr(job.planner, "last_report", None)
    if waypoints.shape[0] == 0:
        return PlanOutcome((("warn", f"no feasible plan at t_{k} = {t_k:g} s; keeping the "
                                     "last"),), False,
                           "no feasible plan; keeping the last plan", report, waypoints)
    if standby:
        return PlanOutcome((), False, f"standby: {rivals}; this plan was not published", report)
    return PlanOutcome((), True, plan_message(job, waypoints, report), report,
                       done_log=plan_log_line(job, waypoints, report))
