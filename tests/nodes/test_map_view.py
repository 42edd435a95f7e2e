"""The map_view conversions (no DDS): OccupancyGrid scale, exact images, the samples cloud."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.nodes import map_view as mv


def test_occupancy_scale_is_linear_clipped_and_nan_unknown() -> None:
    values = np.array([[-3.0, -1.0, 0.0], [0.5, 1.0, np.nan]])
    got = mv.occupancy_data(values, -1.0, 1.0)
    assert got.dtype == np.int8
    assert got.tolist() == [[0, 0, 50], [75, 100, -1]]
    assert mv.occupancy_data(np.array([0.123]), 0.0, 1.0).tolist() == [12]


@pytest.mark.parametrize("value", [[1.0, 1.0], [2.0, 1.0], [0.0, math.inf], [0.0], [0, 1, 2]])
def test_bad_range_is_refused_with_the_value(value: list[float]) -> None:
    with pytest.raises(InvalidInputError, match=r"map_view_mean_range must be \[low, high\]"):
        mv.check_range("map_view_mean_range", value)


def test_square_cells_keep_a_square_grid_and_resample_rows_otherwise() -> None:
    square = np.arange(12.0).reshape(3, 4)
    got, res = mv.square_cells(square, (0.0, 40.0, 10.0, 40.0))
    assert got is square and res == 10.0
    tall = np.arange(8.0).reshape(2, 4)  # cells 10 x 25: rows become 5 of 10
    got, res = mv.square_cells(tall, (0.0, 40.0, 0.0, 50.0))
    assert res == 10.0 and got.shape == (5, 4)
    # New row centres 5, 15, 25, 35, 45 lie in source rows 0, 0, 1, 1, 1.
    assert got[:, 0].tolist() == [0.0, 0.0, 4.0, 4.0, 4.0]


def test_occupancy_msg_geometry_stamp_and_frame() -> None:
    values = np.linspace(-2, 2, 12).reshape(3, 4)
    msg = mv.occupancy_msg(values, (10.0, 50.0, -5.0, 25.0), (-2.0, 2.0), "map", 12.25)
    assert (msg.info.width, msg.info.height, msg.info.resolution) == (4, 3, 10.0)
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == (10.0, -5.0)
    assert msg.header.frame_id == "map"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    data = np.asarray(msg.data, dtype=np.int8).reshape(3, 4)
    np.testing.assert_array_equal(data, np.rint(100 * (values + 2) / 4))


def test_image_holds_the_exact_float32_values_row_major() -> None:
    rng = np.random.default_rng(0)
    values = rng.normal(size=(5, 7))
    msg = mv.image_msg(values, "map", 3.0)
    assert (msg.height, msg.width, msg.step, msg.encoding) == (5, 7, 28, "32FC1")
    assert msg.is_bigendian == 0
    back = np.frombuffer(bytes(msg.data), dtype="<f4").reshape(msg.height, msg.width)
    np.testing.assert_array_equal(back, values.astype(np.float32))


def test_cloud_keeps_the_newest_points_with_x_y_t_value() -> None:
    X = np.array([[1.0, 2.0, 0.5], [3.0, 4.0, 1.5], [5.0, 6.0, 2.5]])  # noqa: N806
    y = np.array([0.1, 0.2, 0.3])
    pts = mv.cloud_array(X, y, max_points=2)
    msg = mv.cloud_msg(pts, "map", 7.0)
    assert [f.name for f in msg.fields] == ["x", "y", "t", "value"]
    assert [f.offset for f in msg.fields] == [0, 4, 8, 12]
    assert (msg.width, msg.height, msg.point_step, msg.row_step) == (2, 1, 16, 32)
    back = np.frombuffer(bytes(msg.data), dtype="<f4").reshape(-1, 4)
    np.testing.assert_allclose(back, np.column_stack([X[1:], y[1:]]), rtol=1e-7)
    assert mv.cloud_array(X, y, max_points=0).shape == (0,)


def test_mean_variance_ignores_masked_cells() -> None:
    assert mv.mean_variance(np.array([[1.0, np.nan], [3.0, 2.0]])) == 2.0
    assert math.isnan(mv.mean_variance(np.full((2, 2), np.nan)))
