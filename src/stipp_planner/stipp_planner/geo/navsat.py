"""GPS fixes (``sensor_msgs/NavSatFix``) as positions in a datum's map frame.

A GPS receiver driver (``nmea_navsat_driver``, ``ublox``, ArduPilot's DDS interface, MAVROS)
publishes ``sensor_msgs/NavSatFix``: WGS-84 latitude and longitude [deg], altitude [m] and a
fix status. A fix without a position (``status.status == STATUS_NO_FIX``, -1, or a value below
``STATUS_UNKNOWN``) or with a non-finite latitude or longitude is no position and is rejected,
counted by reason. ``STATUS_UNKNOWN`` (-2, "not yet set", the Jazzy message's default) is what a
driver that never fills the status publishes (one written before Jazzy added the value, whose
default was 0, ``STATUS_FIX``): such a fix is used and counted as ``fixes_status_unknown``.
An accepted fix is projected by the :class:`~stipp_planner.geo.datum.Datum` and then goes
through the same pose rules as a ``PoseStamped`` (frame, domain, land, time order, jumps:
:mod:`stipp_planner.planning.pose_gate`). The altitude is not used (a planar survey) and may be
NaN, as the message allows.

Plain Python (no rclpy): the nodes pass the message's fields.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from stipp_planner.geo.datum import Datum

__all__ = ["FIX_REJECT_REASONS", "STATUS_NO_FIX", "STATUS_UNKNOWN", "FixConverter"]

#: ``sensor_msgs/NavSatStatus.STATUS_NO_FIX``: the receiver has no position.
STATUS_NO_FIX = -1
#: ``sensor_msgs/NavSatStatus.STATUS_UNKNOWN``: the status was not set (Jazzy's default).
STATUS_UNKNOWN = -2
#: Every reason a fix can be rejected for (counted as ``fix_rejected_<reason>``).
FIX_REJECT_REASONS: tuple[str, ...] = ("no_fix", "non_finite", "out_of_range")


@dataclass
class FixConverter:
    """Fixes to map positions, with counters by outcome.

    Attributes:
        datum: The map frame's origin.
        counts: ``fixes_accepted``, ``fixes_status_unknown`` (accepted, status not set) and
            ``fix_rejected_<reason>`` -> count.
    """

    datum: Datum
    counts: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        """Start every counter at zero, so diagnostics always list all reasons."""
        self.counts.setdefault("fixes_accepted", 0)
        self.counts.setdefault("fixes_status_unknown", 0)
        for reason in FIX_REJECT_REASONS:
            self.counts.setdefault(f"fix_rejected_{reason}", 0)

    def convert(self, status: int, latitude: float, longitude: float
                ) -> tuple[float, float] | tuple[str, str]:
        """One fix's position in the map frame, or why it has none.

        Args:
            status: ``NavSatFix.status.status`` (-2 unknown, -1 no fix, 0 fix, 1 SBAS, 2 GBAS).
            latitude: Latitude [deg].
            longitude: Longitude [deg].

        Returns:
            ``(x, y)`` [m] as floats, or ``(reason, detail)`` strings with ``reason`` from
            :data:`FIX_REJECT_REASONS` (the rejection is counted).
        """
        verdict = self._check(int(status), float(latitude), float(longitude))
        if verdict is not None:
            self.counts[f"fix_rejected_{verdict[0]}"] += 1
            return verdict
        x, y = self.datum.to_map(latitude, longitude)
        self.counts["fixes_accepted"] += 1
        if status == STATUS_UNKNOWN:
            self.counts["fixes_status_unknown"] += 1
        return float(x), float(y)

    @staticmethod
    def _check(status: int, lat: float, lon: float) -> tuple[str, str] | None:
        if status == STATUS_NO_FIX or status < STATUS_UNKNOWN:
            return "no_fix", (f"fix status {status} (STATUS_NO_FIX or below STATUS_UNKNOWN: the "
                              "receiver has no position)")
        if not (math.isfinite(lat) and math.isfinite(lon)):
            return "non_finite", f"fix at latitude {lat}, longitude {lon}"
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return "out_of_range", (f"fix at latitude {lat}, longitude {lon}: expected "
                                    "[-90, 90] and [-180, 180] deg")
        return None
