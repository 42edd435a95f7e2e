"""Minimum separation between the vehicles of a fleet, as a predicate on tree nodes.

Multi-robot extension of Booth & Carpin (Sec. "Conclusions" names multi-robot surveys as the
next step). The vehicles of a fleet sample in lockstep (the same start time and sampling
interval), so a planned observation of one vehicle at time ``t`` can be compared with the
other vehicles' planned observations at the same ``t``. :class:`SeparationRule` rejects a
candidate node ``(x, y, t)`` closer than ``min_separation`` to another vehicle's planned
position at that time; the tree planner then never adds it
(:func:`~stipp_planner.planning.iig_tree.grow_tree`, ``node_filter``).

What it does not guarantee: the rule is checked at sampling instants only; between two
instants the vehicles move on straight legs, which may pass closer than ``min_separation``.
Times where the other vehicle has no planned point (beyond its plan) are unconstrained.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from stipp_planner.errors import InvalidInputError

__all__ = ["SeparationRule"]


class SeparationRule:
    """``(x, y, t) -> bool``: whether a node keeps clear of the other vehicles' plans.

    Args:
        others: Other vehicles' planned observations ``(x, y, t)``, shape ``(p, 3)``.
        min_separation: Smallest admissible distance at the same time [map units] (``>= 0``).
        time_tolerance: Two times within this are the same instant [time units].

    Raises:
        InvalidInputError: If ``others`` is not a finite ``(p, 3)`` array or
            ``min_separation`` is negative or not finite.
    """

    def __init__(
        self, others: ArrayLike, min_separation: float, *, time_tolerance: float = 1e-6
    ) -> None:
        pts = np.asarray(others, dtype=float).reshape(-1, 3) if np.size(others) else (
            np.zeros((0, 3)))
        if not np.all(np.isfinite(pts)):
            raise InvalidInputError("SeparationRule: the other vehicles' plans must be finite")
        if not (math.isfinite(min_separation) and min_separation >= 0.0):
            raise InvalidInputError(
                f"SeparationRule: expected min_separation >= 0 [map units], received "
                f"{min_separation!r}"
            )
        self.others = pts
        self.min_separation = float(min_separation)
        self.time_tolerance = float(time_tolerance)
        #: Candidate nodes rejected so far (for the planner's report).
        self.rejected = 0

    def __call__(self, x: float, y: float, t: float) -> bool:
        """Whether a node at ``(x, y)`` [map units] and time ``t`` keeps clear of the others."""
        if self.min_separation == 0.0 or self.others.shape[0] == 0:
            return True
        same = np.abs(self.others[:, 2] - t) <= self.time_tolerance
        if not np.any(same):
            return True
        d = np.hypot(self.others[same, 0] - x, self.others[same, 1] - y)
        if float(d.min()) < self.min_separation:
            self.rejected += 1
            return False
        return True
