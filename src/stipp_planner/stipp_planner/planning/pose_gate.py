"""Admission of the vehicle's poses for the planner: frame, finiteness, domain, land, time, jumps.

Booth & Carpin, Sec. "Informative Planning": every replanning starts from the vehicle's current
position, so a pose that is in another frame, non-finite, outside the domain or on land,
stamped far from the node's clock (:mod:`~stipp_planner.planning.stamp_watch`), older than the
last one, or farther than the vehicle can have moved since it (speed limit plus a
tolerance) must not become the root of a plan. Three consistent jumped poses in a row are taken
as a re-localisation and accepted.

Plain Python (no rclpy): the ``planner`` node feeds it ``vehicle/pose`` and rebuilds it with
:meth:`PoseGate.rebuilt` when a parameter changes, keeping the last pose, the distance travelled
and the counters. Stamps are ROS time, so a change of ``mission_start`` cannot make the next pose
"older" than the last one.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from stipp_planner.planning.stamp_watch import near_clock, stamp_nanosec_problem

__all__ = ["POSE_REJECT_REASONS", "Pose", "PoseGate"]

_EPS = 1e-6
#: Every reason a pose can be rejected for (counted as ``pose_rejected_<reason>``).
POSE_REJECT_REASONS: tuple[str, ...] = ("wrong_frame_id", "invalid_stamp", "non_finite",
                                        "out_of_domain", "on_land", "stamp_far_from_clock",
                                        "stamp_in_future", "time_reversed", "jump")


@dataclass(frozen=True)
class Pose:
    """An accepted vehicle position: ``x``, ``y`` [map units] at ``stamp`` [s, ROS time]."""

    x: float
    y: float
    stamp: float


@dataclass
class PoseGate:
    """Admission rules for poses, with counters by outcome and the accepted track.

    Attributes:
        bounds: Survey domain ``(xmin, xmax, ymin, ymax)`` [map units].
        frame_id: Map frame every pose must be expressed in.
        max_speed: Vehicle speed limit [map units / s].
        jump_tolerance: Slack on the reachable distance [map units].
        is_valid: Optional ``(x, y) -> bool`` predicate, False on land.
        stamp_tolerance: A pose stamped more than this after the node's clock is rejected as
            ``stamp_in_future`` [s] (a pose an hour ahead would otherwise make every later
            pose ``time_reversed``).
        awaiting_start: While True (the first pose is to start the mission), a pose more than
            ``stamp_tolerance`` from the clock on either side is rejected as
            ``stamp_far_from_clock`` (:func:`~stipp_planner.planning.stamp_watch.near_clock`).
        counts: ``pose_rejected_<reason>`` -> count.
        last: The newest accepted pose.
        travelled: Distance between consecutive accepted poses, re-localisations excluded.
        relocalised: Whether the newest accepted pose was a re-localisation.
    """

    bounds: tuple[float, float, float, float]
    frame_id: str
    max_speed: float
    jump_tolerance: float
    is_valid: Callable[[float, float], bool] | None = None
    stamp_tolerance: float = math.inf
    awaiting_start: bool = False
    counts: Counter[str] = field(default_factory=Counter)
    last: Pose | None = None
    travelled: float = 0.0
    relocalised: bool = False
    _jumped: list[Pose] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        """Start every counter at zero, so diagnostics always list all reasons."""
        for reason in POSE_REJECT_REASONS:
            self.counts.setdefault(f"pose_rejected_{reason}", 0)

    def rebuilt(self, **settings: Any) -> PoseGate:
        """A gate with new settings (``bounds``, ``frame_id``, ...) and this one's state."""
        return dataclasses.replace(self, **settings)

    def admit(self, x: float, y: float, stamp: float, frame_id: str, now: float | None = None,
              nanosec: int = 0) -> tuple[str, str] | None:
        """Check a pose and, if admissible, make it the newest.

        Args:
            x: Position x [map units].
            y: Position y [map units].
            stamp: Time of the pose, ROS time [s].
            frame_id: Frame the position is expressed in.
            now: The node's clock, ROS time [s]; None when it is not running yet (simulated
                time before the first ``/clock``): then no stamp is judged against it.
            nanosec: The stamp's ``nanosec`` field (``[0, 1e9)`` or ``invalid_stamp``).

        Returns:
            ``(reason, detail)`` with ``reason`` from :data:`POSE_REJECT_REASONS`, or ``None``
            if the pose was accepted (then :attr:`relocalised` says whether it was a jump
            taken as a re-localisation).
        """
        verdict = self._check(x, y, stamp, frame_id, now, nanosec)
        if verdict is not None:
            self.counts[f"pose_rejected_{verdict[0]}"] += 1
            return verdict
        pose, last = Pose(float(x), float(y), float(stamp)), self.last
        if last is not None and not self.relocalised:
            self.travelled += math.hypot(pose.x - last.x, pose.y - last.y)
        self._jumped = []
        self.last = pose
        return None

    def _check(self, x: float, y: float, stamp: float, frame_id: str, now: float | None,
               nanosec: int) -> tuple[str, str] | None:
        self.relocalised = False
        b = self.bounds
        if frame_id != self.frame_id:
            return "wrong_frame_id", f"frame_id {frame_id!r}, expected {self.frame_id!r}"
        bad_stamp = stamp_nanosec_problem(nanosec)
        if bad_stamp is not None:
            return "invalid_stamp", bad_stamp
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(stamp)):
            return "non_finite", f"pose ({x}, {y}) at {stamp}"
        if not (b[0] <= x <= b[1] and b[2] <= y <= b[3]):
            return "out_of_domain", f"pose ({x:g}, {y:g}) outside the domain {list(b)}"
        if self.is_valid is not None and not self.is_valid(x, y):
            return "on_land", f"pose ({x:g}, {y:g}) is on land"
        if now is not None and self.awaiting_start and \
                not near_clock(stamp, now, self.stamp_tolerance):
            return ("stamp_far_from_clock",
                    f"pose stamped {stamp:.3f} s is {stamp - now:+.1f} s from this node's clock "
                    f"({now:.3f} s): it cannot start the mission")
        if now is not None and stamp > now + self.stamp_tolerance:
            return ("stamp_in_future",
                    f"pose stamped {stamp:.3f} s is {stamp - now:.1f} s after this node's clock")
        last = self.last
        if last is None:
            return None
        if stamp < last.stamp - _EPS:
            return ("time_reversed", f"pose stamped {stamp:.3f} s is older than the last one "
                                     f"({last.stamp:.3f} s)")
        pose = Pose(x, y, stamp)
        if self.reachable(last, pose):
            return None
        streak = self._jumped
        self._jumped = streak + [pose] if streak and self.reachable(streak[-1], pose) else [pose]
        if len(self._jumped) >= 3:
            self.relocalised = True
            return None
        jump = math.hypot(x - last.x, y - last.y)
        return "jump", (f"pose ({x:g}, {y:g}) is {jump:.1f} map units from the last one, "
                        f"{stamp - last.stamp:.3f} s after it")

    def reachable(self, a: Pose, b: Pose) -> bool:
        """Whether the vehicle can get from ``a`` to ``b`` (speed limit plus the tolerance)."""
        limit = self.max_speed * max(b.stamp - a.stamp, 0.0) + self.jump_tolerance
        return math.hypot(b.x - a.x, b.y - a.y) <= limit
