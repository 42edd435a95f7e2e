"""Sliced grids and worker threads (gp/information/threads.py) vs the dense reference."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from information_cases import HYPERS, points

from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain, dense_variance


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("threads,workers", [(1, None), (2, None), (1, 2), (2, 2)])
def test_sliced_grid_and_worker_threads_match_dense(
    threads: int, workers: int | None, kernel: str
) -> None:
    # 18 x 20 = 360 spatial cells: two slices of the grid even on one thread; with workers=2
    # each slice runs on a worker thread. Odd batch counts exercise the padding.
    grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=20, ny=18, nt=7)
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(27)
    past = points(rng, 12, (0.0, 30.0))
    cand = points(rng, 7, (30.0, 60.0))
    pts = grid.points()
    caller = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        model = InformationModel(hyper, past, grid, candidate_batch=3, workers=workers,
                                 kernel=kernel)
        ref = [dense_information_gain(hyper, past, c[None, :], pts) for c in cand]
        np.testing.assert_allclose(model.gains(model.root(), cand), ref, rtol=1e-10)
        child = model.extend(model.root(), cand)[4]
        grand = model.extend(child, cand[:1])[0]
        v = dense_variance(hyper, np.vstack([past, cand[4], cand[0]]), pts)
        np.testing.assert_allclose(model.variance(grand).ravel(), v, rtol=1e-10, atol=1e-14)
        model.release(child)
        v_child = dense_variance(hyper, np.vstack([past, cand[4]]), pts)
        np.testing.assert_allclose(model.variance(child).ravel(), v_child, rtol=1e-10,
                                   atol=1e-14)
        assert torch.get_num_threads() == threads  # the caller's count is left as it was
    finally:
        torch.set_num_threads(caller)
