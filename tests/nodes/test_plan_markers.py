"""The planner's tree markers (no DDS): geometry, goal, colours by planned time and vehicle."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from stipp_planner.nodes import plan_markers as pm

XYT = np.array([[10.0, 10.0, 20.0], [15.0, 10.0, 25.0], [20.0, 12.0, 30.0], [10.0, 16.0, 25.0]])
PARENTS = np.array([0, 0, 1, 0])
WAYPOINTS = XYT[[1, 2]]


def test_time_colours_run_from_dark_to_pale_over_the_span() -> None:
    c = pm.time_colors(np.array([0.0, 5.0, 10.0, 20.0]), 0.0, 10.0, hue=0.6)
    hsv = [colorsys.rgb_to_hsv(*row[:3]) for row in c]
    values = [v for _, _, v in hsv]
    assert values[0] == pytest.approx(0.45) and values[2] == pytest.approx(1.0)
    assert values[0] < values[1] < values[2] == values[3]  # clipped beyond the span
    assert all(h == pytest.approx(0.6) for h, _, _ in hsv)
    assert np.all(c[:, 3] == 1.0)
    assert np.all(pm.time_colors(np.array([3.0, 4.0]), 3.0, 3.0, 0.1)[:, :3] ==
                  pm.time_colors(np.array([3.0]), 3.0, 3.0, 0.1)[0, :3])


def test_each_vehicle_of_a_fleet_has_its_own_hue() -> None:
    hues = [pm.vehicle_hue(i, 3) for i in range(3)]
    assert len(set(hues)) == 3 and pm.vehicle_hue(0, 1) == hues[0]
    gaps = np.diff(sorted(hues + [hues[0] + 1.0 if hues[0] == min(hues) else min(hues) + 1]))
    assert np.allclose(gaps[:2], 1 / 3)


def test_markers_hold_tree_path_and_goal_at_z_of_time() -> None:
    stamp = Time(sec=20)
    msg = pm.tree_markers(XYT, PARENTS, WAYPOINTS, "map", stamp, z_scale=2.0, vehicle=1,
                          n_vehicles=2)
    edges, nodes, plan, goal = msg.markers
    assert [m.type for m in msg.markers] == [Marker.LINE_LIST, Marker.POINTS,
                                             Marker.LINE_STRIP, Marker.SPHERE]
    assert all(m.header.frame_id == "map" and m.header.stamp == stamp for m in msg.markers)
    assert [(p.x, p.y, p.z) for p in nodes.points] == [(x, y, 2 * t) for x, y, t in XYT]
    assert [(p.x, p.y) for p in edges.points] == [(10, 10), (15, 10), (15, 10), (20, 12),
                                                  (10, 10), (10, 16)]
    assert [(p.x, p.y) for p in plan.points] == [(10, 10), (15, 10), (20, 12)]
    assert (goal.pose.position.x, goal.pose.position.y, goal.pose.position.z) == (15, 10, 50)
    want = pm.time_colors(XYT[:, 2], 20.0, 30.0, pm.vehicle_hue(1, 2))
    got = np.array([(c.r, c.g, c.b, c.a) for c in nodes.colors])
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert len(edges.colors) == len(edges.points)


def test_no_waypoints_deletes_the_goal() -> None:
    msg = pm.tree_markers(XYT[:1], PARENTS[:1], np.zeros((0, 3)), "map", Time(), 1.0)
    edges, _, plan, goal = msg.markers
    assert goal.action == Marker.DELETE and not edges.points and len(plan.points) == 1
