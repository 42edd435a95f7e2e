"""Vote-based selection of one path from a tree of sampling locations.

Booth & Carpin, Sec. "Path selection and planning": once the tree stops growing, a path is
chosen with the vote-based heuristic of Jadidi et al. (2019, IIG): a depth-first search lists
the root-to-leaf paths, paths shorter than a fraction of the longest are dropped, every pair
of remaining paths votes by their similarity ratio (shared prefix over the shorter length),
favouring the longer of two similar paths, and among the most-voted paths the most
informative one wins. The module knows nothing of the planner: it takes a parent array and a
per-node information value, so it works for any tree ("an orienteering problem within a tree
of sampling locations").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from stipp_planner.errors import InvalidInputError

__all__ = ["candidate_paths", "dfs_preorder", "path_votes", "select_path"]

#: Pairs per block of :func:`path_votes` (bounds its temporary arrays).
_VOTE_BLOCK_CELLS = 1 << 18


def _children(parents: Sequence[int]) -> list[list[int]]:
    n = len(parents)
    children: list[list[int]] = [[] for _ in range(n)]
    for node in range(1, n):
        p = int(parents[node])
        if not 0 <= p < node:
            raise InvalidInputError(
                f"parents[{node}] must index an earlier node (0 <= parent < {node}), got {p}"
            )
        children[p].append(node)
    return children


def dfs_preorder(parents: Sequence[int]) -> tuple[list[int], list[int]]:
    """Depth-first pre-order of a tree rooted at node 0, children in insertion order.

    Args:
        parents: ``parents[i]`` is the parent of node ``i`` (``parents[0]`` is ignored);
            every parent index precedes its child.

    Returns:
        ``(order, leaves)``: all nodes in pre-order, and the leaves in the order visited.

    Raises:
        InvalidInputError: If the tree is empty or a parent index is not an earlier node.
    """
    if len(parents) == 0:
        raise InvalidInputError("parents must hold at least the root, got an empty sequence")
    children = _children(parents)
    order: list[int] = []
    leaves: list[int] = []
    stack = [0]
    while stack:
        node = stack.pop()
        order.append(node)
        if children[node]:
            stack.extend(reversed(children[node]))
        else:
            leaves.append(node)
    return order, leaves


def _path_to_root(parents: Sequence[int], leaf: int) -> list[int]:
    path = [leaf]
    while path[-1] != 0:
        path.append(int(parents[path[-1]]))
    path.reverse()
    return path


def candidate_paths(parents: Sequence[int], length_fraction: float = 0.4) -> list[list[int]]:
    """Root-to-leaf paths (DFS leaf order) longer than a fraction of the longest.

    A path's length is its number of nodes, root included. Paths with length
    ``> ceil(length_fraction * longest)`` are kept, and always the longest ones (for a large
    fraction of a shallow tree, e.g. 0.8 of 4 nodes, that cut is the longest length itself and
    would keep none); a root-only tree yields ``[[0]]``.

    Args:
        parents: Parent array as in :func:`dfs_preorder`.
        length_fraction: Fraction in ``[0, 1)``.

    Returns:
        The kept paths, each a list of node indices from the root to a leaf.

    Raises:
        InvalidInputError: If ``length_fraction`` is outside ``[0, 1)`` or the tree malformed.
    """
    if not 0.0 <= length_fraction < 1.0:
        raise InvalidInputError(f"length_fraction must be in [0, 1), got {length_fraction}")
    _, leaves = dfs_preorder(parents)
    paths = [_path_to_root(parents, leaf) for leaf in leaves]
    longest = max(len(p) for p in paths)
    if longest == 1:
        return [[0]]
    cut = min(math.ceil(length_fraction * longest), longest - 1)
    return [p for p in paths if len(p) > cut]


def path_votes(paths: Sequence[Sequence[int]], similarity: float = 0.6) -> np.ndarray:
    r"""Pairwise votes of the IIG heuristic.

    For paths :math:`p_i, p_j` with lengths :math:`l_i, l_j`, the similarity ratio is
    :math:`s = |\{k \le \min(l_i, l_j) : p_i[k] = p_j[k]\}| / \min(l_i, l_j)`. If
    :math:`s >` ``similarity`` the two compete: the strictly longer one gains a vote and the
    other loses one (on equal length the later path wins, as in the IIG reference);
    otherwise both are distinct enough and both gain a vote.

    Every pair is compared (``n (n - 1) / 2`` of them, a few hundred thousand for the leaves
    of a 2,000-node tree): the paths are padded into one ``(n, longest)`` array and compared a
    block of rows against all rows at a time, instead of a Python loop over pairs (which took
    0.9 s for the 740 paths of a 1,000-node tree).

    Args:
        paths: Paths as node-index sequences.
        similarity: Similarity ratio threshold in ``[0, 1)``.

    Returns:
        Votes, shape ``(len(paths),)``, integer.
    """
    n = len(paths)
    votes = np.zeros(n, dtype=np.int64)
    if n < 2:
        return votes
    lengths = np.fromiter((len(p) for p in paths), np.int64, n)
    width = int(lengths.max())
    rows_of = [np.asarray(p, dtype=np.int64) for p in paths]
    low = min(int(r.min()) for r in rows_of if r.size) if width else 0
    # Padding of path i: low - 1 - i, equal to no node and to no other path's padding, so the
    # equal positions of two rows are the equal positions below min(l_i, l_j).
    nodes = np.repeat(low - 1 - np.arange(n, dtype=np.int64)[:, None], width, axis=1)
    for i, r in enumerate(rows_of):
        nodes[i, : r.size] = r
    block = max(1, _VOTE_BLOCK_CELLS // n)
    cols = np.arange(n)
    for i0 in range(0, n - 1, block):
        rows = slice(i0, min(i0 + block, n - 1))
        shared = np.zeros((rows.stop - rows.start, n), dtype=np.int64)
        for k in range(width):  # a pass per position: (block, n) arrays, no 3-d temporaries
            shared += nodes[rows, k, None] == nodes[None, :, k]
        similar = shared / np.minimum(lengths[rows, None], lengths[None, :]) > similarity
        pair = cols[None, :] > np.arange(rows.start, rows.stop)[:, None]  # j > i only
        # Similar: the strictly longer path +1, the other -1 (equal length: the later, j,
        # wins); distinct: both +1.
        i_wins = similar & (lengths[rows, None] > lengths[None, :])
        votes[rows] += np.count_nonzero(pair & (~similar | i_wins), axis=1) - np.count_nonzero(
            pair & similar & ~i_wins, axis=1)
        votes += np.count_nonzero(pair & ~i_wins, axis=0) - np.count_nonzero(pair & i_wins,
                                                                              axis=0)
    return votes


def select_path(
    parents: Sequence[int],
    information: ArrayLike,
    *,
    length_fraction: float = 0.4,
    similarity: float = 0.6,
) -> list[int]:
    """Choose one root-to-leaf path with the vote-based heuristic of Jadidi et al. (2019).

    Args:
        parents: Parent array of the tree (node 0 is the root).
        information: Cumulative information of each node's branch [nats], shape ``(n,)``;
            a path's information is that of its leaf.
        length_fraction: See :func:`candidate_paths`.
        similarity: See :func:`path_votes`.

    Returns:
        Node indices from the root to the chosen leaf (``[0]`` for a root-only tree). Ties in
        information go to the first path in depth-first order.

    Raises:
        InvalidInputError: If ``information`` does not have one finite value per node, or the
            tree or the parameters are malformed.
    """
    info = np.asarray(information, dtype=float)
    if info.shape != (len(parents),):
        raise InvalidInputError(
            f"information must have shape ({len(parents)},) (one value per node), "
            f"got {info.shape}"
        )
    if not np.all(np.isfinite(info)):
        raise InvalidInputError("information must be finite")
    if not 0.0 <= similarity < 1.0:
        raise InvalidInputError(f"similarity must be in [0, 1), got {similarity}")
    paths = candidate_paths(parents, length_fraction)
    votes = path_votes(paths, similarity)
    best = [paths[k] for k in np.flatnonzero(votes == votes.max())]
    gains = [info[p[-1]] for p in best]
    return list(best[int(np.argmax(gains))])
