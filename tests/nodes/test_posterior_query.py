"""The mapper's query_posterior rules (nodes.posterior_query), without DDS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.nodes.posterior_query import out_of_domain, query_problem


def a(*v: float) -> np.ndarray:
    return np.asarray(v, dtype=float)


@pytest.mark.parametrize("x,y,t,want", [
    (a(1, 2), a(1), a(1, 2), "x, y and t must have the same length, got 2, 1 and 2"),
    (a(), a(), a(), "empty query: give at least one point"),
    (a(1, 2, 3, 4), a(1, 2, 3, 4), a(1, 2, 3, 4), "too many points: 4 > max_query_points 3"),
    (a(1, math.nan), a(1, 2), a(1, 2), "x, y and t must be finite (no NaN or inf)"),
    (a(1, 2), a(1, 2), a(1, math.inf), "x, y and t must be finite (no NaN or inf)"),
    (a(1, 2e9), a(1, 2), a(1, 2), "|x| and |y| must be <= max_abs_coordinate 1e+09"),
    (a(1, 2), a(-1, 2), a(-5, 2), ""),
])
def test_a_request_is_refused_with_its_reason(x: np.ndarray, y: np.ndarray, t: np.ndarray,
                                              want: str) -> None:
    assert query_problem(x, y, t, 3, 1e9) == want


def test_points_outside_the_bounds_on_land_or_before_t0_are_flagged() -> None:
    x, y, t = a(50, 150, 50, 80, 50), a(50, 50, 50, 50, -1), a(0, 1, -0.5, 2, 3)
    bounds = (0.0, 100.0, 0.0, 100.0)
    assert out_of_domain(x, y, t, bounds, None).tolist() == [False, True, True, False, True]
    asked: list[tuple[float, float]] = []

    def water(px: float, py: float) -> bool:
        asked.append((px, py))
        return px < 70.0
    assert out_of_domain(x, y, t, bounds, water).tolist() == [False, True, True, True, True]
    assert asked == [(50.0, 50.0), (80.0, 50.0)]  # only the points inside are asked
