"""The planner node's plan job and its report text (nodes.plan_job), without DDS."""

from __future__ import annotations

import dataclasses
import math
import time
from types import SimpleNamespace

import numpy as np

from stipp_msgs.msg import PlannerStatus
from stipp_planner.nodes.plan_job import (
    PLAN_FAILURES,
    PlanJob,
    fill_report,
    plan_log_line,
    plan_message,
    plan_outcome,
    planner_status,
    run_job,
)
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState

BOUNDS = (0.0, 500.0, 0.0, 500.0)


@dataclasses.dataclass
class Report:
    tree_size: int | None = 40
    gain: float | None = 1.5
    predicted_variance: float | None = 0.25
    stop_reason: str | None = "max_iterations"
    hyperparameters: dict[str, float] | None = None


def state(t_max: float = 100.0) -> SurveyState:
    X = np.array([[250.0, 250.0, 0.0], [260.0, 250.0, 0.0]])  # noqa: N806
    return SurveyState(x=250.0, y=250.0, t=0.0, samples_X=X, samples_y=np.zeros(2),
                       path_length=0.0, remaining_distance=math.inf, t_max=t_max,
                       bounds=BOUNDS)


def job(planner: object = None, **kw: object) -> PlanJob:
    return PlanJob(3, 30.0, planner, state(), time.perf_counter(), "IIG-ST", **kw)


def test_a_job_plans_on_its_thread_and_reports_feasible_waypoints() -> None:
    cfg = PlannerConfig(max_iterations=20)
    planner = make_planner("IIG-ST", cfg, np.random.default_rng(0), bounds=BOUNDS)
    j = job(planner)
    run_job(j)
    assert j.done.is_set() and j.error is None and j.wall > 0.0
    assert j.waypoints is not None and j.waypoints.shape[1] == 3
    assert np.all(np.diff(j.waypoints[:, 2]) > 0)


def test_a_failing_plan_is_kept_as_the_job_error_and_the_job_ends() -> None:
    cfg = PlannerConfig(max_iterations=20)
    planner = make_planner("IIG-ST", cfg, np.random.default_rng(0), bounds=BOUNDS)
    j = job(planner)
    j.state = dataclasses.replace(j.state, x=math.nan)
    run_job(j)
    assert j.done.is_set() and j.waypoints is None
    assert isinstance(j.error, PLAN_FAILURES), j.error


def test_the_message_and_log_line_of_a_plan() -> None:
    wp = np.array([[260.0, 250.0, 35.0], [270.0, 250.0, 40.0]])
    j = job(wall=0.5)
    assert plan_message(j, wp, Report()) == "2 waypoints to t = 40 s from 2 samples"
    assert plan_log_line(j, wp, Report()) == ("t_3 = 30 s: 2 waypoints, tree 40 nodes "
                                              "(max_iterations), 0.50 s wall")
    j.pending = np.zeros((4, 3))
    refit = Report(hyperparameters={"spatial_lengthscale": 31.234567, "jitter": 1.0,
                                    "outputscale": 2.0})
    assert plan_message(j, wp, refit) == ("2 waypoints to t = 40 s from 2 samples, 4 pending "
                                          "points of the fleet; refit spatial_lengthscale "
                                          "31.23, outputscale 2")
    assert plan_log_line(j, wp, None).endswith("tree None nodes (None), 0.50 s wall, "
                                               "4 pending points of the fleet")


def test_a_report_fills_the_status_and_none_leaves_it() -> None:
    status = PlannerStatus()
    fill_report(status, None)
    assert status.tree_size == 0 and status.stop_reason == ""
    fill_report(status, Report())
    assert (status.tree_size, status.information_gain, status.predicted_mean_variance,
            status.stop_reason) == (40, 1.5, 0.25, "max_iterations")
    fill_report(status, Report(tree_size=None, gain=None, predicted_variance=None,
                               stop_reason=None))
    assert status.tree_size == 0 and status.information_gain == 0.0
    assert math.isnan(status.predicted_mean_variance) and status.stop_reason == ""


def test_a_status_names_its_instant_and_warns_of_rivals_but_to_a_standby() -> None:
    from builtin_interfaces.msg import Time

    status = planner_status(Time(sec=30), "map", 3, "IIG-ST", 1.5, "5 waypoints",
                            "2 publishers on /waypoints", Report())
    assert (status.header.stamp.sec, status.header.frame_id, status.replanning_index) == \
        (30, "map", 3)
    assert (status.planner, status.planning_wall_time, status.tree_size) == ("IIG-ST", 1.5, 40)
    assert status.message == "5 waypoints; WARNING 2 publishers on /waypoints"
    standby = planner_status(Time(sec=30), "map", 3, "IIG-ST", 0.0, "standby: rivals", "x",
                             None)
    assert standby.message == "standby: rivals" and standby.tree_size == 0


def test_what_becomes_of_a_failed_an_infeasible_a_held_back_and_a_good_plan() -> None:
    failed = job(SimpleNamespace(), error=ValueError("singular"), wall=0.5)
    out = plan_outcome(failed, False, "")
    assert out.logs == (("error", "planning at t_3 = 30 s failed: singular; keeping the last "
                                  "plan"),)
    assert not out.publish and out.report is None and out.done_log is None
    assert out.message == "planning failed: singular; keeping the last plan"
    assert out.fleet_points is not None and out.fleet_points.shape == (0, 3)  # turn passes on
    crashed = plan_outcome(job(SimpleNamespace(), error=KeyError("bug")), False, "")
    assert crashed.logs[0] == ("error", "planning raised KeyError: 'bug'\n")  # not a failure
    assert len(crashed.logs) == 2

    planner = SimpleNamespace(last_report=Report())
    empty = plan_outcome(job(planner, waypoints=np.zeros((0, 3))), False, "")
    assert empty.logs == (("warn", "no feasible plan at t_3 = 30 s; keeping the last"),)
    assert empty.message == "no feasible plan; keeping the last plan" and not empty.publish
    assert empty.fleet_points is not None and empty.fleet_points.shape == (0, 3)

    wp = np.array([[260.0, 250.0, 35.0], [270.0, 250.0, 40.0]])
    held = plan_outcome(job(planner, waypoints=wp), True, "2 publishers")
    assert (held.logs, held.publish, held.fleet_points) == ((), False, None)
    assert held.message == "standby: 2 publishers; this plan was not published"
    good = plan_outcome(job(planner, waypoints=wp, wall=0.5), False, "")
    assert good.publish and good.fleet_points is None and good.report is planner.last_report
    assert good.message == "2 waypoints to t = 40 s from 2 samples"
    assert good.done_log == ("t_3 = 30 s: 2 waypoints, tree 40 nodes (max_iterations), "
                             "0.50 s wall")
