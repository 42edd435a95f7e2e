"""Stamps judged against the node's own clock: who may start the mission, and drivers that lie.

Booth & Carpin, Sec. "Informative Planning": survey time 0 is the mission start and every
replanning instant ``t_k`` is survey time, so one wrong stamp that became the mission start
(a pose stamped an hour ahead, or 0, the default stamp of ``ros2 topic pub``) would end or
freeze the whole mission. Two rules keep that from happening, for every position and reading
source of the nodes (poses, samples, and any later fix or adapted reading):

* :func:`near_clock`: only a stamp within ``tolerance`` of the node's clock may start the
  mission; a stamp far from it is rejected and counted and never moves the mission.
* :class:`StampWatch`: a source whose messages keep arriving while their stamps stay far from
  the clock, or stand still (a driver that stamps 0 or any constant), is reported, with the
  cause and a fix, so the node can raise a WARN status instead of ending silently.

Plain Python (no rclpy): the nodes feed it the stamps they receive and their clock's ``now``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["STAMP_FIX", "StampWatch", "near_clock", "stamp_nanosec_problem"]

#: How to fix a source whose stamps do not follow the clock (quoted in every report).
STAMP_FIX = ("stamp header.stamp with the current time of the clock the nodes use (ros2 topic "
             "pub: '{header: {stamp: now}}'), synchronise the machines' clocks (chrony), or set "
             "use_sim_time:=true if the driver runs on /clock")
#: Messages in a row with the same problem before the watch reports it.
_STREAK = 3


def near_clock(stamp: float, now: float, tolerance: float) -> bool:
    """Whether ``stamp`` lies within ``tolerance`` of the node's clock.

    Args:
        stamp: The message's stamp, ROS time [s].
        now: The node's clock, ROS time [s].
        tolerance: Largest admissible difference [s].

    Returns:
        True if ``|stamp - now| <= tolerance`` (False for any non-finite input).
    """
    return math.isfinite(stamp) and math.isfinite(now) and abs(stamp - now) <= tolerance


def stamp_nanosec_problem(nanosec: int) -> str | None:
    """Why a ``builtin_interfaces/Time.nanosec`` field is invalid, or None.

    ``nanosec`` is the fraction of the second, so ``[0, 1e9)``; a larger value (a driver that
    writes nanoseconds since the epoch into it, or ``2**32 - 1``) is no time at all.
    """
    if 0 <= nanosec < 1_000_000_000:
        return None
    return f"header.stamp.nanosec {nanosec} is not in [0, 1e9) (the fraction of the second)"


@dataclass
class StampWatch:
    """Watches one source's stamps against the node's clock (see the module docstring).

    Attributes:
        source: The source's name in reports (e.g. ``"vehicle/pose"``).
        tolerance: Largest admissible distance of a stamp from the clock [s].
        window: How long the newest stamp may stand still while messages keep arriving
            before the source is called stuck [s of the node's clock].
        far: Messages received far from the clock, all told.
        far_streak: Messages in a row far from the clock.
        last_stamp: Stamp of the newest message [s].
        last_offset: ``stamp - now`` of the newest message [s].
    """

    source: str
    tolerance: float
    window: float
    far: int = 0
    far_streak: int = 0
    last_stamp: float = math.nan
    last_offset: float = math.nan
    _newest: float = -math.inf
    _advanced_at: float | None = None
    _since_advance: int = 0

    def seen(self, stamp: float, now: float) -> bool:
        """Record one message stamped ``stamp`` at the clock's ``now``; True if near the clock."""
        near = near_clock(stamp, now, self.tolerance)
        self.last_stamp, self.last_offset = stamp, stamp - now
        if near:
            self.far_streak = 0
        else:
            self.far += 1
            self.far_streak += 1
        if stamp > self._newest + 1e-9:
            self._newest, self._advanced_at, self._since_advance = stamp, now, 0
        else:
            self._since_advance += 1
            if self._advanced_at is None:
                self._advanced_at = now
        return near

    def problem(self, now: float) -> str | None:
        """A report of what is wrong with the source's stamps, or None if nothing is.

        Args:
            now: The node's clock, ROS time [s].

        Returns:
            One sentence naming the source, the stamps, the cause and :data:`STAMP_FIX`.
        """
        if self.far_streak >= _STREAK:
            return (f"{self.source}: the last {self.far_streak} messages are stamped "
                    f"{self.last_stamp:.3f} s, {self.last_offset:+.1f} s from this node's "
                    f"clock (stamp_tolerance {self.tolerance:g} s): they are rejected and "
                    "cannot start or move the mission. Cause: the driver does not stamp with "
                    "this clock (0 is the default stamp of ros2 topic pub) or its clock is "
                    f"off. Fix: {STAMP_FIX}")
        if self._since_advance >= _STREAK and self._advanced_at is not None \
                and now - self._advanced_at > self.window:
            return (f"{self.source}: {self._since_advance} messages in a row are stamped "
                    f"{self._newest:.3f} s; the stamp has not advanced for "
                    f"{now - self._advanced_at:.0f} s of this node's clock (a constant stamp), "
                    f"so the mission cannot advance. Fix: {STAMP_FIX}")
        return None
