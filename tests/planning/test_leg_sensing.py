"""Continuous sensing along the legs: leg gain vs the dense joint gain, ``nodes`` equivalence.

The oracle is :func:`~stipp_planner.gp.reference.dense_information_gain` (eq. 10 by a direct
solve over every reading of a branch at once), with the readings of each leg rebuilt here from
the tree's nodes by the constant-speed rule, independently of the code under test.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel
from stipp_planner.gp.reference import dense_information_gain, dense_variance
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.iig_tree import PlanningTree, TreeSettings, grow_tree
from stipp_planner.planning.leg_sensing import LegSensing, extend_along_legs, leg_readings

BOUNDS = (0.0, 200.0, 0.0, 160.0)
GRID = QueryGrid.regular(BOUNDS, (0.0, 60.0), nx=8, ny=6, nt=12)
HYPER = GPHyperparameters(30.0, 20.0)
DT = 5.0
BASE = TreeSettings(step_length=60.0, sampling_interval=DT, near_radius=60.0, max_near=3,
                    max_iterations=25, max_wall_time=60.0, variance_threshold=None,
                    batch_size=4)


def _past(seed: int = 3, n: int = 8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 200, n), rng.uniform(0, 160, n),
                            np.linspace(0.0, 20.0, n)])


def _grow(sensing: LegSensing, kernel: str = "compiled", pruning: bool = False,
          candidate_xy: np.ndarray | None = None, **changes: object) -> PlanningTree:
    model = InformationModel(HYPER, _past(), GRID, kernel=kernel)
    settings = dataclasses.replace(BASE, sensing=sensing, pruning=pruning, **changes)
    return grow_tree(model, (100.0, 80.0, 20.0), bounds=BOUNDS, t_end=45.0,
                     rng=np.random.default_rng(11), settings=settings,
                     candidate_xy=candidate_xy)


def _branch_readings(tree: PlanningTree, node: int, count: object) -> np.ndarray:
    """Every reading on the branch to ``node``: ``count(leg_length)`` per leg, evenly."""
    path = tree.path_to(node)
    out = []
    for a, b in zip(path[:-1], path[1:], strict=True):
        p, c = tree.xyt[a], tree.xyt[b]
        r = count(math.hypot(c[0] - p[0], c[1] - p[1]))
        for j in range(1, r + 1):
            out.append(p + (c - p) * (j / r))
    return np.array(out).reshape(-1, 3)


@pytest.mark.parametrize("kernel", ["compiled", "torch"])
def test_leg_gain_is_the_dense_joint_gain_of_every_reading(kernel: str) -> None:
    tree = _grow(LegSensing("along_legs", sample_interval=1.0), kernel)
    assert tree.size > 20
    pts = GRID.points()
    past = _past()
    deep = 0
    for node in range(1, tree.size):
        z = _branch_readings(tree, node, lambda _length: 5)
        deep = max(deep, len(tree.path_to(node)) - 1)
        ref = dense_information_gain(HYPER, past, z, pts)
        assert tree.information[node] == pytest.approx(ref, rel=1e-9)
        var = dense_variance(HYPER, np.vstack([past, z]), pts)
        assert tree.mean_variance[node] == pytest.approx(var.mean(), rel=1e-9)
    assert deep >= 3  # branches of >= 15 readings, conditioned in order
    assert tree.readings == 5 * tree.evaluated


def test_leg_gain_is_not_a_sum_of_one_reading_gains() -> None:
    tree = _grow(LegSensing("along_legs", sample_interval=1.0))
    node = int(np.argmax([len(tree.path_to(i)) for i in range(tree.size)]))
    z = _branch_readings(tree, node, lambda _length: 5)
    pts, past = GRID.points(), _past()
    separate = sum(dense_information_gain(HYPER, past, zi[None, :], pts) for zi in z)
    # Readings 1 time unit apart share most of their information: the joint gain is smaller.
    assert tree.information[node] < 0.9 * separate


def test_spacing_gain_is_the_dense_joint_gain() -> None:
    spacing = 17.0
    tree = _grow(LegSensing("along_legs", sample_spacing=spacing))
    pts, past = GRID.points(), _past()

    def count(length: float) -> int:
        return max(1, math.ceil(length / spacing - 1e-9))

    readings = set()
    for node in range(1, tree.size):
        z = _branch_readings(tree, node, count)
        readings.add(count(float(np.hypot(*(tree.xyt[node, :2]
                                             - tree.xyt[tree.parents[node], :2])))))
        ref = dense_information_gain(HYPER, past, z, pts)
        assert tree.information[node] == pytest.approx(ref, rel=1e-9)
    assert len(readings) >= 2  # legs of different lengths take different numbers of readings


@pytest.mark.parametrize("pruning", [False, True])
@pytest.mark.parametrize("sensing", [LegSensing("along_legs", sample_interval=DT),
                                     LegSensing("along_legs", sample_spacing=1e6)])
def test_one_reading_per_leg_is_the_nodes_tree(pruning: bool, sensing: LegSensing) -> None:
    nodes = _grow(LegSensing(), pruning=pruning)
    legs = _grow(sensing, pruning=pruning)
    assert legs.size == nodes.size > 10
    for name in ("xyt", "parents", "cost", "information", "mean_variance", "closed"):
        np.testing.assert_array_equal(getattr(legs, name), getattr(nodes, name), err_msg=name)
    assert (legs.stop_reason, legs.iterations, legs.pruned, legs.evaluated, legs.readings) == (
        nodes.stop_reason, nodes.iterations, nodes.pruned, nodes.evaluated, nodes.readings)


def test_one_reading_per_leg_is_the_nodes_tree_on_a_candidate_set() -> None:
    cand = np.array([[x, y] for x in range(10, 200, 30) for y in range(10, 160, 30)], float)
    nodes = _grow(LegSensing(), pruning=True, candidate_xy=cand)
    legs = _grow(LegSensing("along_legs", sample_interval=DT), pruning=True, candidate_xy=cand)
    np.testing.assert_array_equal(legs.information, nodes.information)
    np.testing.assert_array_equal(legs.xyt, nodes.xyt)


def test_extend_along_legs_equals_readings_added_one_by_one() -> None:
    model = InformationModel(HYPER, _past(), GRID)
    root = model.root()
    start = np.array([[100.0, 80.0, 20.0], [100.0, 80.0, 20.0], [30.0, 30.0, 20.0]])
    end = np.array([[150.0, 80.0, 25.0], [100.0, 20.0, 25.0], [30.0, 31.0, 25.0]])
    counts = np.array([5, 3, 1])
    kids, readings = extend_along_legs(model, [root] * 3, start, end, counts)
    assert readings == 9
    for i in range(3):
        state = root
        for z in leg_readings(start[i], end[i], int(counts[i])):
            state = model.extend(state, z[None, :])[0]
        assert kids[i].gain == pytest.approx(state.gain, rel=1e-12)
        assert kids[i].depth == counts[i]
        np.testing.assert_array_equal(kids[i].point, end[i])


def test_leg_readings_end_at_the_child_and_counts() -> None:
    z = leg_readings(np.array([0.0, 0.0, 10.0]), np.array([30.0, 40.0, 15.0]), 5)
    np.testing.assert_allclose(z[:, 2], [11.0, 12.0, 13.0, 14.0, 15.0])
    np.testing.assert_allclose(z[0, :2], [6.0, 8.0])
    spacing = LegSensing("along_legs", sample_spacing=10.0)
    np.testing.assert_array_equal(spacing.counts(np.array([0.0, 10.0, 10.5, 100.0]), 5.0),
                                  [1, 1, 2, 10])
    np.testing.assert_array_equal(
        LegSensing("along_legs", sample_interval=0.5).counts(np.zeros(2), 5.0), [10, 10])
    np.testing.assert_array_equal(LegSensing().counts(np.zeros(3), 5.0), [1, 1, 1])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"sensing": "along_legs"}, "needs exactly one of sample_interval"),
    ({"sensing": "along_legs", "sample_interval": 1.0, "sample_spacing": 2.0},
     "needs exactly one of sample_interval"),
    ({"sample_interval": 1.0}, "apply only with sensing: along_legs"),
    ({"sensing": "along_legs", "sample_interval": 2.0}, "whole multiple"),
    ({"sensing": "along_legs", "sample_spacing": -1.0}, "sample_spacing must be a finite"),
    ({"sensing": "continuous"}, "sensing must be one of"),
])
def test_config_rejects_bad_sensing(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        PlannerConfig(**kwargs)


def test_config_builds_the_tree_sensing() -> None:
    cfg = PlannerConfig(sensing="along_legs", sample_interval=1.0)
    assert TreeSettings.from_config(cfg).sensing == LegSensing("along_legs", 1.0, 0.0)
    assert cfg.readings_per_leg == 5
    assert PlannerConfig(sensing="along_legs", sample_spacing=30.0).readings_per_leg == 4
    assert TreeSettings.from_config(PlannerConfig()).sensing == LegSensing()
    assert cfg.memory_estimate() > PlannerConfig().memory_estimate()


def test_tree_rejects_a_rate_that_does_not_divide_the_interval() -> None:
    with pytest.raises(InvalidInputError, match="whole multiple"):
        _grow(LegSensing("along_legs", sample_interval=2.0))
    with pytest.raises(InvalidInputError, match="sensing must be one of"):
        LegSensing("sometimes")
