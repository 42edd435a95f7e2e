"""The ``/diagnostics`` level of a node: OK, WARN or ERROR by stated thresholds (issue 25).

A field team watches ``/diagnostics`` (rqt_robot_monitor, the aggregator); a node that stays OK
while most of its input is rejected, its sensor is silent, its mission is over or its plans
overrun their budget hides the problem. :class:`HealthLevels` turns what a node measures into
one level and a message naming every reason, with the thresholds of :data:`THRESHOLDS`
(documented in ``docs/reliability.md``, "Diagnostics levels"):

==================  ==========================================  ================================
check               WARN                                        ERROR
==================  ==========================================  ================================
rejected inputs     >= 25 % of the inputs of the last 30 s      >= 90 % (at least 10 inputs)
staleness           no accepted sample for > ``stale_timeout``  > 3 x ``stale_timeout``
mission over        ``t_max`` reached: no more plans            --
plan overrun        last plan > 1.1 x ``max_wall_time``         > 2 x ``max_wall_time``
memory              estimate >= 80 % of ``max_memory_mb``       >= 100 %
==================  ==========================================  ================================

Plain Python (no rclpy): the node calls :meth:`HealthLevels.decide` once per diagnostics
message with wall time and its counters.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

__all__ = ["ERROR", "OK", "THRESHOLDS", "WARN", "HealthLevels", "Vitals"]

OK, WARN, ERROR = 0, 1, 2
#: The stated thresholds (see the module docstring).
THRESHOLDS: dict[str, float] = {
    "rejected_warn_fraction": 0.25,
    "rejected_error_fraction": 0.9,
    "rejected_window_s": 30.0,
    "rejected_min_inputs": 10,
    "stale_error_factor": 3.0,
    "overrun_warn_factor": 1.1,
    "overrun_error_factor": 2.0,
    "memory_warn_fraction": 0.8,
    "memory_error_fraction": 1.0,
}


@dataclass(frozen=True)
class Vitals:
    """What a node measured, for one diagnostics message (None: not measured by this node).

    Attributes:
        received: Inputs received so far (samples), all told.
        rejected: Of them, rejected so far.
        silence: Wall time since the last accepted sample [s].
        stale_timeout: The node's ``stale_timeout`` [s].
        mission_over: Whether ``t_max`` was reached.
        plan_wall: Wall time of the last planning call [s].
        max_wall_time: The planner's ``max_wall_time`` [s].
        memory_mb: Estimated memory of the node's model [MiB].
        max_memory_mb: The node's ``max_memory_mb`` [MiB].
    """

    received: int = 0
    rejected: int = 0
    silence: float | None = None
    stale_timeout: float | None = None
    mission_over: bool = False
    plan_wall: float | None = None
    max_wall_time: float | None = None
    memory_mb: float | None = None
    max_memory_mb: float | None = None


@dataclass
class HealthLevels:
    """Decides a node's diagnostics level from its :class:`Vitals` (module docstring).

    Attributes:
        thresholds: The thresholds (default :data:`THRESHOLDS`).
    """

    thresholds: dict[str, float] = field(default_factory=lambda: dict(THRESHOLDS))
    _history: deque[tuple[float, int, int]] = field(default_factory=deque, repr=False)

    def decide(self, wall: float, v: Vitals) -> tuple[int, list[str]]:
        """The level and its reasons, worst first.

        Args:
            wall: Current wall time (monotonic) [s].
            v: What the node measured.

        Returns:
            ``(level, reasons)``: ``OK``/``WARN``/``ERROR`` and one sentence per reason.
        """
        th = self.thresholds
        found: list[tuple[int, str]] = []
        self._history.append((wall, v.received, v.rejected))
        # Keep the newest snapshot at or before the window's start: the window spans it.
        while len(self._history) > 2 and self._history[1][0] <= wall - th["rejected_window_s"]:
            self._history.popleft()
        _, received0, rejected0 = self._history[0]
        n, bad = v.received - received0, v.rejected - rejected0
        if len(self._history) == 1:  # the first message: judge everything so far
            n, bad = v.received, v.rejected
        if n >= th["rejected_min_inputs"] and n > 0:
            fraction = bad / n
            level = ERROR if fraction >= th["rejected_error_fraction"] else \
                WARN if fraction >= th["rejected_warn_fraction"] else OK
            if level:
                found.append((level, f"{bad} of the last {n} samples rejected "
                                     f"({fraction:.0%}; see the counters by reason)"))
        if v.silence is not None and v.stale_timeout is not None \
                and v.silence > v.stale_timeout:
            level = ERROR if v.silence > th["stale_error_factor"] * v.stale_timeout else WARN
            found.append((level, f"no accepted sample for {v.silence:.0f} s (stale_timeout "
                                 f"{v.stale_timeout:g} s): sensor or simulator down?"))
        if v.mission_over:
            found.append((WARN, "mission over (t_max reached): no further plans"))
        if v.plan_wall is not None and v.max_wall_time and math.isfinite(v.plan_wall):
            ratio = v.plan_wall / v.max_wall_time
            if ratio > th["overrun_warn_factor"]:
                level = ERROR if ratio > th["overrun_error_factor"] else WARN
                found.append((level, f"the last plan took {v.plan_wall:.2f} s, "
                                     f"{ratio:.1f} x max_wall_time {v.max_wall_time:g} s"))
        if v.memory_mb is not None and v.max_memory_mb:
            fraction = v.memory_mb / v.max_memory_mb
            if fraction >= th["memory_warn_fraction"]:
                level = ERROR if fraction >= th["memory_error_fraction"] else WARN
                found.append((level, f"model memory {v.memory_mb:.1f} MiB is {fraction:.0%} "
                                     f"of max_memory_mb {v.max_memory_mb:g}"))
        found.sort(key=lambda item: -item[0])
        return (max((lvl for lvl, _ in found), default=OK), [text for _, text in found])
