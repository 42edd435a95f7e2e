"""How much the vehicles of a fleet duplicate each other: distance between simultaneous samples.

Multi-robot extension of Booth & Carpin's evaluation (Sec. "Experimental setting"). At every
sampling instant where two or more vehicles sampled, the distances between the samples of
every pair of different vehicles are taken; the measure is their mean over all such pairs and
instants. Small values mean the vehicles sample the same place at the same time (wasted
samples under a spatiotemporal kernel); large values mean they spread out.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from stipp_planner.errors import InvalidInputError

__all__ = ["mean_simultaneous_distance"]


def mean_simultaneous_distance(
    samples_X: ArrayLike, vehicle: ArrayLike, *, time_tolerance: float = 1e-6,  # noqa: N803
) -> float:
    """Mean distance between simultaneous samples of different vehicles [map units].

    Args:
        samples_X: Samples ``(x, y, t)`` of the whole fleet, shape ``(n, 3)``.
        vehicle: Vehicle index of each sample, shape ``(n,)``.
        time_tolerance: Samples within this time of each other are simultaneous [time units].

    Returns:
        The mean over pairs ``(a, b)`` of samples of different vehicles at the same instant of
        ``|xy_a - xy_b|``; ``nan`` if there is no such pair (one vehicle).

    Raises:
        InvalidInputError: If the shapes do not match.
    """
    X = np.asarray(samples_X, dtype=float).reshape(-1, 3)  # noqa: N806
    v = np.asarray(vehicle).reshape(-1)
    if v.shape[0] != X.shape[0]:
        raise InvalidInputError(
            f"mean_simultaneous_distance: {X.shape[0]} samples but {v.shape[0]} vehicle ids")
    order = np.argsort(X[:, 2], kind="stable")
    X, v = X[order], v[order]  # noqa: N806
    total, count = 0.0, 0
    start = 0
    for k in range(1, X.shape[0] + 1):
        if k < X.shape[0] and X[k, 2] - X[start, 2] <= time_tolerance:
            continue
        xs, vs = X[start:k], v[start:k]
        if np.unique(vs).size > 1:
            d = np.hypot(xs[:, None, 0] - xs[None, :, 0], xs[:, None, 1] - xs[None, :, 1])
            other = vs[:, None] != vs[None, :]
            iu = np.triu(other, 1)
            total += float(d[iu].sum())
            count += int(iu.sum())
        start = k
    return total / count if count else math.nan
