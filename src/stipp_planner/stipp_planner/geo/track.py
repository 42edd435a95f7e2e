r"""The vehicle's track: its position at a reading's time, interpolated, or none.

A sensor driver stamps its readings with the time of the measurement; the position source
(GPS, localisation) stamps its own messages at its own rate. A reading taken at time
:math:`t` between two positions :math:`(t_0, p_0)` and :math:`(t_1, p_1)` was taken at

.. math:: p(t) = p_0 + \frac{t - t_0}{t_1 - t_0} (p_1 - p_0)

(the vehicle drives straight between the two, Booth & Carpin, Sec. "Informative Planning").
A reading is paired only when both neighbours lie within ``max_gap`` of it: a reading with no
position on one side (the newest position is older than the reading: it waits for the next
one), or with a neighbour farther than ``max_gap`` in time, has no position and is never paired
with a stale one. A reading that coincides (within 1 ns) with a position takes that position.

Plain Python (no rclpy): ``sample_adapter`` feeds it positions and asks it for readings.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

__all__ = ["Track"]

_TIE = 1e-9


@dataclass
class Track:
    """A bounded, time-ordered history of positions.

    Attributes:
        max_gap: Largest time between a reading and a position it is interpolated from [s].
        capacity: Positions kept (the oldest are dropped) [-].
    """

    max_gap: float
    capacity: int = 10_000
    _t: list[float] = field(default_factory=list, repr=False)
    _xy: list[tuple[float, float]] = field(default_factory=list, repr=False)

    def add(self, t: float, x: float, y: float) -> bool:
        """Add a position; one older than the newest (or not finite) is refused.

        Args:
            t: Time of the position [s].
            x: Map x [m or map units].
            y: Map y [m or map units].

        Returns:
            Whether it was added.
        """
        if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)):
            return False
        if self._t and t < self._t[-1]:
            return False
        self._t.append(float(t))
        self._xy.append((float(x), float(y)))
        if len(self._t) > self.capacity:
            drop = len(self._t) - self.capacity
            del self._t[:drop], self._xy[:drop]
        return True

    @property
    def newest(self) -> float | None:
        """Time of the newest position [s], or None."""
        return self._t[-1] if self._t else None

    def position_at(self, t: float) -> tuple[float, float] | str:
        """The position at time ``t``, or why there is none.

        Args:
            t: Time of the reading [s].

        Returns:
            ``(x, y)``; or ``"wait"`` if no position is newer than ``t`` yet but the newest is
            within ``max_gap`` (a later position may still bracket it); or ``"no_position"`` if
            none lies within ``max_gap`` on both sides of ``t`` (and none will).
        """
        ts = self._t
        if not ts or not math.isfinite(t):
            return "no_position"
        i = bisect.bisect_left(ts, t - _TIE)
        if i < len(ts) and abs(ts[i] - t) <= _TIE:
            return self._xy[i]
        if i == len(ts):
            return "wait" if t - ts[-1] <= self.max_gap else "no_position"
        if i == 0:
            return "no_position"
        t0, t1 = ts[i - 1], ts[i]
        if t - t0 > self.max_gap or t1 - t > self.max_gap:
            return "no_position"
        s = (t - t0) / (t1 - t0)
        (x0, y0), (x1, y1) = self._xy[i - 1], self._xy[i]
        return x0 + s * (x1 - x0), y0 + s * (y1 - y0)


@dataclass
class PendingReadings:
    """Readings waiting for the position after them, released in arrival order.

    A reading newer than the newest position waits for the next one; every other reading is
    paired or rejected at once. A waiting reading has no position once the clock is
    ``max_gap + in_flight`` past it: a position within ``max_gap`` of it, if one was taken, has
    had ``in_flight`` seconds more to arrive (transport and a busy executor delay it), and if the
    position stream has stopped the reading is not held for ever.

    Attributes:
        capacity: Readings held at most; the oldest is rejected when one more arrives [-].
        in_flight: Time a position may take to arrive after it was taken [s].
    """

    capacity: int = 1000
    in_flight: float = 1.0
    _held: list[tuple[float, object]] = field(default_factory=list, repr=False)

    def __len__(self) -> int:
        """Readings held."""
        return len(self._held)

    def offer(self, t: float, reading: object) -> list[tuple[float, object]]:
        """Hold a reading taken at ``t`` [s]; returns the readings dropped to make room."""
        self._held.append((float(t), reading))
        if len(self._held) > self.capacity:
            dropped, self._held = self._held[:-self.capacity], self._held[-self.capacity:]
            return dropped
        return []

    def release(self, track: Track, now: float | None = None
                ) -> tuple[list[tuple[object, tuple[float, float]]], list[tuple[object, str]]]:
        """Pair every held reading the track can answer for.

        Args:
            track: The positions.
            now: Current time [s]: a reading still waiting when ``now - t > max_gap +
                in_flight`` has no position (the position stream is late or dead). None: only
                the track decides.

        Returns:
            ``(paired, rejected)``: ``(reading, (x, y))`` and ``(reading, reason)`` lists, in
            the readings' arrival order; what is neither stays held.
        """
        paired: list[tuple[object, tuple[float, float]]] = []
        rejected: list[tuple[object, str]] = []
        keep: list[tuple[float, object]] = []
        for t, reading in self._held:
            where = track.position_at(t)
            if where == "wait" and now is not None and \
                    now - t > track.max_gap + self.in_flight:
                where = "no_position"
            if isinstance(where, tuple):
                paired.append((reading, where))
            elif where == "no_position":
                rejected.append((reading, where))
            else:
                keep.append((t, reading))
        self._held = keep
        return paired, rejected
