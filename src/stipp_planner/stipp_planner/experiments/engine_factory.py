"""Choose the engine of a run: check its options, then build it (in-process, pool or Dask).

The one place that knows every engine of :mod:`stipp_planner.experiments.engines` and
:mod:`stipp_planner.experiments.dask_engine` (imported only when asked for: it loads
``distributed``), so neither engine module imports the other.
"""

from __future__ import annotations

from stipp_planner.errors import ConfigError
from stipp_planner.experiments.engines import (
    ENGINES,
    Engine,
    InlineEngine,
    ProcessPoolEngine,
    default_workers,
)

__all__ = ["check_engine_options", "make_engine"]


def check_engine_options(engine: str = "process", *, workers: int | None = None,
                         address: str | None = None) -> None:
    """Check the options of :func:`make_engine` without starting or connecting to anything.

    Raises:
        ConfigError: On an unknown engine, a non-positive ``workers``, an ``address`` without
            ``"dask"``, or ``workers`` or no ``address`` with it.
    """
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; expected one of {list(ENGINES)}")
    if engine == "dask":
        if workers is not None:
            raise ConfigError("workers is for the process engine; a Dask cluster runs as many "
                              "tasks at once as its workers have threads")
        if not address:
            raise ConfigError("engine 'dask' needs the scheduler's address, e.g. "
                              "--address tcp://127.0.0.1:8786")
        return
    if address is not None:
        raise ConfigError(f"address {address!r} is for engine 'dask'; the process engine runs "
                          "on this machine")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ConfigError(f"workers must be a positive integer, got {workers!r}")


def make_engine(engine: str = "process", *, workers: int | None = None,
                address: str | None = None) -> Engine:
    """The engine of a run.

    Args:
        engine: ``"process"`` (this machine) or ``"dask"`` (a Dask distributed cluster).
        workers: Process engine: worker processes, ``None`` for the available cores, 1 runs in
            this process. Not used with ``"dask"`` (the cluster has the workers it was started
            with).
        address: Dask scheduler address, e.g. ``tcp://10.0.0.5:8786`` (``"dask"`` only).

    Returns:
        The engine (close it, or use it as a context manager).

    Raises:
        ConfigError: On wrong options (:func:`check_engine_options`), ``"dask"`` without the
            ``distributed`` package, or a scheduler that cannot be reached.
    """
    check_engine_options(engine, workers=workers, address=address)
    if engine == "dask":
        try:
            from stipp_planner.experiments.dask_engine import DaskEngine
        except ImportError as exc:
            raise ConfigError(f"engine 'dask' needs the 'distributed' package ({exc}); it is in "
                              "requirements.lock: run tools/setup.sh") from exc
        return DaskEngine(str(address))
    n = default_workers() if workers is None else workers
    return InlineEngine() if n == 1 else ProcessPoolEngine(n)
