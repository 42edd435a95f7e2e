"""The one segment check (stipp_contract.segments) and free space from an occupancy grid."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_contract.segments import Region, grid_region, segment_is_valid


def stripe(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Free everywhere but a 1-unit stripe 50 <= x <= 51 for y < 80."""
    return ~((x >= 50.0) & (x <= 51.0) & (y < 80.0))


def test_a_leg_across_a_narrow_stripe_is_caught_at_fine_spacing() -> None:
    assert not segment_is_valid(stripe, (0.0, 10.0), (100.0, 10.0), spacing=0.25)
    # A coarse spacing steps over it: why the spacing comes from the mask's resolution.
    assert segment_is_valid(stripe, (0.0, 10.0), (100.0, 10.0), spacing=21.0)
    assert segment_is_valid(stripe, (0.0, 90.0), (100.0, 90.0), spacing=0.25)


def test_clearance_keeps_legs_away_from_blocked_space() -> None:
    leg = ((0.0, 85.0), (100.0, 85.0))  # 5 units above the stripe's end
    assert segment_is_valid(stripe, *leg, spacing=0.25, clearance=0.0)
    assert segment_is_valid(stripe, *leg, spacing=0.25, clearance=4.0)
    assert not segment_is_valid(stripe, *leg, spacing=0.25, clearance=6.0)


def test_grid_region_thresholds_unknown_and_edges() -> None:
    data = np.array([[0, 50, 100],
                     [-1, 70, 0]])  # row 0 is y in [0, 10), row 1 is y in [10, 20)
    r = grid_region(data, origin=(0.0, 0.0), resolution=10.0, occupied_threshold=65)
    x = np.array([5.0, 15.0, 25.0, 5.0, 15.0, 25.0, 30.0, -1.0])
    y = np.array([5.0, 5.0, 5.0, 15.0, 15.0, 20.0, 0.0, 5.0])
    # free, free (50 <= 65), blocked (100), unknown blocked, blocked (70), far corner free,
    # far x edge of an occupied cell blocked, off the grid blocked
    assert r.free(x, y).tolist() == [True, True, False, False, False, True, False, False]
    lenient = grid_region(data, (0.0, 0.0), 10.0, occupied_threshold=75, unknown_is_free=True)
    assert lenient.free(x, y).tolist() == [True, True, False, True, True, True, False, True]
    assert r.spacing == pytest.approx(2.5)
    assert r(5.0, 5.0) and not r(25.0, 5.0)
    assert not r.segment((5.0, 5.0), (5.0, 15.0))        # into the unknown cell
    assert r.segment((5.0, 5.0), (15.0, 5.0))


def test_intersection() -> None:
    a = Region(lambda x, y: np.asarray(x) < 10.0, spacing=1.0)
    b = Region(lambda x, y: np.asarray(y) < 10.0, spacing=0.5, clearance=2.0)
    c = a.intersect(b)
    assert c(5.0, 5.0) and not c(5.0, 15.0) and not c(15.0, 5.0)
    assert (c.spacing, c.clearance) == (0.5, 2.0)
    assert a.intersect(None) is a


def test_planner_and_vehicle_agree_on_the_ocean() -> None:
    """IIG-ST plans with the land mask field_sim uses: no leg is rejected by the vehicle."""
    from stipp_field_sim.field import field_region
    from stipp_field_sim.ocean import default_ocean_field
    from stipp_planner.planning.config import PlannerConfig
    from stipp_planner.planning.planners import make_planner
    from stipp_planner.planning.simulated_survey import run_survey

    field = default_ocean_field()
    config = PlannerConfig(t_max=56.0, sampling_interval=7.0, replanning_interval=14.0,
                           max_speed=330.0 / 7.0, planning_horizon=42.0, near_radius=330.0,
                           min_child_separation=16.5, max_iterations=60,
                           spatial_lengthscale=100.0, temporal_lengthscale=100.0,
                           grid_nx=12, grid_ny=12, grid_nt=8)
    start = (741.2913650547335, 525.0870593381978)
    for seed in range(3):
        planner = make_planner("IIG-ST", config, np.random.default_rng(0), bounds=field.bounds,
                               is_valid=field_region(field), seed=seed)
        # run_survey hands each plan to a Vehicle on the field: a leg across land raises.
        result = run_survey(planner, field, config, start=start,
                            rng=np.random.default_rng(seed), sensor_noise_variance=0.01)
        assert result.samples_X.shape[0] == 9 and result.stop == "t_max"
