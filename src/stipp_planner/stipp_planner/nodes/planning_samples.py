"""The planner node's samples: ordered by time and vehicle, trimmed to what a plan uses.

Booth & Carpin, Algorithm 1: each replanning conditions the tree on the samples so far. The
planner node keeps them in ROS time, sorted by ``(stamp, vehicle)`` whichever path brought
them (its ``samples``, a fleet's other vehicles' ``samples``, the mapper's ``training_set``)
and in whichever order, so a fleet's list is the headless fleet's (time order, vehicle order
within an instant). Once it holds ``2 * max_planning_samples`` it keeps the newest
``max_planning_samples`` by the rule a plan uses (:func:`~stipp_planner.planning.sample_window.
planning_samples`), so memory stays bounded on long missions.

Pure (no rclpy): the node admits a sample through its gate and stores it here
(:func:`admit_sample`).
"""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np

from stipp_planner.nodes.common import SampleGate
from stipp_planner.planning.sample_window import planning_samples

__all__ = ["MAX_RECOVERED_KEYS", "PlanningSamples", "SampleKey", "admit_sample", "sample_key"]

#: A sample's identity: (stamp [ns], x, y, sensor_id).
SampleKey = tuple[int, float, float, str]
#: Most keys remembered of samples the training_set brought before the samples topic did.
MAX_RECOVERED_KEYS = 1_000_000


def sample_key(msg: Any) -> SampleKey:
    """The identity of a ``stipp_msgs/Sample``: (stamp [ns], x, y, sensor_id)."""
    stamp = msg.header.stamp
    return (stamp.sec * 1_000_000_000 + stamp.nanosec, float(msg.x), float(msg.y),
            str(msg.sensor_id))


class PlanningSamples:
    """Samples ``(x, y, stamp)`` and values in ``(stamp, vehicle)`` order (module docstring).

    Attributes:
        trimmed: Samples dropped by trimming so far.
        recovered: Samples the mapper's ``training_set`` brought first.
    """

    def __init__(self) -> None:
        self._X: list[tuple[float, float, float]] = []  # noqa: N815 - the GP's inputs
        self._y: list[float] = []
        self._order: list[tuple[float, int]] = []
        self._keys: set[SampleKey] = set()
        self._recovered_keys: set[SampleKey] = set()
        self.trimmed = 0
        self.recovered = 0

    def __len__(self) -> int:
        return len(self._y)

    def knows(self, key: SampleKey) -> bool:
        """Whether a sample of this identity was stored."""
        return key in self._keys

    def add(self, key: SampleKey, x: float, y: float, stamp: float, value: float,
            vehicle: int, cap: int, unknown_rank: int) -> int:
        """Store an admitted sample in its place; trim to ``cap`` once there are ``2 * cap``.

        Args:
            key: Its identity (:func:`sample_key`).
            x: Position [map units].
            y: Position [map units].
            stamp: ROS time [s].
            value: Measured value [field units].
            vehicle: Its vehicle's rank in the fleet (0 for a single vehicle).
            cap: ``max_planning_samples``.
            unknown_rank: The rank of a sample whose vehicle is unknown (after the known ones).

        Returns:
            How many samples this call dropped by trimming (0 if it did not trim).
        """
        self._keys.add(key)
        order = (stamp, vehicle)
        i = bisect.bisect_right(self._order, order) \
            if self._order and order < self._order[-1] else len(self._order)
        self._X.insert(i, (x, y, stamp))
        self._y.insert(i, value)
        self._order.insert(i, order)
        if len(self._y) < 2 * cap:
            return 0
        # A plan uses at most the newest `cap` (planning.sample_window): keep only those,
        # chosen by the same rule, once per `cap` samples.
        X, kept_y = planning_samples(np.asarray(self._X, dtype=float),  # noqa: N806
                                     np.asarray(self._y, dtype=float), cap)
        dropped = len(self._y) - cap
        self.trimmed += dropped
        rank = {(*row, v): r for row, v, (_, r) in zip(self._X, self._y, self._order,
                                                        strict=True)}
        self._X = [tuple(row) for row in X.tolist()]
        self._y = kept_y.tolist()
        self._order = [(row[2], rank.get((*row, v), unknown_rank))
                       for row, v in zip(self._X, self._y, strict=True)]
        return dropped

    def note_recovered(self, key: SampleKey) -> None:
        """A sample the ``training_set`` brought: its later arrival on ``samples`` is no news."""
        self.recovered += 1
        if len(self._recovered_keys) < MAX_RECOVERED_KEYS:
            self._recovered_keys.add(key)

    def take_recovered(self, key: SampleKey) -> bool:
        """Whether the ``training_set`` brought this sample first (forgotten once asked)."""
        if key in self._recovered_keys:
            self._recovered_keys.discard(key)
            return True
        return False

    def arrays(self, mission_start: float) -> tuple[np.ndarray, np.ndarray]:
        """``X`` (n x 3: x, y, survey time [s]) and values (n,), in order."""
        X = np.asarray(self._X, dtype=float).reshape(-1, 3).copy()  # noqa: N806
        X[:, 2] -= mission_start
        return X, np.asarray(self._y, dtype=float)


def admit_sample(gate: SampleGate, samples: PlanningSamples, msg: Any, key: SampleKey,
                 vehicle: int, now: float, cap: int, unknown_rank: int,
                 logger: Any) -> float | None:
    """Admit one ``stipp_msgs/Sample`` through ``gate`` into ``samples``.

    Samples never move the planner's mission (poses do), and a restarted planner takes the
    mapper's older ``training_set`` before its first pose: the gate is not awaiting a start.

    Args:
        gate: The planner's sample gate (counts by outcome).
        samples: The planner's store.
        msg: The sample.
        key: Its identity (:func:`sample_key`).
        vehicle: Its vehicle's rank in the fleet (0 for a single vehicle).
        now: ROS time [s].
        cap: ``max_planning_samples``.
        unknown_rank: The rank of a sample whose vehicle is unknown.
        logger: Where a rejection and a trim are logged (rate-limited).

    Returns:
        Its stamp [s, ROS time] if it was admitted, else None.
    """
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9  # as ros_io.stamp_to_seconds
    verdict = gate.admit(msg.x, msg.y, stamp, msg.value, msg.noise_variance,
                         msg.header.frame_id, now, msg.header.stamp.nanosec)
    if verdict is not None:
        logger.warn(f"rejected sample ({verdict[0]}): {verdict[1]}", throttle_duration_sec=5.0)
        return None
    if samples.add(key, msg.x, msg.y, stamp, msg.value, vehicle, cap, unknown_rank):
        logger.info(f"kept the newest {cap} samples for planning ({samples.trimmed} older ones "
                    "dropped so far; max_planning_samples)", throttle_duration_sec=60.0)
    return stamp
