"""Pieces of the GP intake (gp.intake), without ROS (issue 25, batches of any size)."""

from __future__ import annotations

import numpy as np

from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.intake import IntakeSizer, exact_gp_bytes
from stipp_planner.gp.posterior import SpatioTemporalGP


def test_room_is_the_largest_size_whose_doubled_buffer_fits() -> None:
    sizer = IntakeSizer(max_memory_mb=4.0, grid_cells=25)
    room = sizer.room(0, 64)
    limit = 4.0 * 2**20
    assert exact_gp_bytes(room, 2 * room, 0, 25) <= limit
    assert exact_gp_bytes(room + 1, 2 * (room + 1), 0, 25) > limit
    assert 300 < room < 400
    assert sizer.room(room, 2 * room) == 0


def test_a_huge_batch_is_split_into_pieces_that_fit_memory_and_time() -> None:
    sizer = IntakeSizer(max_memory_mb=4096.0, grid_cells=625, budget_s=0.2, rate=1e-9)
    k = sizer.piece(100_000, 0, 64)
    assert 1 <= k < 100_000
    assert exact_gp_bytes(0, 64, k, 625) <= 4096.0 * 2**20
    assert sizer._cost(0, k) * sizer.rate <= 0.2  # noqa: SLF001 - the budget it applies
    assert sizer.piece(100_000, 5000, 8192) < k    # a larger GP: smaller pieces


def test_bounded_pieces_are_at_most_a_quarter_of_the_cap() -> None:
    sizer = IntakeSizer(max_memory_mb=4096.0, grid_cells=625)
    assert 1 <= sizer.piece(20_000, 1500, None, cap=1500) <= 375
    assert sizer.piece(20_000, 0, None, cap=40) == 10
    assert sizer.piece(0, 0, None, cap=1500) == 0


def test_the_rate_is_learnt_and_pieces_follow_it() -> None:
    sizer = IntakeSizer(max_memory_mb=4096.0, grid_cells=625, rate=1e-9)
    before = sizer.piece(100_000, 2000, 4096)
    for _ in range(10):
        sizer.took(2000, 100, 10.0)   # much slower than assumed
    assert sizer.piece(100_000, 2000, 4096) < before


def test_pieces_added_one_by_one_equal_one_block() -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(0.0, 100.0, (300, 3))  # noqa: N806
    y = np.sin(X[:, 0] / 40.0) * np.cos(X[:, 1] / 50.0) + 0.1 * rng.normal(size=300)
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
    one, pieces = SpatioTemporalGP(hyper), SpatioTemporalGP(hyper)
    one.add_observations(X, y)
    for lo in range(0, 300, 37):
        pieces.add_observations(X[lo:lo + 37], y[lo:lo + 37])
    q = rng.uniform(0.0, 100.0, (20, 3))
    for a, b in zip(one.predict(q), pieces.predict(q), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-10)


def test_pieces_equal_one_block_also_where_the_conditioning_guard_acts() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(0.0, 1.0, (40, 3))  # noqa: N806 - near-duplicates, contradicting values
    y = rng.choice([-1.0, 1.0], 40)
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
    one, pieces = SpatioTemporalGP(hyper), SpatioTemporalGP(hyper)
    one.add_observations(X, y, 1e-10)
    for lo in range(0, 40, 7):
        pieces.add_observations(X[lo:lo + 7], y[lo:lo + 7], 1e-10)
    assert one.conditioning_raised == pieces.conditioning_raised > 0
    np.testing.assert_allclose(one.noise_variances, pieces.noise_variances, rtol=1e-6)
    q = rng.uniform(-50.0, 50.0, (20, 3))
    np.testing.assert_allclose(one.predict(q)[0], pieces.predict(q)[0], rtol=1e-5, atol=1e-6)
