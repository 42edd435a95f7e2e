"""A fleet planner's part in its fleet: its rank, the others' plans and whose turn it is.

Multi-robot extension (``docs/graph.md``, "Multi-robot surveys"). With ``fleet`` (the vehicles'
namespaces in replanning order, this planner's among them) the planner node also subscribes
every other vehicle's ``samples`` (all of them go into its one list, ordered by time and
vehicle: :class:`~stipp_planner.nodes.fleet_protocol.FleetArrivals` says when an instant is
complete), publishes each plan on its namespace's ``fleet/plan`` (nav_msgs/Path, latched,
header.stamp = ``t_k``) and, with ``fleet_coordination: sequential``, plans ``t_k`` only after
the vehicles before it in the order have published theirs (``fleet_turn_timeout`` per turn; a
silent one is skipped, logged and counted), conditioning its tree on the others' planned points
after ``t_k`` as pending observations and keeping ``fleet_min_separation`` from them
(:mod:`~stipp_planner.planning.fleet_turns`, :mod:`~stipp_planner.simulation.fleet`).

:class:`FleetLink` holds that state and logs what an operator needs to follow the turns; the
node creates the subscriptions and the publisher and feeds in what they bring. No rclpy.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.nodes.fleet_protocol import FleetArrivals
from stipp_planner.planning.fleet_turns import FleetTurns

__all__ = ["TOPIC_FLEET_PLAN", "FleetLink"]

#: Latched nav_msgs/Path of each fleet planner: its plan of ``t_k`` (header.stamp), for the others.
TOPIC_FLEET_PLAN = "fleet/plan"


class FleetLink:
    """This planner's rank, arrivals and turns in its fleet (see the module docstring).

    Args:
        fleet: The vehicles' namespaces in replanning order (empty: a single vehicle).
        own: This planner's namespace (``/`` for the root).
        coordination: ``sequential`` or ``independent``.
        turn_timeout: ``fleet_turn_timeout``: wall time to wait for each earlier plan [s].
        interval: The replanning interval [s].

    Attributes:
        fleet: As given.
        rank: This vehicle's index in ``fleet`` (0 for a single vehicle).
        arrivals: When a fleet's instant is complete.
        turns: The sequential turns (None: a single vehicle or ``independent``).

    Raises:
        ConfigError: If ``fleet`` does not name ``own``.
    """

    def __init__(self, fleet: list[str], own: str, coordination: str, turn_timeout: float,
                 interval: float) -> None:
        self.fleet = fleet
        self.arrivals = FleetArrivals(len(fleet))
        self.turns: FleetTurns | None = None
        self._waiting_logged: tuple[int, tuple[int, ...]] | None = None
        self.rank = 0
        if not fleet:
            return
        if own not in fleet:
            raise ConfigError(f"fleet {fleet} does not name this planner's namespace {own!r}")
        self.rank = fleet.index(own)
        if coordination == "sequential":
            self.turns = FleetTurns(len(fleet), self.rank, turn_timeout, interval)

    def others(self) -> list[tuple[int, str]]:
        """``(rank, namespace)`` of every other vehicle."""
        return [(j, ns) for j, ns in enumerate(self.fleet) if j != self.rank]

    def describe(self, coordination: str) -> str:
        """The log line of a fleet planner's start."""
        return (f"vehicle {self.rank} of a fleet of {len(self.fleet)} ({' '.join(self.fleet)}), "
                f"{coordination} coordination")

    def plan_heard(self, j: int, t_k: float, points: np.ndarray, wall: float,
                   logger: Any) -> bool:
        """Vehicle ``j``'s plan of survey time ``t_k`` (``n x 3`` survey-time points).

        Returns:
            False if it was rejected (logged; the node counts it), True otherwise.
        """
        if self.turns is None:
            return True
        try:
            if self.turns.received(j, t_k, points, wall):
                logger.info(f"{self.fleet[j]} publishes plans again; waiting for its turn again")
        except InvalidInputError as exc:
            logger.warn(f"rejected a fleet plan: {exc}", throttle_duration_sec=5.0)
            return False
        return True

    def my_turn(self, k: int, timeout: float, wall: float, logger: Any) -> bool:
        """Sequential coordination: the earlier vehicles' plans of ``t_k`` are in (or skipped)."""
        if self.turns is None:
            return True
        self.turns.timeout = timeout
        verdict = self.turns.ready(k, wall)
        for j in verdict.skipped:
            logger.warn(
                f"no plan of t_{k} from {self.fleet[j]} within fleet_turn_timeout "
                f"{self.turns.timeout:g} s: skipping its turn (its last plan, if any, stays "
                "pending); not waiting for it again until it publishes")
        if not verdict.ready and self._waiting_logged != (k, verdict.waiting_for):
            self._waiting_logged = (k, verdict.waiting_for)
            logger.info(f"t_{k}: waiting for the plans of "
                        f"{', '.join(self.fleet[j] for j in verdict.waiting_for)}")
        return verdict.ready
