"""The Dask distributed engine: a suite's tasks on the workers of an existing Dask scheduler.

Dask distributed (https://distributed.dask.org) is a task scheduler in pure Python that
clusters and HPC batch systems run through ``dask-jobqueue`` (SLURM, PBS, SGE, LSF) or by hand
(``dask scheduler`` on one node, ``dask worker ADDRESS`` on the others). This module only
connects to a running scheduler as a client; it never starts one. Imported only for
``experiments run --engine dask``
(see :func:`stipp_planner.experiments.engine_factory.make_engine`).

Each task is pickled by reference to its function, so every worker must import the same
``stipp_planner`` (same clone, venv and colcon ``install/`` on each node, or one on a shared
filesystem; see docs/guide.md). The episodes' results come back to the driver, which writes the
CSV and the JSON details; nothing is written on the workers.

When a worker dies, the scheduler runs its tasks again on the others (up to its
``distributed.scheduler.allowed-failures``, 3 by default); an exception inside a task comes
back to the driver, which resubmits the task once.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterable
from typing import Any

import distributed

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.engines import Engine, Outcome, worker_init

__all__ = ["DaskEngine"]


def _on_worker(fn: Callable[..., Any], *args: Any) -> Any:
    # A worker process may run several tasks in threads: the engine, not torch, uses the cores.
    worker_init()
    return fn(*args)


class DaskEngine(Engine):
    """A client of a running Dask scheduler.

    Args:
        address: The scheduler's address, e.g. ``tcp://10.0.0.5:8786``.
        timeout: Seconds to wait for the connection.

    Raises:
        ConfigError: If the scheduler cannot be reached within ``timeout``.
    """

    name = "dask"

    def __init__(self, address: str, *, timeout: float = 30.0) -> None:
        try:
            self._client = distributed.Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                f"could not connect to the Dask scheduler at {address!r} within {timeout:g} s "
                f"({type(exc).__name__}: {exc}); start one with `dask scheduler` (see the "
                "docs/guide.md, 'Running a suite on a cluster')"
            ) from exc
        self.address = address
        self.workers = sum(self._client.nthreads().values())
        # Keys are global on a scheduler: another run's task of the same name must not be
        # taken for this one's.
        self._run = uuid.uuid4().hex[:12]
        self._futures: set[distributed.Future] = set()

    def submit(self, key: str, fn: Callable[..., Any], *args: Any) -> distributed.Future:
        """Submit ``fn(*args)`` to the cluster under the key ``KEY-RUNID``."""
        fut = self._client.submit(_on_worker, fn, *args, key=f"{key}-{self._run}", pure=False)
        self._futures.add(fut)
        return fut

    def wait(self, handles: Iterable[Any]) -> list[Outcome]:
        """Wait for the first finished futures; an error carries the worker's traceback."""
        with self._client.as_current():
            finished, _ = distributed.wait(list(handles), return_when="FIRST_COMPLETED")
        out = []
        for fut in finished:
            try:
                out.append(Outcome(fut, fut.result()))
            except Exception as exc:  # noqa: BLE001 - delivered to the driver, which logs it
                out.append(Outcome.failure(fut, exc))
            self._futures.discard(fut)
            fut.release()
        return out

    def close(self, *, abandon: bool = False) -> None:
        """Cancel this run's remaining tasks (``abandon``) and disconnect.

        The cluster stays up; a task a worker is running when it is cancelled runs to its end
        there and its result is dropped.
        """
        try:
            if abandon:
                self._client.cancel(list(self._futures), force=True)
        finally:
            self._client.close()
