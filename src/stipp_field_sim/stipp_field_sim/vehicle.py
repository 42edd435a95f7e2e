"""Kinematic survey vehicle: follows timed waypoints at a bounded speed and samples periodically.

Implements the vehicle of Booth & Carpin, Sec. IV-A "Experimental setting" ("the vehicle can move a
maximum of 100 map-units, every 5 time-units [...] Sampling occurs once every 5 time increments
[...] time budget 100 units", i.e. ``max_speed = 20``, ``sampling_interval = 5``,
``Budget(t_max=100)``) and Sec. IV-C (a Wave Glider covering at most 330 km per week), with the
budget of Sec. II (Eq. 1: stop when the travelled distance exceeds ``B`` or at ``t_max``).

Motion model. The vehicle holds a queue of waypoints ``(x, y, t)`` with *planned arrival times*.
It flies straight at each waypoint with speed ``min(max_speed, distance / time_left)``: it arrives
exactly at the planned time when that is feasible, otherwise as soon as possible at ``max_speed``
(late). A waypoint at the current position with a later time is a wait. When the queue is empty
the vehicle holds its position (station keeping) and keeps sampling.

Sampling. Samples are taken at the instants ``t0 + k * sampling_interval`` (``t0`` = start
time, ``k >= 1``) in ``(t, t_end]`` of each :meth:`Vehicle.run_until` call; the sample at ``t0``
itself is the caller's (:meth:`Vehicle.measure_here`), so a survey from 0 to 100 every 5 has 21
samples (the paper's M = 21).

Budget. :class:`Budget` does all the accounting: the mission ends when the path length reaches
``max_distance`` (the vehicle stops there, mid-leg if needed, and its clock stops at that instant)
or when the clock reaches ``t_max`` (absolute mission time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stipp_contract.errors import InvalidInputError, OutOfDomainError
from stipp_contract.sample import Sample
from stipp_field_sim.field import ScalarField, segment_is_valid
from stipp_field_sim.sensor import PointSensor

__all__ = ["Budget", "Vehicle"]

#: Relative tolerance on times and distances (floating-point slack of ``t0 + k * dt``).
_EPS = 1e-9


def _tol(scale: float) -> float:
    return _EPS * max(1.0, abs(scale))


@dataclass(frozen=True)
class Budget:
    """Mission budget: distance and time (paper Sec. II, Eq. 1: ``c(P) <= B``; window ``t_max``).

    Attributes:
        max_distance: Largest path length ``B`` [map units]; ``inf`` for none (paper Sec. IV-A:
            "the planner was not given a movement budget").
        t_max: Absolute mission end time [time units] (paper: 100).
    """

    max_distance: float = math.inf
    t_max: float = 100.0

    def __post_init__(self) -> None:
        """Validate.

        Raises:
            InvalidInputError: If ``max_distance`` is negative or NaN, or ``t_max`` not finite.
        """
        if math.isnan(self.max_distance) or self.max_distance < 0:
            raise InvalidInputError(
                f"max_distance must be >= 0 (inf for no limit), got {self.max_distance!r}"
            )
        if not math.isfinite(self.t_max):
            raise InvalidInputError(f"t_max must be finite, got {self.t_max!r}")

    def remaining_distance(self, path_length: float) -> float:
        """Distance still allowed after ``path_length`` [map units] (``>= 0``, may be inf)."""
        return max(0.0, self.max_distance - path_length)

    def distance_exhausted(self, path_length: float) -> bool:
        """Whether ``path_length`` has used up the distance budget."""
        if math.isinf(self.max_distance):
            return False
        return self.remaining_distance(path_length) <= _tol(self.max_distance)

    def time_exhausted(self, t: float) -> bool:
        """Whether time ``t`` has reached ``t_max``."""
        return t >= self.t_max - _tol(self.t_max)

    def exhausted(self, path_length: float, t: float) -> bool:
        """Whether the mission is over (distance or time)."""
        return self.distance_exhausted(path_length) or self.time_exhausted(t)


class Vehicle:
    """Kinematic point vehicle with a waypoint queue, a sampling clock and a budget.

    Attributes:
        max_speed: Largest speed [map units / time unit] (paper: 100 / 5 = 20).
        sampling_interval: Time between samples [time units] (paper: 5).
        budget: The :class:`Budget`.
        field: Optional field whose domain and land mask the vehicle must stay in.
    """

    def __init__(
        self,
        x: float,
        y: float,
        t: float,
        max_speed: float,
        sampling_interval: float,
        budget: Budget,
        field: ScalarField | None = None,
        clearance: float = 0.0,
    ) -> None:
        """Place the vehicle at ``(x, y)`` at time ``t``.

        Args:
            x: Start x [map units].
            y: Start y [map units].
            t: Start time ``t0`` [time units]; sampling instants are ``t0 + k * interval``.
            max_speed: Largest speed, > 0 [map units / time unit].
            sampling_interval: Time between samples, > 0 [time units].
            budget: Distance and time budget.
            field: If given, waypoints and the straight legs between them must stay inside
                its bounds and off its land mask.
            clearance: Distance the legs must keep from land [map units]
                (:func:`stipp_contract.segments.segment_is_valid`, the planner's check).

        Raises:
            InvalidInputError: If a number is not finite, a rate is not positive, ``budget`` is
                not a Budget, or ``t`` is after ``budget.t_max``.
            OutOfDomainError: If the start lies outside ``field``'s domain or on land.
        """
        vals = {"x": x, "y": y, "t": t, "max_speed": max_speed,
                "sampling_interval": sampling_interval}
        for name, val in vals.items():
            if not (isinstance(val, (int, float, np.floating, np.integer))
                    and math.isfinite(float(val))):
                raise InvalidInputError(f"{name} must be a finite number, got {val!r}")
        for name in ("max_speed", "sampling_interval"):
            if float(vals[name]) <= 0:
                raise InvalidInputError(f"{name} must be > 0, got {vals[name]!r}")
        if not isinstance(budget, Budget):
            raise InvalidInputError(f"budget must be a Budget, got {type(budget).__name__}")
        if float(t) > budget.t_max + _tol(budget.t_max):
            raise InvalidInputError(f"start time t={t} is after budget.t_max={budget.t_max}")
        if field is not None and not bool(field.is_valid(float(x), float(y))):
            raise OutOfDomainError(
                f"start position ({x}, {y}) is outside the domain {field.bounds} of "
                f"{field.name!r} or on land"
            )
        self.max_speed = float(max_speed)
        self.sampling_interval = float(sampling_interval)
        self.budget = budget
        self.field = field
        self.clearance = float(clearance)
        self._x, self._y, self._t = float(x), float(y), float(t)
        self._t0 = float(t)
        self._next_k = 1
        self._path_length = 0.0
        self._queue: list[tuple[float, float, float]] = []
        self._samples: list[Sample] = []
        self._stopped = budget.exhausted(0.0, self._t)

    # Properties -------------------------------------------------------------------------

    @property
    def x(self) -> float:
        """Current x [map units]."""
        return self._x

    @property
    def y(self) -> float:
        """Current y [map units]."""
        return self._y

    @property
    def t(self) -> float:
        """Current time [time units] (stops at the instant the budget ran out)."""
        return self._t

    @property
    def path_length(self) -> float:
        """Distance travelled so far [map units]."""
        return self._path_length

    @property
    def samples(self) -> list[Sample]:
        """All samples taken so far, in time order (a copy)."""
        return list(self._samples)

    @property
    def budget_exhausted(self) -> bool:
        """Whether the mission is over (distance budget used up or ``t_max`` reached)."""
        return self._stopped

    @property
    def remaining_distance(self) -> float:
        """Distance budget left [map units] (inf without a distance budget)."""
        return self.budget.remaining_distance(self._path_length)

    @property
    def waypoints(self) -> np.ndarray:
        """Waypoints not reached yet, ``(k, 3)`` (x, y, t) (a copy)."""
        return np.array(self._queue, dtype=float).reshape(-1, 3)

    @property
    def next_sample_time(self) -> float:
        """The next sampling instant ``t0 + k * sampling_interval`` after :attr:`t`."""
        return self._t0 + self._next_k * self.sampling_interval

    # Commands ---------------------------------------------------------------------------

    def set_waypoints(self, waypoints: np.ndarray) -> None:
        """Replace the waypoint queue.

        Args:
            waypoints: ``(k, 3)`` rows ``(x, y, t)``: positions [map units] and planned arrival
                times [time units], non-decreasing and not before the current time. ``k = 0``
                clears the queue (the vehicle holds position).

        Raises:
            InvalidInputError: On a wrong shape, NaN/inf, decreasing times or a time before the
                vehicle's clock.
            OutOfDomainError: If a waypoint, or the straight leg to it, leaves the field's
                domain or crosses land (only when the vehicle has a ``field``).
        """
        wp = np.asarray(waypoints, dtype=float)
        if wp.size == 0:
            self._queue = []
            return
        if wp.ndim != 2 or wp.shape[1] != 3:
            raise InvalidInputError(f"waypoints must have shape (k, 3) (x, y, t), got {wp.shape}")
        bad = ~np.all(np.isfinite(wp), axis=1)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InvalidInputError(f"waypoints must be finite; row {i} is {wp[i].tolist()}")
        times = wp[:, 2]
        if times[0] < self._t - _tol(self._t):
            raise InvalidInputError(
                f"waypoint times must not be before the vehicle's time {self._t:g}; row 0 has "
                f"t={times[0]:g}"
            )
        dec = np.flatnonzero(np.diff(times) < -_tol(float(np.max(np.abs(times)))))
        if dec.size:
            i = int(dec[0]) + 1
            raise InvalidInputError(
                f"waypoint times must be non-decreasing; row {i} (t={times[i]:g}) is before "
                f"row {i - 1} (t={times[i - 1]:g})"
            )
        if self.field is not None:
            inside = self.field.is_valid(wp[:, 0], wp[:, 1])
            if not np.all(inside):
                i = int(np.argmin(inside))
                raise OutOfDomainError(
                    f"waypoint row {i} ({wp[i, 0]:g}, {wp[i, 1]:g}) is outside the domain "
                    f"{self.field.bounds} of {self.field.name!r} or on land"
                )
            prev = np.array([self._x, self._y])
            for i, row in enumerate(wp):
                if not segment_is_valid(self.field, prev, row[:2], clearance=self.clearance):
                    raise OutOfDomainError(
                        f"the straight leg to waypoint row {i} ({row[0]:g}, {row[1]:g}) crosses "
                        f"land or leaves the domain of {self.field.name!r}"
                    )
                prev = row[:2]
        self._queue = [(float(r[0]), float(r[1]), float(r[2])) for r in wp]

    def measure_here(self, sensor: PointSensor) -> Sample:
        """Sample at the current position and time and record it (e.g. the sample at ``t0``).

        Args:
            sensor: The sensor to read.

        Returns:
            The recorded sample.

        Raises:
            OutOfDomainError: As :meth:`PointSensor.measure`.
        """
        sample = sensor.measure(self._x, self._y, self._t)
        self._samples.append(sample)
        return sample

    def run_until(self, t_end: float, sensor: PointSensor) -> list[Sample]:
        """Move along the queue until ``t_end`` (or the budget), sampling on the way.

        Args:
            t_end: Time to run to [time units]; clipped to ``budget.t_max``.
            sensor: Sensor read at every sampling instant in ``(t, t_end]``.

        Returns:
            The new samples, in time order (also appended to :attr:`samples`). Empty once the
            budget is exhausted.

        Raises:
            InvalidInputError: If ``t_end`` is not finite or lies before the current time.
        """
        te = float(t_end)
        if not math.isfinite(te):
            raise InvalidInputError(f"t_end must be finite, got {t_end!r}")
        if te < self._t - _tol(self._t):
            raise InvalidInputError(
                f"t_end={te:g} is before the vehicle's time {self._t:g}; time only runs forward"
            )
        new: list[Sample] = []
        if self._stopped:
            return new
        te = min(te, self.budget.t_max)
        while True:
            ts = self.next_sample_time
            if ts > te + _tol(te):
                break
            ts = min(ts, te)
            if not self._advance(ts):
                break
            sample = sensor.measure(self._x, self._y, ts)
            self._samples.append(sample)
            new.append(sample)
            self._next_k += 1
            if self._stopped:
                break
        if not self._stopped:
            self._advance(te)
        if self.budget.time_exhausted(self._t):
            self._stopped = True
        return new

    # Motion -----------------------------------------------------------------------------

    def _advance(self, tau: float) -> bool:
        """Move until time ``tau``; False if the distance budget stopped the vehicle first."""
        if self._stopped:
            return False
        while self._t < tau:
            if not self._queue:
                self._t = tau
                break
            wx, wy, wt = self._queue[0]
            dx, dy = wx - self._x, wy - self._y
            dist = math.hypot(dx, dy)
            if dist <= _tol(max(abs(wx), abs(wy))):
                if wt <= self._t:
                    self._x, self._y = wx, wy
                    self._queue.pop(0)
                    continue
                if wt <= tau:
                    self._x, self._y, self._t = wx, wy, wt
                    self._queue.pop(0)
                else:
                    self._t = tau
                continue
            time_left = wt - self._t
            on_schedule = time_left > 0 and dist / time_left <= self.max_speed
            speed = dist / time_left if on_schedule else self.max_speed
            t_arrive = wt if on_schedule else self._t + dist / speed
            remaining = self.budget.remaining_distance(self._path_length)
            if remaining < dist:
                # The budget runs out on this leg: stop where it does.
                t_stop = self._t + remaining / speed
                if t_stop < tau:
                    self._move(dx, dy, dist, remaining)
                    self._t = t_stop
                    self._path_length = self.budget.max_distance
                    self._stopped = True
                    return False
            if t_arrive <= tau:
                self._move(dx, dy, dist, dist)
                self._x, self._y, self._t = wx, wy, t_arrive
                self._queue.pop(0)
            else:
                self._move(dx, dy, dist, speed * (tau - self._t))
                self._t = tau
        if self.budget.distance_exhausted(self._path_length):
            self._stopped = True  # exactly at tau: the vehicle is still there to sample
        return True

    def _move(self, dx: float, dy: float, dist: float, along: float) -> None:
        """Move ``along`` [map units] in the direction ``(dx, dy)`` of length ``dist``."""
        frac = along / dist
        self._x += frac * dx
        self._y += frac * dy
        self._path_length += along

    def __repr__(self) -> str:
        """Position, time, path length and queue size."""
        return (
            f"Vehicle(x={self._x:.4g}, y={self._y:.4g}, t={self._t:.4g}, "
            f"path_length={self._path_length:.4g}, waypoints={len(self._queue)}, "
            f"exhausted={self._stopped})"
        )
