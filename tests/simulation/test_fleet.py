"""Fleet survey: one map, sequential coordination through pending observations, separation."""

from __future__ import annotations

import numpy as np
import pytest
from closed_form_fields import MovingBlob

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.planners import make_planner
from stipp_planner.planning.receding_horizon import SurveyState
from stipp_planner.simulation.fleet import circle_starts, survey_loop
from stipp_planner.simulation.simulated_survey import run_survey

FIELD = MovingBlob()
FAST = PlannerConfig(grid_nx=8, grid_ny=8, grid_nt=11, max_iterations=25, bound_lattice=4,
                     max_wall_time=60.0)


def _planners(n: int, seed: int, cfg: PlannerConfig = FAST):
    return [make_planner("IIG-ST", cfg, np.random.default_rng([seed, i]), bounds=FIELD.bounds,
                         seed=seed * 1000 + i) for i in range(n)]


def _fleet(n: int, coordination: str, seed: int = 0, **kw):
    return survey_loop(_planners(n, seed), FIELD, FAST,
                            starts=circle_starts(FIELD.bounds, n), rng=np.random.default_rng(seed),
                            coordination=coordination, **kw)


def test_circle_starts_are_distinct_and_inside() -> None:
    s = circle_starts((0.0, 500.0, 0.0, 500.0), 4)
    np.testing.assert_allclose(s, [[375, 250], [250, 375], [125, 250], [250, 125]], atol=1e-9)
    with pytest.raises(InvalidInputError, match="n >= 1"):
        circle_starts((0.0, 1.0, 0.0, 1.0), 0)


def test_one_vehicle_fleet_is_the_single_vehicle_survey() -> None:
    single = run_survey(_planners(1, 4)[0], FIELD, FAST, start=(250.0, 250.0),
                        rng=np.random.default_rng(9))
    fleet = survey_loop(_planners(1, 4), FIELD, FAST, starts=[[250.0, 250.0]],
                             rng=np.random.default_rng(9))
    np.testing.assert_array_equal(fleet.samples_X, single.samples_X)
    np.testing.assert_array_equal(fleet.samples_y, single.samples_y)
    assert fleet.vehicles[0].path_length == single.path_length


def test_two_vehicle_survey_pools_samples_and_is_deterministic() -> None:
    a = _fleet(2, "sequential", min_separation=25.0)
    b = _fleet(2, "sequential", min_separation=25.0)
    np.testing.assert_array_equal(a.samples_X, b.samples_X)
    assert a.n_observations == 42 and [v.n_observations for v in a.vehicles] == [21, 21]
    assert all(v.stop == "t_max" for v in a.vehicles)
    assert len(a.rounds) == 10
    for i, v in enumerate(a.vehicles):
        np.testing.assert_array_equal(a.samples_X[a.vehicle_of_sample == i], v.samples_X)
        step = np.hypot(*np.diff(v.samples_X[:, :2], axis=0).T)
        assert np.all(step <= FAST.step_length + 1e-6)
    # Every planner saw the whole fleet's samples: the second vehicle's n at round k.
    assert [r.n_samples for r in a.vehicles[1].replans][:3] == [2, 6, 10]


def test_separation_is_respected_at_sampling_instants() -> None:
    res = _fleet(2, "sequential", min_separation=60.0)
    x0, x1 = res.vehicles[0].samples_X, res.vehicles[1].samples_X
    np.testing.assert_array_equal(x0[:, 2], x1[:, 2])
    # The rule binds each vehicle's plan against the other's current plan; executed samples
    # after the first round lie on plans made that way.
    d = np.hypot(*(x0[1:, :2] - x1[1:, :2]).T)
    assert d.min() >= 60.0 - 1e-6


