"""InformationModel (eq. 10, Algorithm 1): root variance and gains vs the dense reference."""

from __future__ import annotations

import numpy as np
import pytest
from information_cases import GRID, HYPERS, points

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain, dense_variance


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", list(HYPERS))
def test_root_variance_and_gains_match_dense(name: str, kernel: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(20)
    past = points(rng, 30, (0.0, 30.0))
    cand = points(rng, 11, (30.0, 60.0))
    model = InformationModel(hyper, past, GRID, candidate_batch=4, kernel=kernel)
    root = model.root()
    pts = GRID.points()
    v0 = dense_variance(hyper, past, pts)
    np.testing.assert_allclose(model.variance(root).ravel(), v0, rtol=1e-11, atol=1e-14)
    assert model.root_mean_variance == pytest.approx(v0.mean(), rel=1e-12)
    assert model.prior_mean_variance == hyper.outputscale
    gains = model.gains(root, cand)
    ref = [dense_information_gain(hyper, past, cand[i : i + 1], pts) for i in range(11)]
    np.testing.assert_allclose(gains, ref, rtol=1e-10)
    assert np.all(gains > 0.0)


def test_gain_nonnegative_monotone_and_diminishing_for_repeat_readings() -> None:
    # Eq. 10 sums per-point entropy reductions; it is NOT submodular for arbitrary sets (about
    # a third of random triples violate it), so diminishing returns is checked where it holds:
    # a repeated or nearly repeated reading is worth less than the first one.
    rng = np.random.default_rng(25)
    for hyper in (HYPERS["m32-rbf"], HYPERS["m32-rbf-long"], HYPERS["iig"]):
        past = points(rng, 10, (0.0, 30.0))
        model = InformationModel(hyper, past, GRID)
        root = model.root()
        cand = points(rng, 8, (20.0, 60.0))
        first = model.gains(root, cand)
        assert np.all(first >= 0.0)
        for i, child in enumerate(model.extend(root, cand)):
            near = cand[i] + rng.normal(0.0, 0.5, 3)
            again = model.gains(child, np.vstack([cand[i], near]))
            assert np.all(again < first[i])
            grand = model.extend(child, cand[(i + 1) % 8][None, :])[0]
            assert grand.gain >= child.gain >= 0.0
            assert grand.mean_variance <= child.mean_variance <= model.root_mean_variance


def test_no_past_observations_and_candidates_outside_time_range() -> None:
    hyper = HYPERS["m32-rbf"]
    model = InformationModel(hyper, np.zeros((0, 3)), GRID)
    assert model.root_mean_variance == pytest.approx(hyper.outputscale)
    cand = np.array([[50.0, 50.0, 10.0], [120.0, 60.0, 75.0], [10.0, 10.0, -20.0]])
    pts = GRID.points()
    ref = [dense_information_gain(hyper, np.zeros((0, 3)), c[None, :], pts) for c in cand]
    np.testing.assert_allclose(model.gains(model.root(), cand), ref, rtol=1e-10)
    child = model.extend(model.root(), cand)[1]
    v = dense_variance(hyper, cand[1:2], pts)
    np.testing.assert_allclose(model.variance(child).ravel(), v, rtol=1e-10, atol=1e-14)
    assert model.gains(model.root(), np.zeros((0, 3))).shape == (0,)


def test_error_paths() -> None:
    hyper = HYPERS["m32-rbf"]
    past = np.zeros((1, 3))
    model = InformationModel(hyper, past, GRID)
    other = InformationModel(hyper, past, GRID)
    with pytest.raises(InvalidInputError, match="expected a BranchState created by this model.*"
                       "from another model"):
        model.gains(other.root(), np.zeros((1, 3)))
    with pytest.raises(InvalidInputError, match="expected a BranchState .*received tuple"):
        model.extend((), np.zeros((1, 3)))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"candidates: expected an array of shape"):
        model.gains(model.root(), np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match="candidates: expected finite values, received"):
        model.extend(model.root(), [[0.0, 0.0, np.inf]])
    with pytest.raises(InvalidInputError, match="observed_X: expected finite values"):
        InformationModel(hyper, [[np.nan, 0.0, 0.0]], GRID)
    with pytest.raises(InvalidInputError, match=r"expected backend in \['exact', 'love'\], "
                       r"received 'lanczos'"):
        InformationModel(hyper, past, GRID, backend="lanczos")
    with pytest.raises(InvalidInputError, match="expected a positive finite noise_variance"):
        InformationModel(hyper, past, GRID, noise_variance=0.0)
    with pytest.raises(InvalidInputError, match="expected a QueryGrid, received tuple"):
        InformationModel(hyper, past, (25, 25, 50))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="expected GPHyperparameters"):
        InformationModel(None, past, GRID)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="expected cache_bytes a non-negative int"):
        InformationModel(hyper, past, GRID, cache_bytes=-1)
    with pytest.raises(InvalidInputError, match="expected workers a positive int or None, "
                       "received 0"):
        InformationModel(hyper, past, GRID, workers=0)
    with pytest.raises(InvalidInputError, match="expected dtype in"):
        InformationModel(hyper, past, GRID, backend="love", love_dtype="float16")
    with pytest.raises(InvalidInputError, match=r"planned_X: expected an array of shape"):
        model.predicted_mean_variance(np.zeros(5))


@pytest.mark.parametrize("backend", ["exact", "love"])
def test_pending_observations_condition_the_root_like_valueless_samples(backend: str) -> None:
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(32)
    past = points(rng, 12, (0.0, 30.0))
    pending = points(rng, 4, (30.0, 45.0))  # another vehicle's planned samples
    cand = points(rng, 5, (35.0, 60.0))
    kw = {"love_dtype": "float64"} if backend == "love" else {}
    model = InformationModel(hyper, past, GRID, backend=backend, pending_X=pending, **kw)
    pts = GRID.points()
    both = np.vstack([past, pending])
    rtol = 1e-10 if backend == "exact" else 1e-7
    np.testing.assert_allclose(model.variance(model.root()).ravel(),
                               dense_variance(hyper, both, pts), rtol=rtol, atol=1e-12)
    ref = [dense_information_gain(hyper, both, c[None, :], pts) for c in cand]
    np.testing.assert_allclose(model.gains(model.root(), cand), ref, rtol=rtol)
    np.testing.assert_array_equal(model.pending_X, pending)
    # The same as planning the pending samples on a branch of a model without them.
    alone = InformationModel(hyper, past, GRID, backend=backend, **kw)
    node = alone.root()
    for p in pending:
        (node,) = alone.extend(node, p[None, :])
    np.testing.assert_allclose(alone.gains(node, cand), model.gains(model.root(), cand),
                               rtol=rtol)
