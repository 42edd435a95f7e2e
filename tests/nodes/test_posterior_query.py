"""The mapper's query_posterior rules (nodes.posterior_query), without DDS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.nodes.posterior_query import answer_query, out_of_domain, query_problem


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


def test_an_answer_is_the_posterior_with_its_flags_and_a_gp_error_is_the_reason() -> None:
    from stipp_testing import LogLines

    from stipp_planner.gp.hyperparameters import GPHyperparameters
    from stipp_planner.gp.posterior import SpatioTemporalGP

    gp = SpatioTemporalGP(GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0))
    gp.add_observations(np.array([[50.0, 50.0, 0.0]]), np.array([2.0]))
    log = LogLines()
    x, y, t = np.array([50.0, 600.0]), np.array([50.0, 50.0]), np.array([0.0, 0.0])
    mean, var, flags, error = answer_query(gp, x, y, t, (0.0, 100.0, 0.0, 100.0), None, log)
    assert error == "" and flags == [False, True] and len(mean) == len(var) == 2
    assert mean[0] > 1.0 and var[0] < var[1]  # near the sample vs the prior far away
    assert log.lines[0][0] == "warn" and "1 of 2 points outside the domain" in log.lines[0][1]
    # The GP's own refusal (query_problem screens NaN first; the GP checks again).
    assert answer_query(gp, a(math.nan), a(0.0), a(0.0), (0.0, 100.0, 0.0, 100.0), None,
                        log) == ([], [], [], "X: expected finite values, received nan at "
                                             "index (0, 0)")
