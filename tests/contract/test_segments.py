"""The one segment check (stipp_contract.segments) and free space from an occupancy grid.

The planner-and-vehicle check on the ocean world is in ``tests/field_sim/test_field.py``.
"""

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
