"""When the planner's survey time 0 is: the parameter, 0 on simulated time, or the first pose.

``docs/graph.md`` ("Time"): the replanning instants ``t_k = k * replanning_interval`` are survey
time, ROS time minus the mission start. ``mission_start >= 0`` sets it; a negative one means 0
under ``use_sim_time`` (the simulator's clock starts at the mission) and otherwise the stamp of
the first pose the planner accepts (a wall-clock robot). Setting the parameter negative again
on a wall-clock robot re-arms it: the next pose starts the mission.

Pure (no rclpy).
"""

from __future__ import annotations

__all__ = ["MissionStart"]


class MissionStart:
    """The mission start of the planner node [s, ROS time] (module docstring).

    Args:
        param: The ``mission_start`` parameter [s]; negative: unset.
        sim_time: ``use_sim_time``.
    """

    def __init__(self, param: float, sim_time: bool) -> None:
        self.param = param
        self.sim_time = sim_time
        self._first_pose: float | None = None

    @property
    def value(self) -> float | None:
        """ROS time of survey time 0 [s], or None until the first pose fixes it."""
        if self.param >= 0:
            return float(self.param)
        if self.sim_time:
            return 0.0
        return self._first_pose

    @property
    def start(self) -> float:
        """:attr:`value`, 0 while it is unset [s]."""
        value = self.value
        return value if value is not None else 0.0

    def survey_time(self, stamp: float) -> float:
        """Survey time [s] of a ROS time ``stamp`` [s]."""
        return stamp - self.start

    def first_pose(self, stamp: float) -> bool:
        """A pose stamped ``stamp`` [s] was accepted; whether it started the mission."""
        if self.value is not None:
            return False
        self._first_pose = stamp
        return True

    def update(self, param: float, sim_time: bool) -> bool:
        """New parameter values; whether the mission start was re-armed (the next pose sets it).

        Args:
            param: The ``mission_start`` parameter [s].
            sim_time: ``use_sim_time``.
        """
        rearmed = param < 0 <= self.param and not sim_time
        if rearmed:
            self._first_pose = None
        self.param, self.sim_time = param, sim_time
        return rearmed
