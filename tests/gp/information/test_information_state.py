"""Branch states (gp/information/state.py): as from scratch; refused by another model."""

from __future__ import annotations

import gc

import numpy as np
import pytest
from information_cases import GRID, HYPERS, points

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_variance


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
@pytest.mark.parametrize("name", ["m32-rbf", "iig", "m12-mat"])
def test_branch_states_match_from_scratch(name: str, kernel: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(22)
    past = points(rng, 20, (0.0, 30.0))
    model = InformationModel(hyper, past, GRID, kernel=kernel)
    pts = GRID.points()
    v_root = dense_variance(hyper, past, pts)
    state = model.root()
    planned = []
    for depth in range(1, 5):
        cand = points(rng, 3, (30.0 + 5 * depth, 35.0 + 5 * depth))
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