def test_coordination_changes_plans() -> None:
    # Two planners with the same seed, 2 units apart: uncoordinated, they plan alike.
    starts = [[249.0, 250.0], [251.0, 250.0]]

    def same_seed():
        return [make_planner("IIG-ST", FAST, np.random.default_rng(0), bounds=FIELD.bounds,
                             seed=7) for _ in range(2)]

    seq, ind = (survey_loop(same_seed(), FIELD, FAST, starts=starts,
                                 rng=np.random.default_rng(0), coordination=c)
                for c in ("sequential", "independent"))
    # Round 0: vehicle 0 sees no plan either way; vehicle 1 sees vehicle 0's in "sequential".
    np.testing.assert_array_equal(seq.vehicles[0].replans[0].waypoints,
                                  ind.vehicles[0].replans[0].waypoints)
    r_seq, r_ind = seq.vehicles[1].replans[0], ind.vehicles[1].replans[0]
    assert not np.array_equal(r_seq.waypoints, r_ind.waypoints)
    # The pending plan is already in its map: it predicts a lower variance after its path.
    assert r_seq.report.predicted_variance < r_ind.report.predicted_variance
    assert not np.array_equal(seq.samples_X, ind.samples_X)
    # Independent planners duplicate each other; the coordinated one goes elsewhere.
    def gap(a: np.ndarray, b: np.ndarray) -> float:
        k = min(a.shape[0], b.shape[0])
        return float(np.hypot(*(a[:k, :2] - b[:k, :2]).T).mean())

    gap_ind = gap(r_ind.waypoints, ind.vehicles[0].replans[0].waypoints)
    gap_seq = gap(r_seq.waypoints, seq.vehicles[0].replans[0].waypoints)
    assert gap_seq > 2.0 * gap_ind, (gap_seq, gap_ind)


def test_pending_plan_reduces_the_gain_of_the_next_vehicle_against_dense_reference() -> None:
    """Vehicle 1's information model conditions on vehicle 0's plan (checked densely)."""
    cfg = FAST
    p0, p1 = _planners(2, 2)
    starts = np.array([[200.0, 250.0], [300.0, 250.0]])
    X = np.array([[*starts[0], 0.0], [*starts[1], 0.0]])  # noqa: N806
    state0 = SurveyState(x=200.0, y=250.0, t=0.0, samples_X=X, samples_y=np.zeros(2),
                         path_length=0.0, remaining_distance=np.inf, t_max=100.0,
                         bounds=FIELD.bounds)
    plan0 = p0.plan(state0)
    hyper = cfg.hyperparameters()
    grid = p1._grid_for(state0)
    alone = InformationModel(hyper, X, grid)
    shared = InformationModel(hyper, X, grid, pending_X=plan0)
    # Candidates on vehicle 0's plan and well away from it.
    near = plan0[:2] + [[4.0, 0.0, 0.0]]
    far = np.column_stack([np.full(2, 480.0), np.full(2, 20.0), plan0[:2, 2]])
    cand = np.vstack([near, far])
    g_alone = alone.gains(alone.root(), cand)
    g_shared = shared.gains(shared.root(), cand)
    pts = grid.points()
    ref = [dense_information_gain(hyper, np.vstack([X, plan0]), c[None, :], pts) for c in cand]
    np.testing.assert_allclose(g_shared, ref, rtol=1e-9)
    assert np.all(g_shared[:2] < 0.5 * g_alone[:2])
    np.testing.assert_allclose(g_shared[2:], g_alone[2:], rtol=0.05)
    # And the planner itself reports less gain for the same start with vehicle 0's plan pending.
    state1 = SurveyState(x=300.0, y=250.0, t=0.0, samples_X=X, samples_y=np.zeros(2),
                         path_length=0.0, remaining_distance=np.inf, t_max=100.0,
                         bounds=FIELD.bounds)
    plan1 = p1.plan(state1, pending_X=plan0)
    # The gain the planner reports is its path's gain given the samples and the pending plan.
    assert p1.last_report.gain == pytest.approx(
        dense_information_gain(hyper, np.vstack([X, plan0]), plan1, pts), rel=1e-9)
    assert p1.last_report.gain < dense_information_gain(hyper, X, plan1, pts)


def test_bad_fleet_inputs_are_rejected() -> None:
    with pytest.raises(InvalidInputError, match="coordination"):
        _fleet(2, "greedy")
    with pytest.raises(InvalidInputError, match=r"starts of shape \(2, 2\)"):
        survey_loop(_planners(2, 0), FIELD, FAST, starts=[[1.0, 2.0]],
                         rng=np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="outside the domain"):
        survey_loop(_planners(1, 0), MovingBlob(), FAST, starts=[[900.0, 2.0]],
                         rng=np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="min_separation"):
        _fleet(1, "sequential", min_separation=-1.0)
