"""The planner's protocol with other planners: one per vehicle, and a fleet's instants.

``docs/graph.md`` ("One planner per vehicle", "Multi-robot surveys"). Two planners on one
vehicle each publish a latched claim ``"<start ns> <id>"`` on ``planner/claim``; when
``waypoints`` has more than one publisher the planner that started later stands by
(:class:`PlannerClaims`). In a fleet an instant is complete for the replanning schedule when
every vehicle's sample of it is in (:class:`FleetArrivals`), and the planned positions of the
others are kept at ``fleet_min_separation`` (:func:`fleet_separation`).

Pure (no rclpy): the node feeds in what it hears on its topics.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["FLEET_SEPARATION_FRACTION", "FleetArrivals", "PlannerClaims", "fleet_separation"]

#: Default minimum separation of a fleet: this fraction of the shorter side of ``bounds``.
FLEET_SEPARATION_FRACTION = 0.05


def fleet_separation(min_separation: float, bounds: Sequence[float]) -> float:
    """The distance a fleet's plans keep from each other [map units].

    Args:
        min_separation: The ``fleet_min_separation`` parameter; negative: the default.
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].

    Returns:
        ``min_separation``, or :data:`FLEET_SEPARATION_FRACTION` of the shorter side of
        ``bounds`` if it is negative.
    """
    if min_separation >= 0:
        return float(min_separation)
    b = bounds
    return FLEET_SEPARATION_FRACTION * min(b[1] - b[0], b[3] - b[2])


class PlannerClaims:
    """Who of several planners publishing ``waypoints`` for one vehicle stands by.

    Args:
        own: This planner's claim: (start time [ns, wall clock], unique id).

    Attributes:
        rivals: The current verdict of :meth:`check` ('' with one publisher).
        standby: Whether this planner stands by (another planner started first).
    """

    def __init__(self, own: tuple[int, str]) -> None:
        self.own = own
        self._claims: dict[str, int] = {}
        self.rivals = ""
        self.standby = False

    @property
    def message(self) -> str:
        """This planner's claim as published: ``"<start ns> <id>"``."""
        return f"{self.own[0]} {self.own[1]}"

    def heard(self, data: str) -> None:
        """A claim heard on ``planner/claim`` (this planner's own included).

        Raises:
            ValueError: If ``data`` is not ``"<start ns> <id>"``.
        """
        start, ident = data.split()
        self._claims[ident] = int(start)

    def verdict(self, topic: str, publishers: Iterable[str]) -> tuple[str, bool]:
        """The rivals on ``topic`` and whether this planner stands by.

        Args:
            topic: The resolved ``waypoints`` topic.
            publishers: ``namespace/name`` of each node publishing on it (this one included).

        Returns:
            ``(rivals, standby)``: ``""`` and False with one publisher; otherwise a
            sentence naming them, and True if another planner claimed earlier.
        """
        names = sorted(publishers)
        if len(names) <= 1:
            self._claims = {i: s for i, s in self._claims.items() if i == self.own[1]}
            return "", False
        rivals = (f"{len(names)} publishers on {topic} ({', '.join(names)}): one planner "
                  "per vehicle")
        others = [(s, i) for i, s in self._claims.items() if i != self.own[1]]
        standby = bool(others) and min(others) < self.own
        rivals += ("; this planner stands by (another planner started first)" if standby
                   else "; this planner keeps publishing (it started first)" if others
                   else "")
        return rivals, standby

    def check(self, topic: str, publishers: Iterable[str], logger: Any) -> bool:
        """Take the :meth:`verdict` on ``topic`` now; log it if it changed.

        Args:
            topic: The resolved ``waypoints`` topic.
            publishers: ``namespace/name`` of each node publishing on it (this one included).
            logger: Where new rivals (error) and their end (info) are logged.

        Returns:
            Whether :attr:`rivals` changed (the node reports it in a status).
        """
        rivals, standby = self.verdict(topic, publishers)
        if rivals == self.rivals:
            return False
        if rivals:
            logger.error(rivals)
        elif self.rivals:
            logger.info(f"{topic} has one publisher again (this planner)")
        self.rivals, self.standby = rivals, standby
        return True


class FleetArrivals:
    """The latest instant every vehicle of a fleet has sampled.

    Args:
        n_vehicles: The fleet's size (0: a single vehicle, every sample completes its instant).
    """

    def __init__(self, n_vehicles: int) -> None:
        self.n_vehicles = n_vehicles
        self._latest: dict[int, float] = {}

    def arrived(self, vehicle: int, stamp: float) -> float:
        """A sample of ``vehicle`` stamped ``stamp`` [s] is in; the fleet's complete instant.

        Args:
            vehicle: Its rank in the fleet; one outside it (unknown) completes nothing.
            stamp: Its stamp [s].

        Returns:
            ``stamp`` for a single vehicle; for a fleet the earliest of the vehicles' latest
            stamps (``-inf`` while one has sent none).
        """
        if not self.n_vehicles:
            return stamp
        if vehicle < self.n_vehicles:
            self._latest[vehicle] = max(self._latest.get(vehicle, -math.inf), stamp)
        return min(self._latest.get(j, -math.inf) for j in range(self.n_vehicles))
