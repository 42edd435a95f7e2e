"""Batches of candidates (gp/information/batch.py): the gains of one at a time."""

from __future__ import annotations

import numpy as np
import pytest
from information_cases import GRID, HYPERS, points

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_variance


def test_batched_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(23)
    past = points(rng, 25, (0.0, 30.0))
    cand = points(rng, 13, (20.0, 60.0))
    a = InformationModel(HYPERS["m32-rbf"], past, GRID, candidate_batch=16)
    b = InformationModel(HYPERS["m32-rbf"], past, GRID, candidate_batch=1, kernel="torch")
    ga = a.gains(a.root(), cand)
    gb = np.array([b.gains(b.root(), c[None, :])[0] for c in cand])
    np.testing.assert_allclose(ga, gb, rtol=1e-12)


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", ["m32-rbf", "m12-mat", "iig"])
def test_batch_across_parents_equals_one_at_a_time(name: str, kernel: str) -> None:
    # Algorithm 1 batched across parents of different depths (the planning tree's form):
    # the same gains, variances and mean variances as one candidate per call.
    hyper = HYPERS[name]
    rng = np.random.default_rng(31)
    past = points(rng, 18, (0.0, 30.0))
    a = InformationModel(hyper, past, GRID, kernel=kernel)
    b = InformationModel(hyper, past, GRID, kernel=kernel)
    nodes_a, nodes_b = [a.root()], [b.root()]
    for depth in range(1, 4):
        pts = points(rng, 2, (30.0 + 5 * depth, 31.0 + 5 * depth))
        nodes_a += a.extend(nodes_a[-1], pts)
        nodes_b += b.extend(nodes_b[-1], pts)
    pick = [0, 3, 1, 6, 6, 2, 5, 0]  # roots, depths 1-3, repeated parents, mixed order
    cand = points(rng, len(pick), (50.0, 60.0))
    keep = np.array([True, False] * 4)
    batched = a.extend_batch([nodes_a[i] for i in pick], cand, keep_variance=keep)
    gains = a.gains_batch([nodes_a[i] for i in pick], cand)
    for j, i in enumerate(pick):
        (one,) = b.extend(nodes_b[i], cand[j : j + 1])
        assert batched[j].gain == pytest.approx(one.gain, rel=1e-12, abs=1e-13)
        assert gains[j] == pytest.approx(one.gain - nodes_b[i].gain, rel=1e-12, abs=1e-13)
        assert batched[j].mean_variance == pytest.approx(one.mean_variance, rel=1e-12)
        # Kept or not (then recomputed from the parent), the variance is the same.
        np.testing.assert_allclose(a.variance(batched[j]), b.variance(one), rtol=1e-12,
                                   atol=1e-15)
    ref = dense_variance(hyper, np.vstack([past, nodes_a[6].planned_points(), cand[3]]),
                         GRID.points())
    np.testing.assert_allclose(a.variance(batched[3]).ravel(), ref, rtol=1e-10, atol=1e-14)


def test_batch_error_paths() -> None:
    rng = np.random.default_rng(33)
    model = InformationModel(HYPERS["m32-rbf"], points(rng, 5, (0.0, 30.0)), GRID)
    other = InformationModel(HYPERS["m32-rbf"], points(rng, 5, (0.0, 30.0)), GRID)
    cand = points(rng, 2, (30.0, 40.0))
    with pytest.raises(InvalidInputError, match="one parent per candidate, received 1 parents "
                                                "for 2 candidates"):
        model.extend_batch([model.root()], cand)
    with pytest.raises(InvalidInputError, match="from another model"):
        model.gains_batch([model.root(), other.root()], cand)
    with pytest.raises(InvalidInputError, match=r"keep_variance of shape \(2,\)"):
        model.extend_batch([model.root()] * 2, cand, keep_variance=[True])
    with pytest.raises(InvalidInputError, match="pending_X"):
        InformationModel(HYPERS["m32-rbf"], cand, GRID, pending_X=np.zeros((2, 2)))
