"""Where a suite's episodes run: in this process, a local process pool, or a Dask cluster.

One small interface, :class:`Engine`, chosen once per run by
:func:`~stipp_planner.experiments.engine_factory.make_engine`; the driver
loop of :func:`stipp_planner.experiments.runner.run_suite` is the same for all of them (it
submits tasks, takes each result as it returns, writes its CSV row, and resubmits a failed task
once). The engines differ only in where a task runs:

* :class:`InlineEngine` (``workers=1``): each task runs in the calling process when the driver
  waits for it, one at a time, so every row is written as soon as its episode ends and Ctrl-C
  stops the run between or inside episodes.
* :class:`ProcessPoolEngine` (the default): a ``spawn`` process pool on this machine, one BLAS
  and torch thread per worker.
* :class:`~stipp_planner.experiments.dask_engine.DaskEngine` (``engine="dask"``): the workers
  of an existing Dask distributed scheduler. Its module is imported only when asked for.
"""

from __future__ import annotations

import abc
import concurrent.futures as cf
import multiprocessing
import os
import signal
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "ENGINES",
    "Engine",
    "InlineEngine",
    "Outcome",
    "ProcessPoolEngine",
    "default_workers",
    "worker_init",
]

#: Engine names accepted by ``engine_factory.make_engine`` (``experiments run --engine``).
ENGINES: tuple[str, ...] = ("process", "dask")

#: Thread variables set to 1 in pool workers: the pool, not the libraries, uses the cores.
THREAD_VARS: tuple[str, ...] = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@dataclass(frozen=True)
class Outcome:
    """A finished task.

    Attributes:
        handle: What :meth:`Engine.submit` returned for it.
        value: Its return value (``None`` if it raised).
        error: ``"ExceptionType: message"`` if it raised, else ``None``.
        traceback: The formatted traceback if it raised (the worker's, where the engine keeps
            it), else ``""``.
    """

    handle: Any
    value: Any = None
    error: str | None = None
    traceback: str = ""

    @classmethod
    def failure(cls, handle: Any, exc: BaseException) -> Outcome:
        """The outcome of a task that raised ``exc``."""
        return cls(handle, None, f"{type(exc).__name__}: {exc}",
                   "".join(traceback.format_exception(exc)))


def worker_init() -> None:
    """One torch thread in a worker (the engine, not the libraries, uses the cores)."""
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


def _pool_worker_init() -> None:
    # Ctrl-C in a terminal reaches the whole process group: only the driver acts on it (it
    # ends the workers), so a worker does not die mid-task with a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    worker_init()


class Engine(abc.ABC):
    """Runs tasks ``fn(*args)`` somewhere and hands back each result as it finishes.

    Attributes:
        name: Engine name (one of :data:`ENGINES`).
        workers: Tasks it runs at once (for the run's record).
    """

    name: str
    workers: int

    @abc.abstractmethod
    def submit(self, key: str, fn: Callable[..., Any], *args: Any) -> Any:
        """Queue ``fn(*args)``; ``key`` names the task (unique per run). Returns a handle."""

    @abc.abstractmethod
    def wait(self, handles: Iterable[Any]) -> list[Outcome]:
        """Block until at least one of ``handles`` has finished; return the finished ones."""

    @abc.abstractmethod
    def close(self, *, abandon: bool = False) -> None:
        """Release the engine; with ``abandon``, cancel queued tasks and end running ones."""

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        self.close(abandon=exc_type is not None)


class InlineEngine(Engine):
    """Runs each task in the calling process, when the driver waits for it (``workers=1``)."""

    name = "process"
    workers = 1

    def __init__(self) -> None:
        self._queued: dict[str, tuple[Callable[..., Any], tuple[Any, ...]]] = {}

    def submit(self, key: str, fn: Callable[..., Any], *args: Any) -> str:
        """Queue the task; it runs in :meth:`wait`."""
        self._queued[key] = (fn, args)
        return key

    def wait(self, handles: Iterable[Any]) -> list[Outcome]:
        """Run the earliest queued task among ``handles`` and return its outcome."""
        wanted = set(handles)
        key = next(k for k in self._queued if k in wanted)
        fn, args = self._queued.pop(key)
        try:
            return [Outcome(key, fn(*args))]
        except Exception as exc:  # noqa: BLE001 - delivered to the driver, which logs it
            return [Outcome.failure(key, exc)]

    def close(self, *, abandon: bool = False) -> None:
        """Forget queued tasks."""
        self._queued.clear()


class ProcessPoolEngine(Engine):
    """A ``spawn`` process pool on this machine.

    Args:
        workers: Worker processes (>= 1).
    """

    name = "process"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._saved_env = {k: os.environ.get(k) for k in THREAD_VARS}
        for k in THREAD_VARS:
            os.environ.setdefault(k, "1")  # inherited by the spawned workers
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_pool_worker_init)

    def submit(self, key: str, fn: Callable[..., Any], *args: Any) -> cf.Future:
        """Submit to the pool."""
        return self._pool.submit(fn, *args)

    def wait(self, handles: Iterable[Any]) -> list[Outcome]:
        """Wait for the first finished futures.

        Raises:
            concurrent.futures.process.BrokenProcessPool: If a worker process died (the pool
                cannot run anything after that).
        """
        finished, _ = cf.wait(list(handles), return_when=cf.FIRST_COMPLETED)
        out = []
        for fut in finished:
            try:
                out.append(Outcome(fut, fut.result()))
            except cf.process.BrokenProcessPool:
                raise
            except Exception as exc:  # noqa: BLE001 - delivered to the driver, which logs it
                out.append(Outcome.failure(fut, exc))
        return out

    def close(self, *, abandon: bool = False) -> None:
        """Shut the pool down; with ``abandon``, end the workers now (their tasks are lost)."""
        try:
            if abandon:
                # CPython 3.11 has no public way to end a pool's workers (3.14 adds
                # terminate_workers()); without it shutdown waits for every running task.
                procs = list((getattr(self._pool, "_processes", None) or {}).values())
                self._pool.shutdown(wait=False, cancel_futures=True)
                for p in procs:
                    p.terminate()
                for p in procs:
                    p.join(10.0)
            else:
                self._pool.shutdown(wait=True, cancel_futures=True)
        finally:
            for k, v in self._saved_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
