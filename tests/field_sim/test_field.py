"""ScalarField helpers: evaluation grid convention, bounds, segment validity."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_contract.errors import InvalidInputError
from stipp_field_sim.field import check_bounds, evaluation_grid, segment_is_valid
from stipp_field_sim.ocean import OceanField


def test_evaluation_grid_is_cell_centres() -> None:
    gx, gy = evaluation_grid((0.0, 500.0, 100.0, 200.0), nx=25, ny=4)
    assert gx.shape == gy.shape == (4, 25)
    np.testing.assert_allclose(gx[0], 10.0 + 20.0 * np.arange(25))
    np.testing.assert_allclose(gy[:, 0], [112.5, 137.5, 162.5, 187.5])


@pytest.mark.parametrize("bounds", [(0, 1, 2), (1.0, 0.0, 0.0, 1.0), (0, 1, 0, np.nan)])
def test_bad_bounds(bounds: tuple) -> None:
    with pytest.raises(InvalidInputError, match="bounds must be 4 finite numbers"):
        check_bounds(bounds)


def test_bad_grid_sizes() -> None:
    with pytest.raises(InvalidInputError, match="ny must be a positive integer, got 2.5"):
        evaluation_grid((0, 1, 0, 1), 3, 2.5)  # type: ignore[arg-type]


def test_segment_validity_detects_a_single_land_cell() -> None:
    x = np.linspace(0.0, 100.0, 11)
    frames = np.zeros((2, 11, 11))
    frames[:, 5, 5] = np.nan  # land cell centred at (50, 50), nearest-cell extent 45..55
    f = OceanField(frames, x, x, np.array([0.0, 1.0]))
    assert not segment_is_valid(f, (0.0, 0.0), (100.0, 100.0))
    assert segment_is_valid(f, (0.0, 0.0), (100.0, 40.0))
    assert not segment_is_valid(f, (0.0, 0.0), (120.0, 0.0))  # leaves the domain
    assert segment_is_valid(f, (10.0, 10.0), (10.0, 10.0))


def test_planner_and_vehicle_agree_on_the_ocean() -> None:
    """IIG-ST plans with the land mask field_sim uses: no leg is rejected by the vehicle."""
    from stipp_field_sim.field import field_region
    from stipp_field_sim.ocean import default_ocean_field
    from stipp_planner.planning.config import PlannerConfig
    from stipp_planner.planning.planners import make_planner
    from stipp_planner.simulation.simulated_survey import run_survey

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
