"""The planner's tree, chosen path and next goal as RViz / Foxglove markers, coloured by time.

Booth & Carpin, Algorithm 1 and "Path selection and planning": each replanning grows a tree of
space-time nodes from the vehicle at ``t_k`` and hands the chosen path's first waypoints to
the vehicle. ``planner/tree`` (``visualization_msgs/MarkerArray``) draws them at height
``z = t * z_scale``, so the time axis is visible in 3D:

* ``edges`` (LINE_LIST, id 0) and ``nodes`` (POINTS, id 1): the whole tree;
* ``plan`` (LINE_STRIP, id 2): the chosen path from the root through the waypoints;
* ``goal`` (SPHERE, id 3): the next waypoint (what ``goal_pose`` carries).

Every point is coloured by its planned time (:func:`time_colors`): dark and saturated at
``t_k``, pale at the tree's last time. Each vehicle of a fleet has its own hue, so plans of
several vehicles drawn together stay apart. The colour arithmetic is pure (tested without
ROS); :func:`tree_markers` builds the message.
"""

from __future__ import annotations

import colorsys

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

__all__ = ["time_colors", "tree_markers", "vehicle_hue"]

#: Hue of vehicle 0 (blue); the others are spread evenly around the colour wheel.
_BASE_HUE = 0.6


def vehicle_hue(index: int, count: int) -> float:
    """The hue in ``[0, 1)`` of vehicle ``index`` of a fleet of ``count`` (1: a single one)."""
    return (_BASE_HUE + index / max(count, 1)) % 1.0


def time_colors(t: np.ndarray, t_start: float, t_end: float, hue: float,
                alpha: float = 1.0) -> np.ndarray:
    """RGBA per planned time: value ``0.45 -> 1`` and saturation ``1 -> 0.3`` over the span.

    Args:
        t: ``(n,)`` planned times [s].
        t_start: Time drawn darkest (the replanning instant) [s].
        t_end: Time drawn palest [s]; equal to ``t_start``: every point dark.
        hue: The vehicle's hue (:func:`vehicle_hue`).
        alpha: Opacity of every colour.

    Returns:
        ``(n, 4)`` floats in ``[0, 1]``.
    """
    t = np.asarray(t, dtype=float)
    span = t_end - t_start
    f = np.clip((t - t_start) / span, 0.0, 1.0) if span > 0 else np.zeros_like(t)
    rgb = [colorsys.hsv_to_rgb(hue, 1.0 - 0.7 * v, 0.45 + 0.55 * v) for v in f]
    out = np.empty((t.size, 4))
    out[:, :3] = np.asarray(rgb, dtype=float).reshape(-1, 3)
    out[:, 3] = alpha
    return out


def tree_markers(xyt: np.ndarray, parents: np.ndarray, waypoints: np.ndarray, frame_id: str,
                 stamp: object, z_scale: float, vehicle: int = 0,
                 n_vehicles: int = 1) -> MarkerArray:
    """The tree, the chosen path and the next goal as one MarkerArray (module docstring).

    Args:
        xyt: ``(m, 3)`` tree nodes ``x, y, t`` (node 0 the root at ``t_k``) [map units, s].
        parents: ``(m,)`` parent index of each node (the root's is ignored).
        waypoints: ``(w, 3)`` chosen path after the root, ``x, y, t``.
        frame_id: Map frame.
        stamp: ``builtin_interfaces/Time`` of the markers (the plan's ``t_k``).
        z_scale: Height per second of planned time [map units / s].
        vehicle: This vehicle's index in the fleet.
        n_vehicles: Fleet size (1: a single vehicle).
    """
    xyt = np.asarray(xyt, dtype=float).reshape(-1, 3)
    parents = np.asarray(parents, dtype=int)
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    t0 = float(xyt[0, 2]) if len(xyt) else 0.0
    t1 = max(float(xyt[:, 2].max()) if len(xyt) else t0,
             float(waypoints[:, 2].max()) if len(waypoints) else t0)
    hue = vehicle_hue(vehicle, n_vehicles)

    def points(rows: np.ndarray) -> list[Point]:
        return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2] * z_scale)) for p in rows]

    def colors(rows: np.ndarray, alpha: float) -> list[ColorRGBA]:
        return [ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3])
                for c in time_colors(rows[:, 2], t0, t1, hue, alpha).tolist()]

    edges = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns="edges", id=0)
    nodes = Marker(type=Marker.POINTS, action=Marker.ADD, ns="nodes", id=1)
    plan = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns="plan", id=2)
    goal = Marker(type=Marker.SPHERE, action=Marker.ADD, ns="goal", id=3)
    for m in (edges, nodes, plan, goal):
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.pose.orientation.w = 1.0
    edges.scale.x = 1.0
    nodes.scale.x = nodes.scale.y = 4.0
    plan.scale.x = 3.0
    goal.scale.x = goal.scale.y = goal.scale.z = 10.0
    if len(xyt) > 1:
        pairs = np.empty((2 * (len(xyt) - 1), 3))
        pairs[0::2], pairs[1::2] = xyt[parents[1:]], xyt[1:]
        edges.points, edges.colors = points(pairs), colors(pairs, 0.6)
    nodes.points, nodes.colors = points(xyt), colors(xyt, 1.0)
    path = np.vstack([xyt[:1], waypoints]) if len(xyt) else waypoints
    plan.points, plan.colors = points(path), colors(path, 1.0)
    if len(waypoints):
        first = waypoints[0]
        goal.pose.position = Point(x=float(first[0]), y=float(first[1]),
                                   z=float(first[2] * z_scale))
        c = time_colors(first[2:3], t0, t1, hue)[0]
        goal.color = ColorRGBA(r=c[0], g=c[1], b=c[2], a=1.0)
    else:
        goal.action = Marker.DELETE
    # RViz uses the marker colour where a point has none; keep it the vehicle's.
    for m in (edges, nodes, plan):
        c = time_colors(np.array([t0]), t0, t1, hue)[0]
        m.color = ColorRGBA(r=c[0], g=c[1], b=c[2], a=1.0)
    return MarkerArray(markers=[edges, nodes, plan, goal])

