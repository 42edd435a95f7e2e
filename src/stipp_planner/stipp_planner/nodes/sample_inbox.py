"""The mapper's inbox: samples received and not yet admitted, and batches not yet decoded.

The mapper's subscription callbacks only queue (``nodes/mapper_node.py``): a sample with its
arrival time [s, monotonic], a ``sample_batches`` message still serialized. Every update the
node decodes the batches (:meth:`SampleInbox.unpack`, a malformed one is counted and reported)
and admits at most a bounded number of samples (:meth:`SampleInbox.take`), so one huge burst
is spread across updates and the timers keep running. ``received`` counts every sample put in,
for the ``/diagnostics`` balance (received = accepted + rejections + held + inbox).

Pure (no rclpy): the node passes the decoder.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from stipp_planner.errors import InvalidInputError

__all__ = ["SampleInbox"]


class SampleInbox:
    """Received samples with their arrival times, and serialized batches (module docstring).

    Attributes:
        received: Samples put in so far (single and decoded from batches).
        bad_batches: Batches that could not be decoded.
    """

    def __init__(self) -> None:
        self._samples: list[tuple[Any, float]] = []
        self._batches: list[tuple[bytes, float]] = []
        self.received = 0
        self.bad_batches = 0

    def __len__(self) -> int:
        return len(self._samples)

    @property
    def batches_queued(self) -> int:
        """Batches waiting to be decoded."""
        return len(self._batches)

    def put(self, msgs: Iterable[Any], arrived: float) -> None:
        """Samples that arrived at ``arrived`` [s, monotonic], in order."""
        before = len(self._samples)
        self._samples.extend((m, arrived) for m in msgs)
        self.received += len(self._samples) - before

    def put_batch(self, raw: bytes, arrived: float) -> None:
        """A serialized ``stipp_msgs/SampleArray`` that arrived at ``arrived`` [s, monotonic]."""
        self._batches.append((raw, arrived))

    def unpack(self, decode: Callable[[bytes], list[Any]]) -> list[InvalidInputError]:
        """Decode the queued batches into the inbox.

        Args:
            decode: Serialized batch -> its samples; raises :class:`InvalidInputError` on a
                malformed one.

        Returns:
            The problem of each batch that could not be decoded (counted in ``bad_batches``).
        """
        batches, self._batches = self._batches, []
        problems = []
        for raw, arrived in batches:
            try:
                samples = decode(raw)
            except InvalidInputError as exc:
                self.bad_batches += 1
                problems.append(exc)
                continue
            self.put(samples, arrived)
        return problems

    def take(self, limit: int) -> list[tuple[Any, float]]:
        """The oldest ``limit`` samples with their arrival times, removed from the inbox."""
        out, self._samples = self._samples[:limit], self._samples[limit:]
        return out
