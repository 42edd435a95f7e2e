"""A node's BLAS thread count (``stipp_planner.nodes.blas_threads``)."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from stipp_planner.nodes.blas_threads import blas_thread_counts, limit_blas_threads


def test_limit_blas_threads_pins_every_blas_and_zero_leaves_it() -> None:
    np.linalg.cholesky(np.eye(4))  # the BLAS is loaded
    before = blas_thread_counts()
    assert before, "numpy's BLAS should be visible to threadpoolctl"
    try:
        assert limit_blas_threads(1) == [1] * len(before)
        assert limit_blas_threads(0) == [1] * len(before)  # 0: unchanged
    finally:
        threadpool_limits(limits=max(before), user_api="blas")
    assert blas_thread_counts() == before
