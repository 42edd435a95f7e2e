r"""Stopping rules for the growth of an information-gathering tree.

Booth & Carpin, Sec. "Convergence criterion": IIG-ST stops growing its tree when the
predicted posterior variance reaches an operator threshold, the lower bound on the expected
prediction MSE (eq. 11, paper: 0.15). IIG (Jadidi et al. 2019, eq. 15) stops when the
*relative information contribution* of new nodes,

.. math:: \mathrm{RIC} = \frac{I_\mathrm{new} / I_\mathrm{near} - 1}{n_s},

averaged over a window of recent additions, falls below a threshold; :math:`n_s` is the
number of samples drawn since the previous node was added (as in the IIG reference code).
On top of either, an iteration cap and a wall-time cap always apply, and the tree stops when
no node can be extended within the budget. :class:`StoppingCriteria` evaluates them in a
fixed order and reports which rule fired, by one of the names in :data:`STOP_REASONS`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from stipp_planner.errors import InvalidInputError

__all__ = ["STOP_REASONS", "RICRule", "StoppingCriteria", "TreeProgress"]

#: Every reason a tree can stop for, in the order they are checked.
STOP_REASONS: tuple[str, ...] = (
    "variance_threshold", "ric", "budget", "max_nodes", "max_iterations", "max_wall_time",
)


@dataclass(frozen=True)
class TreeProgress:
    """Snapshot of a growing tree, as seen by the stopping rules.

    Attributes:
        iterations: Samples drawn so far.
        n_nodes: Nodes in the tree, root included.
        open_nodes: Nodes that can still be extended within the budget.
        wall_time: Time since planning started [s].
        best_mean_variance: Smallest predicted mean posterior variance of any branch.
        max_depth: Depth of the deepest node (planned observations on its branch).
    """

    iterations: int
    n_nodes: int
    open_nodes: int
    wall_time: float
    best_mean_variance: float
    max_depth: int = 0


class RICRule:
    """IIG's relative-information-contribution rule (Jadidi et al. 2019, eq. 15).

    Args:
        threshold: Stop when the windowed mean RIC is at or below this (``>= 0``).
        window: Number of recent RIC values averaged (``>= 1``); the rule cannot fire before
            ``window`` nodes were added.

    Raises:
        InvalidInputError: If ``threshold < 0`` or ``window < 1``.
    """

    def __init__(self, threshold: float, window: int = 30) -> None:
        if not threshold >= 0:
            raise InvalidInputError(f"RIC threshold must be >= 0, got {threshold}")
        if window < 1:
            raise InvalidInputError(f"RIC window must be >= 1, got {window}")
        self.threshold = float(threshold)
        self.window = int(window)
        self._values: deque[float] = deque(maxlen=self.window)

    def record(self, near_information: float, new_information: float, samples: int) -> None:
        """Record the RIC of one node addition.

        Args:
            near_information: Information of the node extended from [nats].
            new_information: Information of the new node [nats].
            samples: Samples drawn since the previous addition (``>= 1``).

        An addition from a node without information (the root, whose branch plans nothing
        yet) has no relative contribution and is not recorded.
        """
        if near_information <= 0.0:
            return
        self._values.append((new_information / near_information - 1.0) / max(samples, 1))

    @property
    def value(self) -> float:
        """Windowed mean RIC, ``inf`` until the window is full."""
        if len(self._values) < self.window:
            return math.inf
        return float(sum(self._values) / len(self._values))

    def fired(self) -> bool:
        """Whether the windowed mean RIC is at or below the threshold."""
        return self.value <= self.threshold


class StoppingCriteria:
    """The rules in effect for one planning call.

    Args:
        max_iterations: Iteration cap (always on, ``>= 1``).
        max_wall_time: Wall-time cap [s] (always on, ``> 0``).
        variance_threshold: Predicted mean variance threshold, or ``None`` to disable.
        ric: RIC rule, or ``None`` to disable.
        min_depth: The variance and RIC rules may stop the growth only once a branch is this
            deep: a map that already meets them ends the survey's need for information, not
            the plan, which must still cover the replanning interval (``>= 0``).
        max_nodes: Node cap, root included (always on, ``>= 1``; default: none in practice).

    Raises:
        InvalidInputError: If a cap is not positive or the threshold is negative.
    """

    def __init__(
        self,
        max_iterations: int,
        max_wall_time: float,
        variance_threshold: float | None = None,
        ric: RICRule | None = None,
        min_depth: int = 0,
        max_nodes: int = 2**62,
    ) -> None:
        if max_iterations < 1:
            raise InvalidInputError(f"max_iterations must be >= 1, got {max_iterations}")
        if not max_wall_time > 0:
            raise InvalidInputError(f"max_wall_time must be > 0 [s], got {max_wall_time}")
        if variance_threshold is not None and not variance_threshold >= 0:
            raise InvalidInputError(
                f"variance_threshold must be >= 0 or None, got {variance_threshold}"
            )
        if max_nodes < 1:
            raise InvalidInputError(f"max_nodes must be >= 1, got {max_nodes}")
        self.max_nodes = int(max_nodes)
        self.max_iterations = int(max_iterations)
        self.max_wall_time = float(max_wall_time)
        if min_depth < 0:
            raise InvalidInputError(f"min_depth must be >= 0, got {min_depth}")
        self.variance_threshold = variance_threshold
        self.ric = ric
        self.min_depth = int(min_depth)

    def reason(self, progress: TreeProgress) -> str | None:
        """The first rule (in :data:`STOP_REASONS` order) that says stop, else ``None``."""
        armed = progress.max_depth >= self.min_depth
        if (armed and self.variance_threshold is not None
                and progress.best_mean_variance <= self.variance_threshold):
            return "variance_threshold"
        if armed and self.ric is not None and self.ric.fired():
            return "ric"
        if progress.open_nodes == 0:
            return "budget"
        if progress.n_nodes >= self.max_nodes:
            return "max_nodes"
        if progress.iterations >= self.max_iterations:
            return "max_iterations"
        if progress.wall_time >= self.max_wall_time:
            return "max_wall_time"
        return None
