"""Coverage patterns keep their observation and exact path-length budgets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.coverage import (
    COVERAGE_PATTERNS,
    budgeted_waypoints,
    circle_pattern,
    coverage_waypoints,
    lawnmower_pattern,
    lemniscate_pattern,
    polyline_length,
)

BOUNDS = (0.0, 500.0, 0.0, 500.0)


@pytest.mark.parametrize("pattern", COVERAGE_PATTERNS)
def test_paper_budget_is_met_exactly(pattern: str) -> None:
    wp = coverage_waypoints(pattern, BOUNDS, 21, 1610.0, t0=0.0, sampling_interval=5.0,
                            max_step=100.0)
    assert wp.shape == (21, 3)
    assert polyline_length(wp) == pytest.approx(1610.0, rel=1e-9)
    np.testing.assert_allclose(wp[:, 2], 5.0 * np.arange(21))
    steps = np.hypot(*np.diff(wp[:, :2], axis=0).T)
    assert np.all(steps <= 100.0 + 1e-9)
    assert np.all((wp[:, 0] >= 0) & (wp[:, 0] <= 500) & (wp[:, 1] >= 0) & (wp[:, 1] <= 500))


def test_circle_waypoints_lie_on_the_circle_and_revisit() -> None:
    wp = coverage_waypoints("circle", BOUNDS, 21, 1610.0)
    r = np.hypot(wp[:, 0] - 250.0, wp[:, 1] - 250.0)
    np.testing.assert_allclose(r, 0.35 * 500.0, rtol=1e-4)
    # Equal chords on a circle mean equal angular steps; 1,610 units exceed one tour.
    ang = np.unwrap(np.arctan2(wp[:, 1] - 250.0, wp[:, 0] - 250.0))
    assert np.ptp(np.diff(ang)) < 1e-4
    assert ang[-1] - ang[0] > 2 * math.pi


def test_patterns_are_closed_and_shaped() -> None:
    for poly in (circle_pattern(BOUNDS), lemniscate_pattern(BOUNDS), lawnmower_pattern(BOUNDS)):
        np.testing.assert_allclose(poly[0], poly[-1])
    lem = lemniscate_pattern(BOUNDS, 0.4, resolution=4000)
    assert lem[:, 0].min() == pytest.approx(50.0, abs=1e-6)
    assert lem[:, 1].max() == pytest.approx(450.0, abs=1e-2)
    lawn = lawnmower_pattern(BOUNDS, lanes=3, margin_fraction=0.1)
    # 3 lanes of 400 plus 2 turns of 200, driven out and back.
    assert polyline_length(lawn) == pytest.approx(2 * (3 * 400 + 2 * 200))


def test_budget_longer_than_square_pattern_wraps_around() -> None:
    square = np.array([[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]], dtype=float)
    wp = budgeted_waypoints(square, 9, 800.0)
    assert polyline_length(wp) == pytest.approx(800.0)
    np.testing.assert_allclose(wp[0, :2], wp[-1, :2], atol=1e-9)


def test_errors() -> None:
    with pytest.raises(InvalidInputError, match="coverage budget needs steps of 161.0 map units"):
        coverage_waypoints("circle", BOUNDS, 11, 1610.0, max_step=100.0)
    with pytest.raises(InvalidInputError, match="coverage pattern must be one of"):
        coverage_waypoints("spiral", BOUNDS, 21, 1610.0)
    with pytest.raises(InvalidInputError, match="n_observations must be >= 2, got 1"):
        coverage_waypoints("circle", BOUNDS, 1, 1610.0)
    with pytest.raises(InvalidInputError, match="path_length must be finite and > 0"):
        coverage_waypoints("circle", BOUNDS, 21, 0.0)
    with pytest.raises(InvalidInputError, match="pattern must be closed"):
        budgeted_waypoints(np.array([[0, 0], [1, 0], [1, 1.0]]), 3, 2.0)
    with pytest.raises(InvalidInputError, match="bounds must be finite"):
        circle_pattern((0, -1, 0, 1))
    with pytest.raises(InvalidInputError, match=r"radius_fraction must be in \(0, 0.5\]"):
        circle_pattern(BOUNDS, 0.7)
    with pytest.raises(InvalidInputError, match="lanes must be >= 2, got 1"):
        lawnmower_pattern(BOUNDS, lanes=1)
