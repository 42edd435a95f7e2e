"""Pending observations (other vehicles' planned samples) in the information model.

A GP's variance does not depend on observed values, so pending points are past inputs without
values; the gains must equal the dense float64 reference conditioned on samples + pending.
"""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain, dense_variance

GRID = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=8, ny=6, nt=12)
HYPER = GPHyperparameters(30.0, 20.0)


def _points(rng: np.random.Generator, n: int, t: tuple[float, float]) -> np.ndarray:
    return np.column_stack([rng.uniform(0, 200, n), rng.uniform(0, 160, n),
                            rng.uniform(*t, n)])


@pytest.mark.parametrize("kernel", ["auto", "torch"])
def test_gain_with_pending_equals_dense_reference(kernel: str) -> None:
    rng = np.random.default_rng(17)
    past = _points(rng, 12, (0.0, 20.0))
    pending = _points(rng, 5, (20.0, 40.0))
    cand = _points(rng, 9, (20.0, 40.0))
    pts = GRID.points()
    model = InformationModel(HYPER, past, GRID, pending_X=pending, kernel=kernel)
    np.testing.assert_array_equal(model.pending_X, pending)
    both = np.vstack([past, pending])
    v0 = dense_variance(HYPER, both, pts)
    assert model.root_mean_variance == pytest.approx(v0.mean(), rel=1e-11)
    ref = [dense_information_gain(HYPER, both, c[None, :], pts) for c in cand]
    np.testing.assert_allclose(model.gains(model.root(), cand), ref, rtol=1e-10)
    # A branch of two planned points on top of the pending ones.
    child = model.extend(model.root(), cand[:1])[0]
    np.testing.assert_allclose([g.gain for g in model.extend(child, cand[1:3])],
                               [dense_information_gain(HYPER, both, np.vstack([cand[0], c]), pts)
                                for c in cand[1:3]], rtol=1e-10)


def test_pending_points_reduce_the_gain_where_they_lie() -> None:
    rng = np.random.default_rng(3)
    past = _points(rng, 8, (0.0, 10.0))
    here = np.array([[100.0, 80.0, 30.0]])
    far = np.array([[20.0, 20.0, 30.0]])
    alone = InformationModel(HYPER, past, GRID)
    shared = InformationModel(HYPER, past, GRID, pending_X=here + [[3.0, 0.0, 0.0]])
    g_alone = alone.gains(alone.root(), np.vstack([here, far]))
    g_shared = shared.gains(shared.root(), np.vstack([here, far]))
    assert g_shared[0] < 0.2 * g_alone[0]  # another vehicle samples 3 units away
    assert g_shared[1] == pytest.approx(g_alone[1], rel=0.05)  # far away: nearly unchanged


def test_no_pending_is_the_same_model() -> None:
    past = _points(np.random.default_rng(5), 10, (0.0, 30.0))
    cand = _points(np.random.default_rng(6), 4, (30.0, 40.0))
    a = InformationModel(HYPER, past, GRID)
    b = InformationModel(HYPER, past, GRID, pending_X=np.zeros((0, 3)))
    np.testing.assert_array_equal(a.gains(a.root(), cand), b.gains(b.root(), cand))


def test_malformed_pending_is_rejected() -> None:
    with pytest.raises(InvalidInputError, match="pending_X"):
        InformationModel(HYPER, np.zeros((0, 3)), GRID, pending_X=np.array([[1.0, np.nan, 2.0]]))
