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
