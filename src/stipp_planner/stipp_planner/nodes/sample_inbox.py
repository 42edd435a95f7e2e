"""The mapper's inbox: samples received and not yet admitted, and batches not yet decoded.

The mapper's subscription callbacks only queue (``nodes/mapper_node.py``): a sample with its
arrival time [s, monotonic], a ``sample_batches`` message still serialized. Every update the
node decodes the batches (:meth:`SampleInbox.unpack`, a malformed one is counted and reported)
within a time budget and admits at most a bounded number of samples (:meth:`SampleInbox.take`),
so one huge burst is spread across updates and the timers keep running: batches left over are
decoded in later updates, and an update whose decoding used its budget admits fewer
(:attr:`SampleInbox.unpack_seconds`; a 100,000-sample batch takes about 0.5 s to decode here).
``received`` counts every sample put in, for the ``/diagnostics`` balance
(received = accepted + rejections + held + inbox).

Pure (no rclpy): the node passes the decoder.
"""

from __future__ import annotations

import time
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
        self.unpack_seconds = 0.0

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

    def unpack(self, decode: Callable[[bytes], list[Any]],
               budget_s: float = float("inf")) -> list[InvalidInputError]:
        """Decode queued batches into the inbox, oldest first, until ``budget_s`` is spent.

        Args:
            decode: Serialized batch -> its samples; raises :class:`InvalidInputError` on a
                malformed one.
            budget_s: Wall time [s] after which no further batch is started (the one under
                way is finished: a batch decodes whole or not at all; at least one is decoded
                per call); the rest stay queued. The time taken is :attr:`unpack_seconds`.

        Returns:
            The problem of each batch that could not be decoded (counted in ``bad_batches``).
        """
        start = time.perf_counter()
        problems = []
        while self._batches:
            raw, arrived = self._batches.pop(0)
            try:
                self.put(decode(raw), arrived)
            except InvalidInputError as exc:
                self.bad_batches += 1
                problems.append(exc)
            if time.perf_counter() - start >= budget_s:
                break
        self.unpack_seconds = time.perf_counter() - start
        return problems

    def take(self, limit: int) -> list[tuple[Any, float]]:
        """The oldest ``limit`` samples with their arrival times, removed from the inbox."""
        out, self._samples = self._samples[:limit], self._samples[limit:]
        return out
