"""The simulated vehicle behind Nav2's action: a lockstep survey equals the topic-driven one.

Two lockstep graphs run side by side (their own ``/clock`` each): field_sim + planner on the
``waypoints`` topic, and field_sim with ``vehicle_input: navigate_through_poses`` + planner with
``output: navigate_through_poses``. The second vehicle follows only the goals (field_sim does not
read ``waypoints`` then); both give the same samples, equal to the headless runner's, and the
goals' feedback reaches the planner's ``/diagnostics``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values, write_params
from test_survey_graph import PLANNER, Graph, headless, run_graphs, sample_rows

pytestmark = pytest.mark.ros


def test_action_driven_lockstep_survey_equals_the_topic_driven_one(tmp_path: Path) -> None:
    seed, start = 7, (250.0, 250.0)
    probe = Probe("nav2_field_sim_probe")
    diag = probe.record(DiagnosticArray, "/diagnostics", 50, "diag")
    topics = Graph(probe, tmp_path, "survey_topics", seed, start, remap_clock=True)
    action = Graph(probe, tmp_path, "survey_action", seed, start, remap_clock=True,
                   vehicle_input="navigate_through_poses")
    tmp, ns, _, remap = action._planner_argv  # noqa: SLF001 - the same graph, another output
    pp = write_params(tmp / f"{ns}_planner_action.yaml", "planner", seed=seed,
                      output="navigate_through_poses", **PLANNER)
    action._planner_argv = (tmp, ns, pp, remap)  # noqa: SLF001
    try:
        run_graphs(probe, [topics, action])
        got_topics, got_action = sample_rows(topics), sample_rows(action)
        assert got_action.shape == got_topics.shape == (5, 4)
        np.testing.assert_array_equal(got_action, got_topics)
        want = headless(seed, start)
        np.testing.assert_allclose(got_action[:, :3], want.samples_X, rtol=1e-9, atol=1e-9)
        assert action.planner is not None
        log = action.planner.output()
        assert "goal 1: plan 0" in log and "goal 2: plan 1" in log
        assert "vehicles follow navigate_through_poses goals" in action.field_sim.output()
        name = f"/{ns}/planner: samples"
        probe.wait(lambda: int(diagnostics_values(diag, name).get("goals_accepted", 0)) >= 2,
                   30, "the action planner's goal counters", (action.planner,))
        values = diagnostics_values(diag, name)
        assert int(values["goals_rejected"]) == int(values["goals_aborted"]) == 0
    finally:
        topics.stop()
        action.stop()
        probe.close()


def test_realtime_follow_waypoints_gives_feedback(tmp_path: Path) -> None:
    """Realtime clock (2x), FollowWaypoints: goals followed, current_waypoint fed back."""
    probe = Probe("nav2_follow_probe")
    diag = probe.record(DiagnosticArray, "/diagnostics", 100, "diag")
    graph = Graph(probe, tmp_path, "survey_follow", 4, (250.0, 250.0), remap_clock=False,
                  clock_mode="realtime", realtime_factor=2.0, vehicle_input="follow_waypoints")
    tmp, ns, _, remap = graph._planner_argv  # noqa: SLF001
    pp = write_params(tmp / f"{ns}_planner_follow.yaml", "planner", seed=4,
                      output="follow_waypoints", **PLANNER)
    graph._planner_argv = (tmp, ns, pp, remap)  # noqa: SLF001
    try:
        run_graphs(probe, [graph])
        rows = sample_rows(graph)
        np.testing.assert_array_equal(rows[:, 2], [0.0, 5.0, 10.0, 15.0, 20.0])
        name = f"/{ns}/planner: samples"

        def fed_back() -> bool:
            return any(kv.key == "goal_current_waypoint" for a in diag for s in a.status
                       if s.name == name for kv in s.values)
        probe.wait(fed_back, 30, "FollowWaypoints feedback on the planner's diagnostics",
                   (graph.planner,))
        values = diagnostics_values(diag, name)
        assert values["goal_output"] == "follow_waypoints"
        assert int(values["goals_accepted"]) >= 1
    finally:
        graph.stop()
        probe.close()
