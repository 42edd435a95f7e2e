"""Vote-based path selection (Jadidi et al. 2019) against hand-worked trees."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.path_selection import (
    candidate_paths,
    dfs_preorder,
    path_votes,
    select_path,
)

#        0
#      /   \
#     1     2
#    / \     \
#   3   4     5
#   |         |
#   6         7
#             |
#             8
PARENTS = [-1, 0, 0, 1, 1, 2, 3, 5, 7]


def test_dfs_preorder_and_leaves() -> None:
    order, leaves = dfs_preorder(PARENTS)
    assert order == [0, 1, 3, 6, 4, 2, 5, 7, 8]
    assert leaves == [6, 4, 8]


def test_candidate_paths_drop_short_ones() -> None:
    # Longest path has 5 nodes; ceil(0.4 * 5) = 2, so paths with > 2 nodes stay (all here).
    assert candidate_paths(PARENTS, 0.4) == [[0, 1, 3, 6], [0, 1, 4], [0, 2, 5, 7, 8]]
    # ceil(0.7 * 5) = 4: only the 5-node path remains.
    assert candidate_paths(PARENTS, 0.7) == [[0, 2, 5, 7, 8]]
    assert candidate_paths([-1]) == [[0]]


def test_a_large_fraction_of_a_shallow_tree_keeps_the_longest_paths() -> None:
    # Two 4-node paths and a 3-node one: ceil(0.8 * 4) = 4 would keep no path (select_path
    # then raised on an empty vote); the longest are always kept.
    parents = [-1, 0, 1, 2, 0, 4, 5, 0, 7]
    assert candidate_paths(parents, 0.8) == [[0, 1, 2, 3], [0, 4, 5, 6]]
    assert candidate_paths([-1, 0], 0.9) == [[0, 1]]
    assert select_path(parents, np.arange(9.0), length_fraction=0.8, similarity=0.9) == [
        0, 4, 5, 6]


def _votes_reference(paths: list[list[int]], sim: float) -> list[int]:
    """Direct transcription of the rule: similar pairs vote for the longer path."""
    votes = [0] * len(paths)
    for i, j in itertools.combinations(range(len(paths)), 2):
        n = min(len(paths[i]), len(paths[j]))
        s = sum(a == b for a, b in zip(paths[i][:n], paths[j][:n], strict=True)) / n
        if s > sim:
            win, lose = (i, j) if len(paths[i]) > len(paths[j]) else (j, i)
            votes[win] += 1
            votes[lose] -= 1
        else:
            votes[i] += 1
            votes[j] += 1
    return votes


def test_votes_hand_worked() -> None:
    paths = [[0, 1, 3, 6], [0, 1, 4], [0, 2, 5, 7, 8]]
    # (p0, p1): shared 2 of 3 = 0.667 > 0.6 -> p0 longer: +1 / -1.
    # (p0, p2) and (p1, p2): shared 1 of 4 and 1 of 3 -> distinct: both +1.
    assert path_votes(paths, 0.6).tolist() == [2, 0, 2]
    assert path_votes(paths, 0.7).tolist() == [2, 2, 2]


def test_votes_match_reference_on_random_trees() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 40))
        parents = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
        paths = candidate_paths(parents, 0.4)
        assert path_votes(paths, 0.6).tolist() == _votes_reference(paths, 0.6)


def test_votes_match_reference_on_a_wide_tree() -> None:
    # A planning tree's shape: few levels, hundreds of leaves, many equal-length paths.
    rng = np.random.default_rng(5)
    parents = [-1]
    level = [0]
    for _ in range(6):
        nxt = []
        for _ in range(len(level) * 3):
            parents.append(int(rng.choice(level)))
            nxt.append(len(parents) - 1)
        level = nxt[:120]
    paths = candidate_paths(parents, 0.4)
    assert len(paths) > 200
    for sim in (0.3, 0.6, 0.9):
        assert path_votes(paths, sim).tolist() == _votes_reference(paths, sim)


def test_select_path_prefers_information_among_top_votes() -> None:
    info = np.array([0, 1, 1, 2, 2, 2, 3.0, 3.0, 2.5])
    # p0 and p2 tie at 2 votes; p0's leaf (6) has 3.0 > p2's leaf (8) 2.5.
    assert select_path(PARENTS, info) == [0, 1, 3, 6]
    info[8] = 4.0
    assert select_path(PARENTS, info) == [0, 2, 5, 7, 8]
    # p1 ([0, 1, 4]) is out-voted even with the most information.
    info[4] = 100.0
    assert select_path(PARENTS, info) == [0, 2, 5, 7, 8]


def test_select_path_is_a_max_vote_path_on_random_trees() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        n = int(rng.integers(2, 30))
        parents = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
        info = rng.uniform(0, 5, n)
        chosen = select_path(parents, info)
        paths = candidate_paths(parents)
        votes = path_votes(paths)
        top = [p for p, v in zip(paths, votes, strict=True) if v == votes.max()]
        assert chosen in top
        assert info[chosen[-1]] == max(info[p[-1]] for p in top)
        assert len(chosen) > math.ceil(0.4 * max(len(p) for p in paths)) or len(chosen) == 1


def test_root_only_tree() -> None:
    assert select_path([-1], [0.0]) == [0]


def test_errors() -> None:
    with pytest.raises(InvalidInputError, match="parents must hold at least the root"):
        dfs_preorder([])
    with pytest.raises(InvalidInputError, match=r"parents\[2\] must index an earlier node"):
        dfs_preorder([-1, 0, 2])
    with pytest.raises(InvalidInputError, match=r"information must have shape \(3,\)"):
        select_path([-1, 0, 0], [0.0, 1.0])
    with pytest.raises(InvalidInputError, match="information must be finite"):
        select_path([-1, 0], [0.0, np.nan])
    with pytest.raises(InvalidInputError, match=r"length_fraction must be in \[0, 1\)"):
        candidate_paths([-1, 0], 1.0)
    with pytest.raises(InvalidInputError, match=r"similarity must be in \[0, 1\)"):
        select_path([-1, 0], [0.0, 1.0], similarity=-0.1)
