"""Scoring a resumable search's candidates in turn, a few at once, until its time is up.

The calibration searches (:mod:`~stipp_planner.experiments.world_calibration`,
:mod:`~stipp_planner.experiments.planner_calibration`) score their candidates in order, keep
at most ``workers`` in flight (one: in this process), start none once their wall-time budget
is spent, and record each result as soon as it returns, so an interrupted search loses only
what was in flight.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

from stipp_planner.experiments.engines import worker_init

__all__ = ["score_in_turn"]


def score_in_turn(todo: Sequence[Any], score: Callable[..., dict[str, Any]],
                  extra: tuple[Any, ...], *, workers: int,
                  out_of_time: Callable[[], bool]) -> Iterator[tuple[Any, dict[str, Any]]]:
    """Yield ``(candidate, score(candidate, *extra))`` for ``todo``, each as it finishes.

    Args:
        todo: Candidates, in the order they are started.
        score: Scoring function (picklable, for the worker processes).
        extra: Further arguments of ``score``.
        workers: Candidates in flight at once; more than one runs them in worker processes.
        out_of_time: Whether the budget is spent: no candidate is started after it says so,
            and the ones in flight still finish.
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    pool = ProcessPoolExecutor(workers, initializer=worker_init) if (
        workers > 1 and todo) else None
    try:
        pending = list(todo)
        running: dict[Any, Any] = {}
        while pending or running:
            stop = out_of_time()
            while pending and not stop and len(running) < max(1, workers):
                cand = pending.pop(0)
                running[cand if pool is None else pool.submit(score, cand, *extra)] = cand
            if not running:
                break
            if pool is None:
                cand = running.pop(next(iter(running)))
                yield cand, score(cand, *extra)
            else:
                finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                yield from [(running.pop(f), f.result()) for f in finished]
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
