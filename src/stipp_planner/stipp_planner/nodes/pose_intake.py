"""The planner's intake of ``vehicle/pose``: watched against the clock, gated, logged.

Booth & Carpin, Sec. "Informative Planning": every replanning starts from the vehicle's current
position. Each pose is first seen by the :class:`~stipp_planner.planning.stamp_watch.StampWatch`
(a pose source whose stamps do not follow the node's clock is reported on ``/diagnostics``),
then admitted or rejected by the :class:`~stipp_planner.planning.pose_gate.PoseGate` (frame,
finiteness, domain, land, time, jumps; counted by reason); a rejection and a re-localisation
(three consistent jumped poses) are logged. Until the mission has started (``mission_start``
negative on a wall-clock robot) the gate asks the stamp to be near the clock, so only a live
pose can start it.

No rclpy: the node hands in the message (``geometry_msgs/PoseStamped``), its clock reading and
its logger; the node then starts the mission from the first accepted pose.
"""

from __future__ import annotations

from typing import Any

from stipp_planner.planning.pose_gate import PoseGate
from stipp_planner.planning.stamp_watch import StampWatch

__all__ = ["admit_pose"]


def admit_pose(gate: PoseGate, watch: StampWatch, msg: Any, now: float | None,
               awaiting_start: bool, logger: Any) -> float | None:
    """Admit one ``geometry_msgs/PoseStamped``.

    Args:
        gate: The planner's pose gate (the newest pose and the counts are kept there).
        watch: The pose stamps' watch against the clock.
        msg: The pose message.
        now: ROS time [s], or None while a simulated clock is unset.
        awaiting_start: Whether the mission start is still to be set from a pose.
        logger: Where a rejection (rate-limited) and a re-localisation are logged.

    Returns:
        The pose's stamp [s, ROS time] if it was accepted, else None.
    """
    x, y = msg.pose.position.x, msg.pose.position.y
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9  # as ros_io.stamp_to_seconds
    if now is not None:
        watch.seen(stamp, now)
    gate.awaiting_start = awaiting_start
    verdict = gate.admit(x, y, stamp, msg.header.frame_id, now, msg.header.stamp.nanosec)
    if verdict is not None:
        logger.warn(f"rejected pose ({verdict[0]}): {verdict[1]}", throttle_duration_sec=5.0)
        return None
    if gate.relocalised:
        logger.warn(f"accepting the vehicle at ({x:g}, {y:g}) after 3 consistent poses away "
                    "from the last one (re-localisation?)")
    return stamp
