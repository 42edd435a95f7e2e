"""Pin the BLAS thread count from a benchmark's ``--threads N`` before numpy or torch loads.

BLAS reads ``OMP_NUM_THREADS`` and friends once, when it loads, so a benchmark imports this
module and calls :func:`pin_blas_threads` before anything that imports numpy.
"""

from __future__ import annotations

import os


def threads_from_argv(argv: list[str]) -> int:
    """The value of ``--threads N`` / ``--threads=N`` in ``argv``; 1 when absent."""
    for i, a in enumerate(argv):
        if a == "--threads" and i + 1 < len(argv):
            return int(argv[i + 1])
        if a.startswith("--threads="):
            return int(a.split("=", 1)[1])
    return 1


def pin_blas_threads(argv: list[str]) -> int:
    """Set the BLAS thread variables to ``--threads`` of ``argv``; returns that count."""
    n = threads_from_argv(argv)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(n)
    return n
