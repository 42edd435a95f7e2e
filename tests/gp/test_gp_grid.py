"""QueryGrid: cell centres, ordering convention and input checks."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid


def test_paper_default_grid() -> None:
    g = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (0.0, 100.0))
    assert (g.nx, g.ny, g.nt, g.size) == (25, 25, 50, 31_250)
    np.testing.assert_allclose(g.xs[:2], [10.0, 30.0])
    assert g.xs[-1] == 490.0 and g.ts[0] == 0.0 and g.ts[-1] == 100.0


def test_ordering_is_t_y_x_row_major() -> None:
    g = QueryGrid.regular((0.0, 3.0, 10.0, 12.0), (5.0, 6.0), nx=3, ny=2, nt=2)
    pts = g.points().reshape(g.nt, g.ny, g.nx, 3)
    for it in range(2):
        for iy in range(2):
            for ix in range(3):
                np.testing.assert_array_equal(pts[it, iy, ix], [g.xs[ix], g.ys[iy], g.ts[it]])
    np.testing.assert_array_equal(g.spatial_points, pts[0, :, :, :2].reshape(-1, 2))
    assert g.shape == (2, 2, 3)
    assert not g.xs.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bounds": (1.0, 0.0, 0.0, 1.0), "t_range": (0.0, 1.0)}, "xmax > xmin"),
        ({"bounds": (0.0, 1.0, 0.0, np.nan), "t_range": (0.0, 1.0)}, "expected finite bounds"),
        ({"bounds": (0.0, 1.0, 0.0, 1.0), "t_range": (1.0, 1.0)}, "expected t_range with t1 > t0"),
        ({"bounds": (0.0, 1.0, 0.0, 1.0), "t_range": (0.0, 1.0), "nx": 0}, "nx a positive int"),
        ({"bounds": (0.0, 1.0, 0.0, 1.0), "t_range": (0.0, 1.0), "nt": 2.5}, "nt a positive int"),
        ({"bounds": (0.0, 1.0), "t_range": (0.0, 1.0)}, r"expected bounds=\(xmin, xmax"),
    ],
)
def test_regular_rejects_bad_arguments(kwargs: dict, message: str) -> None:
    with pytest.raises(InvalidInputError, match=message):
        QueryGrid.regular(**kwargs)


def test_single_time_and_axis_checks() -> None:
    assert QueryGrid.regular((0, 1, 0, 1), (3.0, 3.0), nt=1).ts.tolist() == [3.0]
    with pytest.raises(InvalidInputError, match="QueryGrid.ts: expected at least one value"):
        QueryGrid(xs=[0.0], ys=[0.0], ts=[])
    with pytest.raises(InvalidInputError, match=r"QueryGrid.xs: expected a 1-D array, received "
                       r"shape \(2, 2\)"):
        QueryGrid(xs=np.ones((2, 2)), ys=[0.0], ts=[0.0])
    with pytest.raises(InvalidInputError, match="QueryGrid.ys: expected finite values"):
        QueryGrid(xs=[0.0], ys=[np.inf], ts=[0.0])
