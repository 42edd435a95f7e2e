"""IIG-ST tree: space-time steering, budgets, determinism, pruning vs brute force, stopping.

The information model here is a dense reference written from the formulas (Algorithm 1 with
eq. 9: branch gain = 1/2 sum_i log(var_root_i / var_branch_i) over the query grid, posterior
variances by a direct solve), independent of the GP package, so tree tests check values
against an oracle rather than against the code under test.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.iig_tree import TreeSettings, grow_tree, steer


def _kernel(a: np.ndarray, b: np.ndarray, ls: float, lt: float | None) -> np.ndarray:
    r = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    s = math.sqrt(3.0) * r / ls
    k = (1.0 + s) * np.exp(-s)  # Matern-3/2
    if lt is not None:
        k = k * np.exp(-0.5 * ((a[:, None, 2] - b[None, :, 2]) / lt) ** 2)  # RBF in time
    return k


@dataclass
class _State:
    planned: np.ndarray
    gain: float
    mean_variance: float
    variance: np.ndarray


class DenseInformationModel:
    """Dense reference: recomputes the posterior variance of each branch from scratch."""

    def __init__(self, observed: np.ndarray, grid: np.ndarray, ls: float, lt: float | None,
                 noise: float = 0.01) -> None:
        self.obs, self.grid, self.ls, self.lt, self.noise = observed, grid, ls, lt, noise
        self.root_var = self._variance(np.zeros((0, 3)))
        self.released = 0
        self.batch_calls = 0

    def _variance(self, planned: np.ndarray) -> np.ndarray:
        x = np.vstack([self.obs, planned])
        if x.shape[0] == 0:
            return np.ones(self.grid.shape[0])
        kxx = _kernel(x, x, self.ls, self.lt) + self.noise * np.eye(x.shape[0])
        kxq = _kernel(x, self.grid, self.ls, self.lt)
        return 1.0 - np.sum(kxq * np.linalg.solve(kxx, kxq), axis=0)

    def _state(self, planned: np.ndarray) -> _State:
        var = self._variance(planned)
        gain = 0.5 * float(np.sum(np.log(self.root_var / var)))
        return _State(planned, gain, float(var.mean()), var)

    def root(self) -> _State:
        return self._state(np.zeros((0, 3)))

    def extend(self, parent: _State, candidates: np.ndarray) -> list[_State]:
        return [self._state(np.vstack([parent.planned, c[None, :]])) for c in candidates]

    def extend_batch(self, parents: list[_State], candidates: np.ndarray,
                     keep_variance: np.ndarray | None = None) -> list[_State]:
        self.batch_calls += 1
        return [self.extend(p, c[None, :])[0] for p, c in zip(parents, candidates, strict=True)]

    def gains(self, parent: _State, candidates: np.ndarray) -> np.ndarray:
        return np.array([s.gain for s in self.extend(parent, candidates)])

    def release(self, state: _State) -> None:
        self.released += 1


BOUNDS = (0.0, 500.0, 0.0, 500.0)


def _grid(n: int = 6, nt: int = 5, t1: float = 40.0) -> np.ndarray:
    xs = np.linspace(25.0, 475.0, n)
    ts = np.linspace(0.0, t1, nt)
    gx, gy, gt = np.meshgrid(xs, xs, ts, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), gt.ravel()])


def _model(lt: float | None = 20.0) -> DenseInformationModel:
    obs = np.array([[250.0, 250.0, 0.0], [100.0, 400.0, 0.0]])
    return DenseInformationModel(obs, _grid(), ls=80.0, lt=lt)


def _settings(**kw: object) -> TreeSettings:
    base = dict(max_iterations=40, max_wall_time=60.0, variance_threshold=None, bound_lattice=4)
    base.update(kw)
    return TreeSettings(**base)  # type: ignore[arg-type]


def test_steer() -> None:
    np.testing.assert_allclose(steer((0, 0), (30, 40), 100.0), (30, 40))
    np.testing.assert_allclose(steer((0, 0), (300, 400), 100.0), (60, 80))
    np.testing.assert_allclose(steer((1, 1), (5, 1), 0.0), (1, 1))


def test_edges_move_forward_in_time_within_speed_and_budgets() -> None:
    model = _model()
    tree = grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=20.0,
                     rng=np.random.default_rng(0), settings=_settings(), max_distance=230.0)
    assert tree.size > 10
    child = np.arange(1, tree.size)
    parent = tree.parents[child]
    assert np.all(parent < child)
    # Exactly one sampling interval per edge; time never goes backwards; horizon respected.
    np.testing.assert_allclose(tree.xyt[child, 2] - tree.xyt[parent, 2], 5.0)
    assert tree.xyt[:, 2].max() <= 20.0 + 1e-9
    step = np.hypot(*(tree.xyt[child, :2] - tree.xyt[parent, :2]).T)
    assert np.all(step <= 100.0 + 1e-9)
    np.testing.assert_allclose(tree.cost[child], tree.cost[parent] + step)
    assert tree.cost.max() <= 230.0 + 1e-9
    assert np.all((tree.xyt[:, :2] >= 0) & (tree.xyt[:, :2] <= 500))
    # Nodes at the horizon or out of budget are closed.
    assert np.all(tree.closed[(tree.xyt[:, 2] >= 20.0 - 1e-9) | (tree.cost >= 230.0 - 1e-9)])
    # Each node's information is the oracle gain of its branch's planned observations.
    for node in (tree.size - 1, tree.best_node()):
        pts = tree.xyt[tree.path_to(node)[1:]]
        assert tree.information[node] == pytest.approx(model._state(pts).gain, rel=1e-10)
    wp = tree.waypoints(tree.path_to(tree.best_node()))
    assert wp.shape[1] == 3 and np.all(np.diff(wp[:, 2]) > 0)


def test_deterministic_for_a_seed() -> None:
    def run(seed: int) -> np.ndarray:
        return grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=20.0,
                         rng=np.random.default_rng(seed), settings=_settings()).xyt

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def _brute_force(model: DenseInformationModel, root: np.ndarray, cand: np.ndarray,
                 steps: int, reach: float) -> float:
    best = 0.0
    for seq in itertools.product(range(cand.shape[0]), repeat=steps):
        pos, pts = root[:2], []
        for k, c in enumerate(seq):
            if np.hypot(*(cand[c] - pos)) > reach + 1e-9:
                break
            pos = cand[c]
            pts.append([*cand[c], root[2] + 5.0 * (k + 1)])
            best = max(best, model._state(np.asarray(pts)).gain)
    return best


@pytest.mark.parametrize("seed", [0, 1])
def test_pruning_never_removes_the_best_path(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    cand = rng.uniform(50.0, 450.0, size=(5, 2))
    root = np.array([250.0, 250.0, 0.0])
    model = _model()
    optimum = _brute_force(model, root, cand, steps=3, reach=300.0)
    kw = dict(step_length=300.0, near_radius=1e4, max_near=10_000, max_iterations=3000,
              min_child_separation=1e-6)
    full = grow_tree(model, root, bounds=BOUNDS, t_end=15.0, rng=np.random.default_rng(seed),
                     settings=_settings(pruning=False, **kw), candidate_xy=cand)
    pruned = grow_tree(model, root, bounds=BOUNDS, t_end=15.0, rng=np.random.default_rng(seed),
                       settings=_settings(pruning=True, **kw), candidate_xy=cand)
    # Without pruning the tree saturates: every feasible sequence is in it.
    assert full.stop_reason == "budget"
    assert full.information.max() == pytest.approx(optimum, rel=1e-12)
    assert pruned.stop_reason == "budget"
    assert pruned.information.max() == pytest.approx(optimum, rel=1e-12)
    assert pruned.pruned > 0 and pruned.size < full.size


def test_variance_threshold_fires_when_reached() -> None:
    model = _model()
    root_var = model.root().mean_variance
    base = _settings(max_iterations=200)
    free = grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(1), settings=base)
    assert free.stop_reason == "max_iterations"
    threshold = 0.5 * (root_var + free.mean_variance.min())
    tree = grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(1),
                     settings=_settings(max_iterations=200, variance_threshold=threshold))
    assert tree.stop_reason == "variance_threshold"
    assert tree.mean_variance.min() <= threshold
    # One iteration earlier it had not been reached: the rule fired as soon as it could.
    before = grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                       rng=np.random.default_rng(1),
                       settings=_settings(max_iterations=tree.iterations - 1,
                                          variance_threshold=threshold))
    assert before.stop_reason == "max_iterations"
    assert before.mean_variance.min() > threshold


def test_ric_wall_time_iteration_and_budget_rules_fire() -> None:
    model = _model()
    root = (250.0, 250.0, 0.0)
    ric = grow_tree(model, root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                    settings=_settings(max_iterations=500, ric_threshold=10.0, ric_window=3))
    assert ric.stop_reason == "ric" and ric.iterations < 500
    its = grow_tree(model, root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                    settings=_settings(max_iterations=7))
    assert its.stop_reason == "max_iterations" and its.iterations == 7
    wall = grow_tree(model, root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                     settings=_settings(max_iterations=10_000, max_wall_time=1e-9))
    assert wall.stop_reason == "max_wall_time" and wall.iterations == 1
    # No time left before the horizon: nothing can be extended.
    none = grow_tree(model, (250.0, 250.0, 98.0), bounds=BOUNDS, t_end=100.0,
                     rng=np.random.default_rng(2), settings=_settings())
    assert none.stop_reason == "budget" and none.size == 1
    broke = grow_tree(model, root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                      settings=_settings(), max_distance=0.0)
    assert broke.stop_reason == "budget" and broke.size == 1


def test_is_valid_keeps_nodes_off_masked_area() -> None:
    def water(x: float, y: float) -> bool:
        return x < 300.0

    tree = grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=20.0,
                     rng=np.random.default_rng(3), settings=_settings(), is_valid=water)
    assert tree.size > 5 and np.all(tree.xyt[:, 0] < 300.0)


def test_time_blind_kernel_changes_the_tree_only_through_time() -> None:
    root = (250.0, 250.0, 0.0)

    def run(lt: float | None) -> np.ndarray:
        return grow_tree(_model(lt), root, bounds=BOUNDS, t_end=20.0,
                         rng=np.random.default_rng(4), settings=_settings()).information

    # A temporal factor that is 1 everywhere is the spatial kernel: identical trees.
    np.testing.assert_allclose(run(1e12), run(None), rtol=1e-12)
    a, b = run(20.0), run(None)
    assert a.shape != b.shape or not np.allclose(a, b)


def test_errors() -> None:
    model = _model()
    rng = np.random.default_rng(0)
    with pytest.raises(InvalidInputError, match=r"root must be a finite \(x, y, t\)"):
        grow_tree(model, (0.0, 1.0), bounds=BOUNDS, t_end=10.0, rng=rng)
    with pytest.raises(InvalidInputError, match="bounds must be finite"):
        grow_tree(model, (0.0, 1.0, 0.0), bounds=(0, 0, 0, 1), t_end=10.0, rng=rng)
    with pytest.raises(InvalidInputError, match="max_distance must be >= 0"):
        grow_tree(model, (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=10.0, rng=rng, max_distance=-1)
    with pytest.raises(InvalidInputError, match=r"candidate_xy must have shape \(k >= 1, 2\)"):
        grow_tree(model, (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=10.0, rng=rng,
                  candidate_xy=np.zeros((0, 2)))
    with pytest.raises(InvalidInputError, match="t_end must be finite"):
        grow_tree(model, (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=math.inf, rng=rng)


def test_real_information_model_matches_the_dense_oracle() -> None:
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.gp.hyperparameters import GPHyperparameters
    from stipp_planner.gp.information import InformationModel

    grid = QueryGrid.regular(bounds=BOUNDS, t_range=(0.0, 40.0), nx=6, ny=6, nt=5)
    obs = np.array([[250.0, 250.0, 0.0], [100.0, 400.0, 0.0]])
    hyper = GPHyperparameters(spatial_lengthscale=80.0, temporal_lengthscale=20.0)
    model = InformationModel(hyper, obs, grid, backend="exact")
    oracle = DenseInformationModel(obs, grid.points(), ls=80.0, lt=20.0)
    tree = grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=20.0,
                     rng=np.random.default_rng(0), settings=_settings())
    assert tree.size > 10
    for node in range(1, tree.size, 7):
        pts = tree.xyt[tree.path_to(node)[1:]]
        ref = oracle._state(pts)
        assert tree.information[node] == pytest.approx(ref.gain, rel=1e-8)
        assert tree.mean_variance[node] == pytest.approx(ref.mean_variance, rel=1e-8)
    tree.release(model)


def test_edges_do_not_jump_over_a_thin_wall() -> None:
    # A 10-unit wall at x in [245, 255]: a check at the end point and the midpoint of a
    # 100-unit edge would let edges hop over it.
    def water(x: float, y: float) -> bool:
        return not 245.0 <= x <= 255.0

    tree = grow_tree(_model(), (200.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(5), settings=_settings(max_iterations=80),
                     is_valid=water)
    assert tree.size > 5
    for child in range(1, tree.size):
        a, b = tree.xyt[tree.parents[child], :2], tree.xyt[child, :2]
        assert (a[0] < 245.0) == (b[0] < 245.0), (a, b)


GOLDEN = Path(__file__).with_name("data") / "iig_tree_one_at_a_time.npz"


def _golden_cases() -> dict[str, tuple[object, dict[str, object]]]:
    cand = np.random.default_rng(100).uniform(50.0, 450.0, size=(5, 2))
    kw = dict(step_length=300.0, near_radius=1e4, max_near=10_000, max_iterations=3000,
              min_child_separation=1e-6)
    return {
        "dense_free": ((250.0, 250.0, 0.0), dict(
            t_end=30.0, seed=1, settings=_settings(max_iterations=200))),
        "dense_cand": ((250.0, 250.0, 0.0), dict(
            t_end=15.0, seed=0, settings=_settings(pruning=True, **kw), candidate_xy=cand)),
        "dense_wall": ((200.0, 250.0, 0.0), dict(
            t_end=30.0, seed=5, settings=_settings(max_iterations=80),
            is_valid=lambda x, y: not 245.0 <= x <= 255.0)),
        "dense_ric": ((250.0, 250.0, 0.0), dict(
            t_end=30.0, seed=2, settings=_settings(max_iterations=500, ric_threshold=10.0,
                                                   ric_window=3))),
    }


def _grow(model: object, root: object, case: dict[str, object], **changes: object) -> object:
    case = dict(case)
    settings = dataclasses.replace(case.pop("settings"), **changes)  # type: ignore[arg-type]
    seed = case.pop("seed")
    return grow_tree(model, root, bounds=BOUNDS, rng=np.random.default_rng(seed),  # type: ignore
                     settings=settings, **case)


def _assert_same_tree(tree: object, ref: dict[str, np.ndarray], name: str) -> None:
    np.testing.assert_array_equal(tree.parents, ref[f"{name}/parents"])  # type: ignore
    np.testing.assert_allclose(tree.xyt, ref[f"{name}/xyt"], rtol=1e-12, atol=1e-9)  # type: ignore
    np.testing.assert_allclose(tree.information, ref[f"{name}/information"],  # type: ignore
                               rtol=1e-10, atol=1e-12)
    iterations, pruned, size = ref[f"{name}/meta"].tolist()
    assert (tree.iterations, tree.pruned, tree.size) == (iterations, pruned, size)  # type: ignore
    assert tree.stop_reason == str(ref[f"{name}/stop"])  # type: ignore


@pytest.mark.parametrize("name", list(_golden_cases()))
def test_batch_size_one_reproduces_the_one_candidate_per_call_tree(name: str) -> None:
    # The fixture was grown by the planner of commit 300aab7, which called
    # model.extend(state, xyt[None, :]) once per candidate.
    ref = dict(np.load(GOLDEN))
    root, case = _golden_cases()[name]
    model = _model()
    tree = _grow(model, root, case, batch_size=1)
    _assert_same_tree(tree, ref, name)
    # Each iteration's near-node extensions went to the model in one batched call.
    assert model.batch_calls <= tree.iterations  # type: ignore[attr-defined]


def test_batch_size_one_reproduces_the_old_tree_on_the_real_model_at_the_paper_grid() -> None:
    from stipp_planner.gp.grid import QueryGrid
    from stipp_planner.gp.hyperparameters import GPHyperparameters
    from stipp_planner.gp.information import InformationModel

    ref = dict(np.load(GOLDEN))
    obs = ref["exact_paper/obs"]
    grid = QueryGrid.regular(bounds=BOUNDS, t_range=(0.0, 100.0), nx=25, ny=25, nt=50)
    model = InformationModel(GPHyperparameters(30.0, 20.0), obs, grid)
    tree = grow_tree(model, (obs[-1, 0], obs[-1, 1], 50.0), bounds=BOUNDS, t_end=80.0,
                     rng=np.random.default_rng(3),
                     settings=_settings(max_iterations=120, bound_lattice=7, batch_size=1))
    _assert_same_tree(tree, ref, "exact_paper")


@pytest.mark.parametrize("batch_size", [1, 4, 16])
def test_iteration_and_node_budgets_are_exact_and_reported(batch_size: int) -> None:
    root = (250.0, 250.0, 0.0)
    its = grow_tree(_model(), root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                    settings=_settings(max_iterations=13, batch_size=batch_size))
    assert its.stop_reason == "max_iterations" and its.iterations == 13
    nodes = grow_tree(_model(), root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                      settings=_settings(max_iterations=10_000, max_nodes=37,
                                         batch_size=batch_size))
    assert nodes.stop_reason == "max_nodes" and nodes.size == 37
    # The node budget stops at the iteration that reached it, as without batching.
    again = grow_tree(_model(), root, bounds=BOUNDS, t_end=30.0, rng=np.random.default_rng(2),
                      settings=_settings(max_iterations=nodes.iterations - 1, max_nodes=37,
                                         batch_size=batch_size))
    assert again.stop_reason == "max_iterations" and again.size < 37


@pytest.mark.parametrize("batch_size", [1, 8])
def test_wall_time_budget_is_checked_after_every_iteration(batch_size: int) -> None:
    ticks = itertools.count()

    def clock() -> float:  # one "second" per reading: deterministic wall time
        return float(next(ticks))

    tree = grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(2), clock=clock,
                     settings=_settings(max_iterations=10_000, max_wall_time=5.0,
                                        batch_size=batch_size))
    # Readings: start, then one per iteration (elapsed 1, 2, ...): the 5th iteration's
    # reading is the first at the cap.
    assert tree.stop_reason == "max_wall_time" and tree.iterations == 5


def test_batched_growth_is_deterministic_and_equal_to_its_one_call_per_parent_form() -> None:
    def run(seed: int, batch_size: int, batched_model: bool = True) -> object:
        model = _model()
        if not batched_model:  # the tree then extends one candidate per call
            model.extend_batch = None  # type: ignore[assignment]
        return grow_tree(model, (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                         rng=np.random.default_rng(seed),
                         settings=_settings(max_iterations=60, batch_size=batch_size))

    a, b, c = run(7, 8), run(7, 8), run(7, 8, batched_model=False)
    np.testing.assert_array_equal(a.xyt, b.xyt)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(a.parents, c.parents)  # type: ignore[attr-defined]
    np.testing.assert_allclose(a.information, c.information, rtol=1e-12)  # type: ignore
    d = run(7, 1)
    assert a.size > 20 and d.size > 20  # type: ignore[attr-defined]


def test_batch_size_and_max_nodes_are_validated() -> None:
    for name in ("batch_size", "max_nodes"):
        with pytest.raises(InvalidInputError, match=f"{name} must be an integer >= 1, got 0"):
            grow_tree(_model(), (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=10.0,
                      rng=np.random.default_rng(0), settings=_settings(**{name: 0}))


def _positions(tree: object) -> dict[tuple[float, float], list[int]]:
    groups: dict[tuple[float, float], list[int]] = {}
    for i in range(1, tree.size):  # type: ignore[attr-defined]
        x, y = tree.xyt[i, :2]  # type: ignore[attr-defined]
        groups.setdefault((round(float(x), 9), round(float(y), 9)), []).append(i)
    return groups


@pytest.mark.parametrize("batch_size", [1, 8])
def test_rrt_steer_connects_near_nodes_to_the_steered_sample_itself(batch_size: int) -> None:
    # PythonRobotics RRT: x_feas within expand_distance of the nearest node; every near node's
    # child is x_feas itself, so one iteration adds children at one position only.
    settings = _settings(steer="rrt", expand_distance=40.0, near_radius=150.0, pruning=False,
                         min_child_separation=0.0, max_near=6, batch_size=batch_size)
    tree = grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(3), settings=settings)
    groups = _positions(tree)
    assert tree.size > 30 and len(groups) <= tree.iterations
    assert any(len(g) > 1 for g in groups.values())  # near nodes shared an x_feas
    xy, par = tree.xyt[:, :2], tree.parents
    edge = np.hypot(*(xy[1:] - xy[par[1:]]).T)
    assert np.all(edge <= 100.0 + 1e-9)  # the vehicle's step still bounds every edge
    for members in groups.values():  # the nearest node (extended first) is within 40
        assert min(edge[i - 1] for i in members) <= 40.0 + 1e-9
    # The RIG steer with the same settings cuts far near nodes' moves at the step: children
    # at positions no other iteration shares, more positions than iterations.
    rig = grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                    rng=np.random.default_rng(3),
                    settings=dataclasses.replace(settings, steer="rig"))
    rig_edge = np.hypot(*(rig.xyt[1:, :2] - rig.xyt[rig.parents[1:], :2]).T)
    assert len(_positions(rig)) > rig.iterations
    assert np.any(np.isclose(rig_edge, 100.0)) and not np.any(np.isclose(edge, 100.0))


def test_expand_distance_bounds_the_nearest_move_and_the_step_caps_it() -> None:
    assert TreeSettings(step_length=100.0).expand_step == 100.0
    assert TreeSettings(step_length=100.0, expand_distance=60.0).expand_step == 60.0
    assert TreeSettings(step_length=100.0, expand_distance=500.0).expand_step == 100.0
    # RIG steer with expand_distance 30 and a near radius of 1e-6: only the nearest node is
    # extended, so every edge is at most 30.
    settings = _settings(expand_distance=30.0, near_radius=1e-6, pruning=False)
    tree = grow_tree(_model(), (250.0, 250.0, 0.0), bounds=BOUNDS, t_end=30.0,
                     rng=np.random.default_rng(0), settings=settings)
    edge = np.hypot(*(tree.xyt[1:, :2] - tree.xyt[tree.parents[1:], :2]).T)
    assert tree.size > 10 and edge.max() <= 30.0 + 1e-9
    assert np.isclose(edge.max(), 30.0)  # samples far away are cut at the expand distance


def test_steer_mode_and_expand_distance_are_validated() -> None:
    from stipp_planner.errors import ConfigError
    from stipp_planner.planning.config import PlannerConfig

    rng = np.random.default_rng(0)
    with pytest.raises(InvalidInputError, match=r"steer must be one of \['rig', 'rrt'\], got "
                                                "'straight'"):
        grow_tree(_model(), (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=10.0, rng=rng,
                  settings=_settings(steer="straight"))
    with pytest.raises(InvalidInputError, match="expand_distance must be > 0, got 0.0"):
        grow_tree(_model(), (0.0, 1.0, 0.0), bounds=BOUNDS, t_end=10.0, rng=rng,
                  settings=_settings(expand_distance=0.0))
    with pytest.raises(ConfigError, match=r"steer must be one of \['rig', 'rrt'\]"):
        PlannerConfig(steer="rr")
    with pytest.raises(ConfigError, match="expand_distance must be > 0"):
        PlannerConfig(expand_distance=-1.0)
    cfg = PlannerConfig(steer="rrt", expand_distance=70.0)
    assert TreeSettings.from_config(cfg).steer == "rrt"
    assert TreeSettings.from_config(cfg).expand_step == 70.0


def test_near_selection_equals_full_hypot_with_ties() -> None:
    # The squared-distance pre-selection must give the full-matrix hypot answers exactly:
    # the first column of the smallest distance, and every column within the radius with its
    # hypot distance, including duplicated node positions (exact ties) and points at the
    # radius itself.
    from stipp_planner.planning.iig_tree import _nearest_columns, _within

    rng = np.random.default_rng(7)
    xy = rng.uniform(0, 500, (300, 2))
    xy[150:180] = xy[10:40]  # same positions as other nodes: exact ties
    pts = np.vstack([rng.uniform(0, 500, (40, 2)), xy[10:14], xy[20:22] + [100.0, 0.0]])
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    h = np.hypot(x[None, :] - pts[:, 0, None], y[None, :] - pts[:, 1, None])
    np.testing.assert_array_equal(_nearest_columns(x, y, pts), np.argmin(h, axis=1))
    for radius in (100.0, 37.5, 0.0):
        rows, cols, dist = _within(x, y, pts, radius)
        ref_rows, ref_cols = np.nonzero(h <= radius)
        np.testing.assert_array_equal(rows, ref_rows)
        np.testing.assert_array_equal(cols, ref_cols)
        np.testing.assert_array_equal(dist, h[ref_rows, ref_cols])
    assert np.count_nonzero(h[-2:] == 100.0) >= 1  # the radius itself is within
