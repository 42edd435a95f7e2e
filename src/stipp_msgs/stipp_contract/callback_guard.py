"""The exception boundary of a node's callbacks: catch, log once per kind, count, keep serving.

rclpy lets an exception raised in a subscription, timer or service callback end ``spin`` and
with it the process: one unforeseen ``NotPSDError`` from GPyTorch, a ``RuntimeError`` of the
compiled gain kernel or a ``MemoryError`` and a vehicle loses its planner mid-mission. Every
stipp node wraps its callbacks in one :class:`CallbackGuard` (``stipp_planner.nodes.common``
re-exports it); the failures are published on ``/diagnostics`` by each node.

Plain Python (no rclpy import): the logger is passed in, so the class is testable without DDS.
It is part of the shared contract (:mod:`stipp_contract`), so field_sim uses it too.
"""

from __future__ import annotations

import functools
import time
import traceback
from collections import Counter
from collections.abc import Callable
from typing import Any

__all__ = ["CallbackGuard"]


class CallbackGuard:
    """The exception boundary of a node's callbacks (subscriptions, timers, services).

    rclpy lets an exception in a callback end ``spin`` and the process. Wrapped with
    :meth:`wrap` (or :meth:`service`), a callback that raises is logged with the exception's
    type, message and the line that raised it, once per (callback, exception type), then again
    at most every ``log_period`` seconds with the number of repeats; every failure is counted
    (:attr:`counts`, published on ``/diagnostics`` as ``callback_errors`` and
    ``callback_errors_<name>``). ``KeyboardInterrupt`` and ``SystemExit`` pass through.

    Args:
        logger: The node's logger (``node.get_logger()``).
        log_period: Least wall time between two log lines of one kind [s].
    """

    def __init__(self, logger: Any, log_period: float = 30.0) -> None:
        self._logger, self.log_period = logger, log_period
        self.counts: Counter[str] = Counter()
        self._last_log: dict[tuple[str, str], float] = {}
        self._unlogged: Counter[tuple[str, str]] = Counter()
        #: The longest any guarded callback held the executor so far [s] (wall time).
        self.longest = 0.0

    def record(self, name: str, exc: BaseException) -> None:
        """Count and (rate-limited) log a failure of callback ``name``."""
        self.counts["callback_errors"] += 1
        self.counts[f"callback_errors_{name}"] += 1
        key = (name, type(exc).__name__)
        now = time.monotonic()
        last = self._last_log.get(key)
        if last is not None and now - last < self.log_period:
            self._unlogged[key] += 1
            return
        self._last_log[key] = now
        frames = traceback.extract_tb(exc.__traceback__)
        where = f" at {frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno}" \
            if frames else ""
        repeats = self._unlogged.pop(key, 0)
        again = f" ({repeats} more since the last report)" if repeats else ""
        try:
            self._logger.error(f"callback {name!r} failed{again}: {type(exc).__name__}: {exc}"
                               f"{where}; the node keeps running")
        except Exception:  # noqa: BLE001 - a logger of a shut-down context must not re-raise
            pass

    def diagnostics(self) -> dict[str, int]:
        """The failure counters for ``/diagnostics`` (``callback_errors`` always present)."""
        return {"callback_errors": 0, **self.counts}

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` inside the boundary; a failed call returns ``None``."""
        @functools.wraps(fn)
        def guarded(*args: Any, **kwargs: Any) -> Any:
            tic = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # noqa: BLE001 - the point of a boundary
                self.record(name, exc)
                return None
            finally:
                self.longest = max(self.longest, time.perf_counter() - tic)

        return guarded

    def service(self, name: str, fn: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        """A service callback inside the boundary: a failed call answers with its error.

        The response (the callback's second argument) is returned with its ``error`` field,
        if it has one, set to the exception, so the client gets an answer and no timeout.
        """
        @functools.wraps(fn)
        def guarded(request: Any, response: Any) -> Any:
            try:
                return fn(request, response)
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # noqa: BLE001 - the point of a boundary
                self.record(name, exc)
                if hasattr(response, "error"):
                    response.error = f"internal error: {type(exc).__name__}: {exc}"
                return response

        return guarded
