"""The variance cache (gp/information/cache.py): evicted nodes are recomputed exactly."""

from __future__ import annotations

import gc

import numpy as np
from information_cases import GRID, HYPERS, points

from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_variance


def test_evicted_and_released_nodes_are_recomputed_exactly() -> None:
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(24)
    past = points(rng, 15, (0.0, 30.0))
    per_node = (GRID.size + GRID.n_spatial) * 8
    model = InformationModel(hyper, past, GRID, cache_bytes=2 * per_node)
    state, planned = model.root(), []
    for depth in range(6):
        p = points(rng, 1, (30.0 + 5 * depth, 31.0 + 5 * depth))
        state = model.extend(state, p)[0]
        planned.append(p[0])
        assert model.cache_nbytes <= 2 * per_node
    assert model.n_cached == 2
    deep_parent = state.parent.parent  # evicted
    ref = dense_variance(hyper, np.vstack([past, planned[:4]]), GRID.points())
    np.testing.assert_allclose(model.variance(deep_parent).ravel(), ref, rtol=1e-10, atol=1e-14)
    cand = points(rng, 5, (55.0, 60.0))
    before = model.gains(state, cand)
    model.release(state)
    np.testing.assert_allclose(model.gains(state, cand), before, rtol=1e-12)
    children = model.extend(state, cand)
    n = model.n_cached
    del children
    gc.collect()
    assert model.n_cached < n
