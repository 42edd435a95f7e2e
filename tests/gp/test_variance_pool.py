"""A grid-buffer pool shared by successive information models (a planner's replanning calls).

The second tree on a shared pool must take its node variances from the buffers the first tree
gave back (no new slabs), and give the same gains as a model with a pool of its own.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel, VariancePool
from stipp_planner.planning.iig_tree import TreeSettings, grow_tree

GRID = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=8, ny=6, nt=12)
HYPER = GPHyperparameters(30.0, 20.0)
PAST = np.array([[50.0, 40.0, 0.0], [90.0, 60.0, 5.0], [120.0, 100.0, 10.0]])


def _tree(model: InformationModel, seed: int):  # noqa: ANN202
    settings = TreeSettings(max_iterations=10**6, max_wall_time=1e6, variance_threshold=None,
                            pruning=False, max_nodes=150, batch_size=8)
    return grow_tree(model, (120.0, 100.0, 10.0), bounds=(0.0, 200.0, 0.0, 160.0), t_end=40.0,
                     rng=np.random.default_rng(seed), settings=settings)


@pytest.mark.skipif(not native.usable(), reason="the compiled kernel writes the pooled buffers")
def test_a_second_tree_reuses_the_first_trees_buffers() -> None:
    kernel = "compiled"
    pool = VariancePool(GRID.nt, GRID.n_spatial)
    first = InformationModel(HYPER, PAST, GRID, kernel=kernel, variance_pool=pool)
    tree = _tree(first, 0)
    assert tree.size == 150 and pool.allocated > 0
    allocated = pool.allocated
    del tree, first
    gc.collect()
    second = InformationModel(HYPER, PAST, GRID, kernel=kernel, variance_pool=pool)
    shared = _tree(second, 1)
    assert pool.allocated == allocated  # no fresh slab: the first tree's buffers came back
    own = InformationModel(HYPER, PAST, GRID, kernel=kernel)
    alone = _tree(own, 1)
    np.testing.assert_array_equal(shared.xyt, alone.xyt)
    np.testing.assert_array_equal(shared.information, alone.information)


def test_a_pool_of_another_grid_is_refused() -> None:
    with pytest.raises(InvalidInputError, match=r"variance_pool a VariancePool of the grid's "
                                                r"\(nt, ns\) = \(12, 48\), received one of "
                                                r"\(12, 47\)"):
        InformationModel(HYPER, PAST, GRID, variance_pool=VariancePool(12, 47))
    with pytest.raises(InvalidInputError, match="received dict"):
        InformationModel(HYPER, PAST, GRID, variance_pool={})  # type: ignore[arg-type]
