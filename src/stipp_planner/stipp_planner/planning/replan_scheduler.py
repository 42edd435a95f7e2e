"""When the planner replans: the receding-horizon schedule of a live vehicle.

Booth & Carpin, Sec. "Path selection and planning": the vehicle replans every replanning
interval, at ``t_k = k * replanning_interval`` of survey time, from where it is and with the
samples so far. On a live graph (``docs/graph.md``, lockstep protocol, step 2) the plan of ``t_k``
is made once a pose stamped ``>= t_k`` is in, and a sample stamped ``>= t_k`` (or after
``sample_wait_timeout`` s of wall time without it); a planner that (re)starts joins at the
current instant, never at an old one; it stops at ``t_max`` (never, for an open-ended mission);
and when no sample has arrived for ``stale_timeout`` s of wall time it holds its last plan until
samples return.

Plain Python (no rclpy): the ``planner`` node asks :meth:`ReplanScheduler.decide` on every tick
and reports what happened; it rebuilds the scheduler with :meth:`ReplanScheduler.rebuilt` when
a parameter changes (between plans).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Decision", "ReplanScheduler", "instant_index", "nearest_index"]

_EPS = 1e-6


def instant_index(t: float, interval: float) -> int:
    """``k`` of the newest replanning instant ``t_k = k * interval <= t`` (1e-6 s of slack).

    Args:
        t: Survey time [s].
        interval: The replanning interval [s], > 0.
    """
    return int(math.floor((t + _EPS) / interval))


def nearest_index(t: float, interval: float) -> int:
    """``k`` of the replanning instant nearest survey time ``t`` [s] (``interval`` [s] > 0)."""
    return round(t / interval)


@dataclass(frozen=True)
class Decision:
    """What the node should do now.

    Attributes:
        action: ``"idle"`` (nothing), ``"plan"`` (plan for ``t_k``), ``"hold"`` (publish a
            holding status for ``k``) or ``"done"`` (``t_max`` reached, just now).
        k: Replanning index.
        t_k: Replanning instant [s of survey time].
        waited_out: ``"plan"`` without a sample stamped ``>= t_k`` (the wait timed out).
    """

    action: str
    k: int = -1
    t_k: float = math.nan
    waited_out: bool = False


@dataclass
class ReplanScheduler:
    """The replanning schedule and its state (see the module docstring).

    Attributes:
        interval: Replanning interval [s].
        t_max: Mission end [s of survey time]; ``math.inf`` for an open-ended mission.
        sample_wait_timeout: Wall time to wait for the sample at ``t_k`` [s].
        stale_timeout: Wall time without samples after which the last plan is held [s].
        k: Current replanning index.
        planned_k: Index of the last instant planned for (-1: none).
        attempt: Plans made for ``planned_k`` after a rejection (0 for the first).
        holding: Whether the last plan is held (samples stopped).
        done: Whether ``t_max`` was reached.
        last_plan_t: Survey time of the last published plan.
        latest_sample_t: Survey time of the newest sample.
        last_sample_wall: Wall time of the newest accepted sample; the silence of the
            samples is measured from it and nothing else (planning never restarts it).
    """

    interval: float
    t_max: float
    sample_wait_timeout: float
    stale_timeout: float
    k: int = 0
    planned_k: int = -1
    attempt: int = 0
    holding: bool = False
    held_k: int = -1
    done: bool = False
    last_plan_t: float | None = None
    latest_sample_t: float = -math.inf
    last_sample_wall: float | None = None
    wait_since: float | None = None

    @property
    def t_k(self) -> float:
        """The current replanning instant ``k * interval`` [s, survey time]."""
        return self.k * self.interval

    def instant_at(self, t: float) -> int | None:
        """``k`` if survey time ``t`` [s] is a replanning instant ``t_k`` (within 1e-6 s)."""
        k = nearest_index(t, self.interval)
        return k if abs(k * self.interval - t) <= _EPS else None

    def rebuilt(self, **settings: Any) -> ReplanScheduler:
        """A scheduler with new settings (``interval``, ``t_max``, ...) and this one's state.

        A longer ``t_max`` re-opens a finished mission.
        """
        new = dataclasses.replace(self, **settings)
        if new.done and new.t_k < new.t_max - _EPS:
            new.done = False
        return new

    def shift(self, delta: float) -> None:
        """Survey time moved by ``-delta`` s (``mission_start`` moved by ``delta``): restart.

        The recorded survey times follow; the schedule starts again at the current instant.
        """
        self.latest_sample_t -= delta
        if self.last_plan_t is not None:
            self.last_plan_t -= delta
        self.k, self.planned_k, self.attempt, self.done = 0, -1, 0, False
        self.wait_since = None

    def sample_arrived(self, t: float, wall: float) -> bool:
        """A sample stamped ``t`` [s of survey time] arrived at ``wall``; True if this resumes."""
        self.latest_sample_t = max(self.latest_sample_t, t)
        self.last_sample_wall = wall
        if self.holding:
            self.holding = False
            return True
        return False

    def check_stale(self, wall: float) -> float | None:
        """Start holding if samples stopped; the silence [s] if holding began just now."""
        if self.holding or self.last_sample_wall is None or self.last_plan_t is None:
            return None
        silent = wall - self.last_sample_wall
        if silent <= self.stale_timeout:
            return None
        self.holding, self.held_k = True, self.k
        return silent

    def decide(self, now_t: float, pose_t: float | None, wall: float) -> Decision:
        """What to do at survey time ``now_t`` with the newest pose at ``pose_t``.

        Args:
            now_t: Current survey time [s].
            pose_t: Survey time of the newest accepted pose, or None if there is none.
            wall: Current wall time [s] (monotonic).
        """
        if self.done or pose_t is None:
            return Decision("idle")
        k_now = instant_index(max(now_t, pose_t), self.interval)
        if k_now > self.k:  # a (re)started planner joins at the current instant
            self.k, self.wait_since, self.attempt = k_now, None, 0
        k, t_k = self.k, self.t_k
        if t_k >= self.t_max - _EPS:
            self.done = True
            return Decision("done", k, t_k)
        if k == self.planned_k or now_t < t_k - _EPS or pose_t < t_k - _EPS:
            return Decision("idle", k, t_k)
        if self.holding:
            if self.held_k != k:
                self.held_k = k
                return Decision("hold", k, t_k)
            return Decision("idle", k, t_k)
        waited_out = False
        if self.latest_sample_t < t_k - _EPS:
            if self.wait_since is None:
                self.wait_since = wall
            if wall - self.wait_since < self.sample_wait_timeout:
                return Decision("idle", k, t_k)
            waited_out = True
        return Decision("plan", k, t_k, waited_out)

    def planned(self, k: int, wall: float) -> None:
        """The plan for ``k`` was made (or failed) at ``wall``: do not plan ``k`` again.

        The silence of the samples is not restarted here: a plan made every interval from old
        data must not hide a dead sensor (issue 25). A lockstep simulator's pause while we
        plan is bounded by ``max_wall_time``, well under the default ``stale_timeout``.
        """
        self.planned_k = k

    def silence(self, wall: float) -> float | None:
        """Wall time since the newest accepted sample [s], or None before the first."""
        return None if self.last_sample_wall is None else wall - self.last_sample_wall

    def published(self, t_k: float) -> None:
        """A plan for ``t_k`` went out."""
        self.last_plan_t = t_k

    def replan_now(self, k: int) -> bool:
        """The plan of ``k`` was rejected downstream: plan ``k`` again at once (True if so)."""
        if k != self.planned_k or self.done:
            return False
        self.planned_k = -1
        self.attempt += 1
        self.wait_since = None
        return True
