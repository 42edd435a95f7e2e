"""The BLAS thread count of a node process (the mapper's Cholesky factors and solves).

OpenBLAS starts one thread per core and spins them on every factorisation. On a robot's shared
computer (the planner, the drivers and the mapper on a few cores) those threads wait for each
other, and one factorisation of the bounded GP's rebuild at its cap (``gp/bounded.py``) held the
mapper's executor for seconds instead of a tenth of one (issue 25, item 3; the figures are in
``docs/reliability.md``, section 6). A node therefore pins its BLAS to ``blas_threads`` threads
(default 1) at runtime with ``threadpoolctl``, which works after numpy has loaded (the
environment variables ``OPENBLAS_NUM_THREADS`` and friends are read only when the library loads).

Plain Python (no rclpy).
"""

from __future__ import annotations

from threadpoolctl import threadpool_info, threadpool_limits

__all__ = ["blas_thread_counts", "limit_blas_threads"]


def limit_blas_threads(threads: int) -> list[int]:
    """Use at most ``threads`` BLAS threads in this process from now on.

    Args:
        threads: Threads per BLAS library, >= 1; 0 leaves the libraries' own choice.

    Returns:
        The thread count of each BLAS library loaded (after the change).
    """
    if threads > 0:
        threadpool_limits(limits=int(threads), user_api="blas")
    return blas_thread_counts()


def blas_thread_counts() -> list[int]:
    """The thread count of each BLAS library loaded in this process."""
    return [int(i["num_threads"]) for i in threadpool_info() if i.get("user_api") == "blas"]
