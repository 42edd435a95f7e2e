"""Coverage patterns split among a fleet by phase."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import circle_pattern, polyline_length
from stipp_planner.planning.fleet_coverage import fleet_coverage_planners, rotate_pattern

BOUNDS = (0.0, 500.0, 0.0, 500.0)


def test_rotated_pattern_is_the_same_closed_tour() -> None:
    p = circle_pattern(BOUNDS)
    r = rotate_pattern(p, 0.25)
    assert polyline_length(r) == pytest.approx(polyline_length(p), rel=1e-12)
    np.testing.assert_allclose(r[0], r[-1])
    np.testing.assert_allclose(r[0], [250.0, 250.0 + 175.0], atol=1e-6)  # a quarter turn
    with pytest.raises(InvalidInputError, match=r"fraction in \[0, 1\)"):
        rotate_pattern(p, 1.0)


@pytest.mark.parametrize("pattern", ["circle", "lemniscate", "lawnmower"])
def test_each_vehicle_gets_the_single_vehicle_budget_from_its_phase(pattern: str) -> None:
    cfg = PlannerConfig()
    planners = fleet_coverage_planners(pattern, BOUNDS, cfg, 4)
    single = fleet_coverage_planners(pattern, BOUNDS, cfg, 1)[0]
    for p in planners:
        assert p.waypoints.shape == single.waypoints.shape
        np.testing.assert_allclose(p.waypoints[:, 2], single.waypoints[:, 2])
        assert polyline_length(p.waypoints[:, :2]) == pytest.approx(cfg.coverage_path_length)
    starts = np.array([p.start for p in planners])
    gaps = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1)) + 1e9 * np.eye(4)
    if pattern == "circle":  # the others cross themselves (see the module docstring)
        np.testing.assert_allclose(gaps.min(), np.hypot(175.0, 175.0))


def test_unknown_pattern() -> None:
    with pytest.raises(InvalidInputError, match="pattern in"):
        fleet_coverage_planners("spiral", BOUNDS, PlannerConfig(), 2)
