r"""Whose turn it is: the sequential plan exchange of a fleet's planner nodes, as a pure object.

Multi-robot extension of Booth & Carpin (Sec. "Conclusions"); the node graph's side of the
sequential greedy allocation that :func:`~stipp_planner.simulation.fleet.plan_round` runs
headless (``docs/graph.md``, "Multi-robot surveys"). The planner node of vehicle ``i`` feeds
every plan it receives on the other vehicles' plan-exchange topics into :class:`FleetTurns`
and asks it, at replanning instant ``t_k``, whether it may plan and with which pending
observations:

* vehicles ``j < i`` plan before ``i``: ``i`` waits for their plans stamped ``t_k``;
* vehicles ``j > i`` plan after it: ``i`` uses their plans of ``t_{k-1}`` (none at ``k = 0``),
  and waits for those only if they have not arrived yet (they went out before ``t_k``);
* the pending observations are the others' planned points after ``t_k``, in vehicle order,
  exactly the headless rule (:func:`~stipp_planner.planning.fleet_rules.pending_points`).

Per-turn timeout: the turn of vehicle ``j`` starts when the turn before it ended (its plan
arrived or it was skipped; the first turn when ``i`` started waiting); a vehicle that has not
published by ``timeout`` seconds after its turn started is skipped (its last known plan, if
any, still counts as pending) and marked *silent*: it is not waited for again until a plan of
it arrives. Determinism (graph = headless) holds only when no turn times out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.fleet_rules import pending_points

__all__ = ["FleetTurns", "TurnVerdict"]

_EPS = 1e-6


@dataclass(frozen=True)
class TurnVerdict:
    """Whether vehicle ``i`` may plan now.

    Attributes:
        ready: True: plan now.
        waiting_for: Vehicles whose plan it is still waiting for (empty when ready).
        skipped: Vehicles skipped just now by the per-turn timeout.
    """

    ready: bool
    waiting_for: tuple[int, ...] = ()
    skipped: tuple[int, ...] = ()


@dataclass
class _Plan:
    t_k: float
    points: np.ndarray
    wall: float


@dataclass
class FleetTurns:
    """Plans received from the fleet and the turn rule of vehicle ``index``.

    Args:
        n: Vehicles in the fleet (``>= 1``).
        index: This vehicle's place in the replanning order (``0 .. n-1``).
        timeout: Per-turn timeout [s of wall time] (``>= 0``).
        interval: Replanning interval [s of survey time] (``> 0``).
    """

    n: int
    index: int
    timeout: float
    interval: float
    plans: dict[int, _Plan] = field(default_factory=dict)
    silent: set[int] = field(default_factory=set)
    skipped_total: int = 0
    _wait_since: float | None = None
    _wait_k: int | None = None
    _skipped_at: dict[int, float] = field(default_factory=dict)  # this instant's skips

    def __post_init__(self) -> None:
        if not (isinstance(self.n, int) and self.n >= 1 and 0 <= self.index < self.n):
            raise InvalidInputError(
                f"FleetTurns: expected 0 <= index < n, received index {self.index!r}, n "
                f"{self.n!r}")
        if not (math.isfinite(self.timeout) and self.timeout >= 0.0):
            raise InvalidInputError(f"FleetTurns: expected timeout >= 0 [s], received "
                                    f"{self.timeout!r}")
        if not (math.isfinite(self.interval) and self.interval > 0.0):
            raise InvalidInputError(f"FleetTurns: expected interval > 0 [s], received "
                                    f"{self.interval!r}")

    def received(self, j: int, t_k: float, points: np.ndarray, wall: float) -> bool:
        """Vehicle ``j`` published its plan of ``t_k`` (points ``(m, 3)``, survey time).

        Returns:
            True if ``j`` had been silent (it is waited for again from now on).

        Raises:
            InvalidInputError: If ``j`` is not another vehicle of the fleet or the points are
                not a finite ``(m, 3)`` array.
        """
        if not (0 <= j < self.n) or j == self.index:
            raise InvalidInputError(f"FleetTurns: plan of vehicle {j}, expected another of "
                                    f"0 .. {self.n - 1} than {self.index}")
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(pts)) or not math.isfinite(t_k):
            raise InvalidInputError(f"FleetTurns: the plan of vehicle {j} is not finite")
        old = self.plans.get(j)
        if old is None or t_k >= old.t_k - _EPS:
            self.plans[j] = _Plan(float(t_k), pts, float(wall))
        was_silent = j in self.silent
        self.silent.discard(j)
        return was_silent

    def _has(self, j: int, t_k: float) -> bool:
        p = self.plans.get(j)
        return p is not None and p.t_k >= t_k - _EPS

    def ready(self, k: int, wall: float) -> TurnVerdict:
        """May vehicle ``index`` plan replanning ``k`` at wall time ``wall`` [s]?"""
        if self._wait_k != k:
            self._wait_k, self._wait_since = k, wall
            self._skipped_at = {}
        assert self._wait_since is not None  # noqa: S101 - set just above
        t_k = k * self.interval
        turn_start = self._wait_since
        skipped: list[int] = []
        waiting: list[int] = []
        for j in range(self.index):  # the vehicles before this one, in order
            if self._has(j, t_k):
                turn_start = max(turn_start, self.plans[j].wall)
            elif j in self._skipped_at:  # skipped at this instant: the next turn began then
                turn_start = max(turn_start, self._skipped_at[j])
            elif j in self.silent:
                continue
            elif wall - turn_start >= self.timeout:
                skipped.append(j)
                turn_start += self.timeout
                self._skipped_at[j] = turn_start
            else:
                waiting.append(j)
                break
        if not waiting and k > 0:
            t_prev = t_k - self.interval
            for j in range(self.index + 1, self.n):  # their previous plans went out before t_k
                if self._has(j, t_prev) or j in self.silent:
                    continue
                if wall - self._wait_since >= self.timeout:
                    skipped.append(j)
                    self._skipped_at[j] = wall
                else:
                    waiting.append(j)
        for j in skipped:
            self.silent.add(j)
        self.skipped_total += len(skipped)
        return TurnVerdict(not waiting, tuple(waiting), tuple(skipped))

    def pending(self, t: float) -> np.ndarray:
        """The other vehicles' planned points after ``t``, in vehicle order, ``(p, 3)``."""
        plans = [None if j not in self.plans else self.plans[j].points for j in range(self.n)]
        return pending_points(plans, self.index, t)
