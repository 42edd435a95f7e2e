r"""The rules a fleet's planners share, headless and in the node graph.

Multi-robot extension of Booth & Carpin (Sec. "Conclusions": multi-robot surveys are the named
next step). One place for what :mod:`~stipp_planner.simulation.fleet` (headless) and the planner
nodes of a fleet (:mod:`~stipp_planner.planning.fleet_turns`, ``docs/graph.md``) must agree on
for the graph to repeat the headless survey sample for sample:

* the coordination modes (:data:`COORDINATIONS`);
* each vehicle's planner seed (:func:`vehicle_seed`);
* the pending observations of vehicle ``i`` at time ``t``: the other vehicles' planned points
  after ``t``, in vehicle order (:func:`pending_points`);
* one vehicle's planning call with them and a separation rule (:func:`plan_one`).

Robot side: no simulator imports.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from stipp_planner.planning.receding_horizon import SurveyState, WaypointSource
    from stipp_planner.planning.separation import SeparationRule

__all__ = ["COORDINATIONS", "pending_points", "plan_one", "vehicle_seed"]

#: Coordination modes: plans exchanged in a fixed order, or none.
COORDINATIONS: tuple[str, ...] = ("sequential", "independent")
_EPS = 1e-9


def vehicle_seed(seed: int, i: int) -> int:
    """Planner seed of vehicle ``i`` (vehicle 0: ``seed`` itself, so one vehicle is ``survey``)."""
    if i == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(i)]).generate_state(1)[0])


def pending_points(plans: Sequence[np.ndarray | None], i: int, t: float) -> np.ndarray:
    """The other vehicles' planned points ``(x, y, t')`` with ``t' > t``, in vehicle order.

    Args:
        plans: Each vehicle's current plan ``(k_j, 3)`` (``None``: no plan known).
        i: The planning vehicle (its own plan is left out).
        t: The replanning time [time units].

    Returns:
        Shape ``(p, 3)``.
    """
    rows = [p[p[:, 2] > t + _EPS * max(1.0, abs(t))] for j, p in enumerate(plans)
            if j != i and p is not None]
    rows = [r for r in rows if r.shape[0]]
    return np.vstack(rows) if rows else np.zeros((0, 3))


def plan_one(source: WaypointSource, state: SurveyState, pending: np.ndarray | None,
             rule: SeparationRule | None) -> np.ndarray:
    """One vehicle's plan, conditioned on ``pending`` points and kept clear by ``rule``.

    Args:
        source: The vehicle's planner (only tree planners take pending points and a rule).
        state: What it sees.
        pending: Other vehicles' planned points ``(p, 3)``, or ``None``.
        rule: Separation from them, or ``None``.

    Returns:
        The planner's waypoints ``(k, 3)`` (not yet checked).
    """
    from stipp_planner.planning.planners import TreePlanner

    if isinstance(source, TreePlanner) and (pending is not None or rule is not None):
        return source.plan(state, pending_X=pending, node_filter=rule)
    return source.plan(state)
