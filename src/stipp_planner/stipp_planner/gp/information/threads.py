"""How the exact information gain runs in parallel (caller's intra-op threads or workers).

``workers=None`` (default): the spatial slices of the torch path run one after another in the
caller's thread, each operation on the caller's intra-op threads (``torch.set_num_threads``);
fastest on an idle machine. ``workers=k``: ``k`` single-threaded worker threads share the
slices (one synchronisation per call instead of one per operation), and the caller's intra-op
team is not used meanwhile (an idle OpenMP team spins and would compete with them); several
times faster than intra-op threads when other processes keep the cores busy, about 20-30%
slower on an idle machine (measured at m = 31,250, n = 100). The compiled kernel shares its
columns among ``workers`` (or the caller's torch threads) in one OpenMP team.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import TypeVar

import torch

__all__ = ["ThreadPolicy", "run_slices"]

_T = TypeVar("_T")

_POOL: tuple[int, int, ThreadPoolExecutor] | None = None
_POOL_LOCK = threading.Lock()


class ThreadPolicy:
    """The thread setting of one model, applied for the duration of each public call.

    Args:
        workers: ``None`` for the caller's intra-op threads, else the number of workers.
    """

    def __init__(self, workers: int | None) -> None:
        self.workers = workers
        #: Workers in effect inside :meth:`active` (1 outside, or without workers).
        self.n_workers = 1
        self._depth = 0

    def threads(self) -> int:
        """Threads the compiled kernel should use now."""
        return self.workers if self.workers is not None else torch.get_num_threads()

    @contextmanager
    def active(self) -> Iterator[None]:
        """Run the enclosed call under this policy (re-entrant)."""
        if self._depth or self.workers is None or self.workers < 2:
            self._depth += 1
            try:
                yield
            finally:
                self._depth -= 1
            return
        caller = torch.get_num_threads()
        self.n_workers = self.workers
        self._depth = 1
        if caller > 1:
            torch.set_num_threads(1)
        try:
            yield
        finally:
            self._depth = 0
            self.n_workers = 1
            if caller > 1:
                torch.set_num_threads(caller)


def _worker_init() -> None:
    # Each worker runs its torch ops (and MKL) on one thread: the slices are the parallelism.
    # torch initialises a thread's count lazily from a process-wide default (which the caller
    # restores afterwards): get_num_threads() does that initialisation now, with 1.
    torch.set_num_threads(1)
    torch.get_num_threads()


def _pool(workers: int) -> ThreadPoolExecutor:
    """A process-wide pool of single-threaded torch workers (rebuilt after a fork)."""
    global _POOL
    with _POOL_LOCK:
        pid = os.getpid()
        if _POOL is None or _POOL[0] != pid or _POOL[1] < workers:
            caller = torch.get_num_threads()
            pool = ThreadPoolExecutor(workers, "stipp-gp", initializer=_worker_init)
            barrier = threading.Barrier(workers)
            for f in [pool.submit(barrier.wait) for _ in range(workers)]:
                f.result()
            # torch.set_num_threads in a worker also sets the default of threads created later;
            # restore the caller's value (the workers keep theirs).
            torch.set_num_threads(caller)
            if _POOL is not None and _POOL[0] == pid:
                _POOL[2].shutdown(wait=False)
            _POOL = (pid, workers, pool)
        return _POOL[2]


def run_slices(job: Callable[[_T], None], spaces: Sequence[_T], workers: int) -> None:
    """Run ``job`` on every slice: inline for one worker, else slices shared among workers."""
    if workers == 1:
        for ws in spaces:
            job(ws)
        return

    def many(group: Sequence[_T]) -> None:
        for ws in group:
            job(ws)

    for f in [_pool(workers).submit(many, spaces[w::workers]) for w in range(workers)]:
        f.result()
