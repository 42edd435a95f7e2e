"""InformationModel (eq. 10, Algorithm 1) against the dense float64 reference."""

from __future__ import annotations

import gc

import numpy as np
import pytest
import torch

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain, dense_variance

GRID = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=8, ny=6, nt=12)
HYPERS = {
    "m32-rbf": GPHyperparameters(30.0, 20.0),
    "m32-rbf-long": GPHyperparameters(100.0, 100.0, outputscale=1.7, noise_variance=0.05),
    "m12-mat": GPHyperparameters(40.0, 15.0, spatial_nu=0.5, temporal_kernel="matern"),
    "rbf-rbf": GPHyperparameters(60.0, 8.0, spatial_kernel="rbf"),
    "iig": GPHyperparameters(30.0, 20.0).spatial_only(),
}


def _points(rng: np.random.Generator, k: int, t: tuple[float, float]) -> np.ndarray:
    return np.column_stack([rng.uniform(0, 200, k), rng.uniform(0, 160, k), rng.uniform(*t, k)])


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", list(HYPERS))
def test_root_variance_and_gains_match_dense(name: str, kernel: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(20)
    past = _points(rng, 30, (0.0, 30.0))
    cand = _points(rng, 11, (30.0, 60.0))
    model = InformationModel(hyper, past, GRID, batch_size=4, kernel=kernel)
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


def test_time_basis_is_used_and_full_rank_for_matern_time() -> None:
    past = _points(np.random.default_rng(21), 30, (0.0, 30.0))
    assert InformationModel(HYPERS["m32-rbf-long"], past, GRID).time_rank < GRID.nt
    assert InformationModel(HYPERS["iig"], past, GRID).time_rank == 1
    assert InformationModel(HYPERS["m12-mat"], past, GRID).time_rank == GRID.nt


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", ["m32-rbf", "iig", "m12-mat"])
def test_branch_states_match_from_scratch(name: str, kernel: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(22)
    past = _points(rng, 20, (0.0, 30.0))
    model = InformationModel(hyper, past, GRID, kernel=kernel)
    pts = GRID.points()
    v_root = dense_variance(hyper, past, pts)
    state = model.root()
    planned = []
    for depth in range(1, 5):
        cand = _points(rng, 3, (30.0 + 5 * depth, 35.0 + 5 * depth))
        gains = model.gains(state, cand)
        children = model.extend(state, cand)
        cum = model.gains(state, cand, cumulative=True)
        np.testing.assert_allclose([c.gain for c in children], cum, rtol=1e-13)
        np.testing.assert_allclose(cum - state.gain, gains, rtol=1e-12, atol=1e-14)
        state = children[depth % 3]
        planned.append(cand[depth % 3])
        ref_x = np.vstack([past, planned])
        v = dense_variance(hyper, ref_x, pts)
        assert state.depth == depth
        np.testing.assert_array_equal(state.planned_points(), np.array(planned))
        np.testing.assert_allclose(model.variance(state).ravel(), v, rtol=1e-10, atol=1e-14)
        assert state.gain == pytest.approx(0.5 * np.sum(np.log(v_root) - np.log(v)), rel=1e-10)
        assert state.mean_variance == pytest.approx(v.mean(), rel=1e-11)
        assert model.predicted_mean_variance(np.array(planned)) == pytest.approx(v.mean(),
                                                                                  rel=1e-11)


def test_batched_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(23)
    past = _points(rng, 25, (0.0, 30.0))
    cand = _points(rng, 13, (20.0, 60.0))
    a = InformationModel(HYPERS["m32-rbf"], past, GRID, batch_size=16)
    b = InformationModel(HYPERS["m32-rbf"], past, GRID, batch_size=1, kernel="torch")
    ga = a.gains(a.root(), cand)
    gb = np.array([b.gains(b.root(), c[None, :])[0] for c in cand])
    np.testing.assert_allclose(ga, gb, rtol=1e-12)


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
    past = _points(rng, 12, (0.0, 30.0))
    cand = _points(rng, 7, (30.0, 60.0))
    pts = grid.points()
    caller = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        model = InformationModel(hyper, past, grid, batch_size=3, workers=workers,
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


def test_evicted_and_released_nodes_are_recomputed_exactly() -> None:
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(24)
    past = _points(rng, 15, (0.0, 30.0))
    per_node = (GRID.size + GRID.n_spatial) * 8
    model = InformationModel(hyper, past, GRID, cache_bytes=2 * per_node)
    state, planned = model.root(), []
    for depth in range(6):
        p = _points(rng, 1, (30.0 + 5 * depth, 31.0 + 5 * depth))
        state = model.extend(state, p)[0]
        planned.append(p[0])
        assert model.cache_nbytes <= 2 * per_node
    assert model.n_cached == 2
    deep_parent = state.parent.parent  # evicted
    ref = dense_variance(hyper, np.vstack([past, planned[:4]]), GRID.points())
    np.testing.assert_allclose(model.variance(deep_parent).ravel(), ref, rtol=1e-10, atol=1e-14)
    cand = _points(rng, 5, (55.0, 60.0))
    before = model.gains(state, cand)
    model.release(state)
    np.testing.assert_allclose(model.gains(state, cand), before, rtol=1e-12)
    children = model.extend(state, cand)
    n = model.n_cached
    del children
    gc.collect()
    assert model.n_cached < n


def test_gain_nonnegative_monotone_and_diminishing_for_repeat_readings() -> None:
    # Eq. 10 sums per-point entropy reductions; it is NOT submodular for arbitrary sets (about
    # a third of random triples violate it), so diminishing returns is checked where it holds:
    # a repeated or nearly repeated reading is worth less than the first one.
    rng = np.random.default_rng(25)
    for hyper in (HYPERS["m32-rbf"], HYPERS["m32-rbf-long"], HYPERS["iig"]):
        past = _points(rng, 10, (0.0, 30.0))
        model = InformationModel(hyper, past, GRID)
        root = model.root()
        cand = _points(rng, 8, (20.0, 60.0))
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


@pytest.mark.parametrize("dtype,rtol", [("float64", 1e-8), ("float32", 2e-3)])
def test_love_backend_matches_exact(dtype: str, rtol: float) -> None:
    rng = np.random.default_rng(26)
    past = _points(rng, 20, (0.0, 30.0))
    cand = _points(rng, 4, (30.0, 60.0))
    for hyper in (HYPERS["m32-rbf"], HYPERS["iig"]):
        exact = InformationModel(hyper, past, GRID)
        love = InformationModel(hyper, past, GRID, backend="love", love_dtype=dtype)
        assert love.backend == "love"
        np.testing.assert_allclose(love.variance(love.root()), exact.variance(exact.root()),
                                   rtol=rtol, atol=1e-6 if dtype == "float32" else 0)
        np.testing.assert_allclose(love.gains(love.root(), cand), exact.gains(exact.root(), cand),
                                   rtol=rtol)
        lc = love.extend(love.root(), cand[:2])[1]
        ec = exact.extend(exact.root(), cand[:2])[1]
        assert lc.gain == pytest.approx(ec.gain, rel=rtol)
        assert love.predicted_mean_variance(cand[1:2]) == pytest.approx(ec.mean_variance,
                                                                         rel=rtol)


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


def _model_at_a_freed_address(hyper: GPHyperparameters, past: np.ndarray):  # noqa: ANN202
    """A state of a freed model and a new model built at that model's address, or None."""
    model = InformationModel(hyper, past, GRID)
    state = model.extend(model.root(), np.array([[50.0, 50.0, 40.0]]))[0]
    address = id(model)
    del model
    gc.collect()
    held = []
    for _ in range(200_000):
        again = InformationModel.__new__(InformationModel)
        if id(again) == address:
            del held
            again.__init__(hyper, past, GRID)
            return state, again
        held.append(again)
    return None


def test_state_of_a_freed_model_is_refused_by_a_new_model_at_the_same_address() -> None:
    # CPython reuses a freed object's address: allocate (uninitialised) models until one sits
    # where the freed one was, then build it there. Its states must still be refused. Another
    # thread of the test process (a leftover executor, a pool) may take the freed slot first,
    # so the search is tried a few times.
    hyper = HYPERS["m32-rbf"]
    past = np.zeros((1, 3))
    found = None
    for _ in range(20):
        found = _model_at_a_freed_address(hyper, past)
        if found is not None:
            break
    if found is None:
        pytest.fail("no new model at a freed address in 20 tries; the test would prove nothing")
    state, again = found
    with pytest.raises(InvalidInputError, match="from another model"):
        again.gains(state, np.zeros((1, 3)))
    with pytest.raises(InvalidInputError, match="from another model"):
        again.variance(state)


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", ["m32-rbf", "m12-mat", "iig"])
def test_batch_across_parents_equals_one_at_a_time(name: str, kernel: str) -> None:
    # Algorithm 1 batched across parents of different depths (the planning tree's form):
    # the same gains, variances and mean variances as one candidate per call.
    hyper = HYPERS[name]
    rng = np.random.default_rng(31)
    past = _points(rng, 18, (0.0, 30.0))
    a = InformationModel(hyper, past, GRID, kernel=kernel)
    b = InformationModel(hyper, past, GRID, kernel=kernel)
    nodes_a, nodes_b = [a.root()], [b.root()]
    for depth in range(1, 4):
        pts = _points(rng, 2, (30.0 + 5 * depth, 31.0 + 5 * depth))
        nodes_a += a.extend(nodes_a[-1], pts)
        nodes_b += b.extend(nodes_b[-1], pts)
    pick = [0, 3, 1, 6, 6, 2, 5, 0]  # roots, depths 1-3, repeated parents, mixed order
    cand = _points(rng, len(pick), (50.0, 60.0))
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


@pytest.mark.parametrize("backend", ["exact", "love"])
def test_pending_observations_condition_the_root_like_valueless_samples(backend: str) -> None:
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(32)
    past = _points(rng, 12, (0.0, 30.0))
    pending = _points(rng, 4, (30.0, 45.0))  # another vehicle's planned samples
    cand = _points(rng, 5, (35.0, 60.0))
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


def test_batch_error_paths() -> None:
    rng = np.random.default_rng(33)
    model = InformationModel(HYPERS["m32-rbf"], _points(rng, 5, (0.0, 30.0)), GRID)
    other = InformationModel(HYPERS["m32-rbf"], _points(rng, 5, (0.0, 30.0)), GRID)
    cand = _points(rng, 2, (30.0, 40.0))
    with pytest.raises(InvalidInputError, match="one parent per candidate, received 1 parents "
                                                "for 2 candidates"):
        model.extend_batch([model.root()], cand)
    with pytest.raises(InvalidInputError, match="from another model"):
        model.gains_batch([model.root(), other.root()], cand)
    with pytest.raises(InvalidInputError, match=r"keep_variance of shape \(2,\)"):
        model.extend_batch([model.root()] * 2, cand, keep_variance=[True])
    with pytest.raises(InvalidInputError, match="pending_X"):
        InformationModel(HYPERS["m32-rbf"], cand, GRID, pending_X=np.zeros((2, 2)))
