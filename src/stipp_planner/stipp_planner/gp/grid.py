"""Space-time query grid: the product of a spatial grid of cell centres and a time grid.

Booth & Carpin, Methods A and Experimental setting: the posterior variance and the information
gain (eq. 10) are evaluated at a grid of query ("inducing") points, 25 x 25 in space times 50 time
steps = 31,250 points in the paper. The grid is a Cartesian product, which is what lets the
posterior exploit Kronecker structure: the cross-covariance between an observation and every grid
point factors into a spatial vector times a temporal vector.

Ordering convention: flattened grid arrays are ``(t, y, x)`` row-major, i.e. they reshape to
``(nt, ny, nx)``; point arrays have columns ``x, y, t`` like observation arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = ["QueryGrid"]


def _axis(value: object, name: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64).reshape(-1) if np.ndim(value) <= 1 else None
    if arr is None:
        raise InvalidInputError(
            f"QueryGrid.{name}: expected a 1-D array, received shape {np.shape(value)}"
        )
    if arr.size == 0:
        raise InvalidInputError(f"QueryGrid.{name}: expected at least one value, received none")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"QueryGrid.{name}: expected finite values, received {arr}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class QueryGrid:
    """Product grid ``ts x ys x xs`` of query points.

    Attributes:
        xs: Cell-centre x coordinates, shape ``(nx,)`` [map units].
        ys: Cell-centre y coordinates, shape ``(ny,)`` [map units].
        ts: Query times, shape ``(nt,)`` [time units].

    Raises:
        InvalidInputError: If an axis is empty, not 1-D or not finite.
    """

    xs: np.ndarray
    ys: np.ndarray
    ts: np.ndarray

    def __post_init__(self) -> None:
        for name in ("xs", "ys", "ts"):
            object.__setattr__(self, name, _axis(getattr(self, name), name))

    @classmethod
    def regular(
        cls,
        bounds: tuple[float, float, float, float],
        t_range: tuple[float, float],
        nx: int = 25,
        ny: int = 25,
        nt: int = 50,
    ) -> QueryGrid:
        """Regular grid: cell centres of an ``ny x nx`` partition of ``bounds``, ``nt`` times.

        Args:
            bounds: ``(xmin, xmax, ymin, ymax)`` of the domain [map units].
            t_range: ``(t0, t1)``; the ``nt`` times span it inclusively [time units].
            nx: Cells along x (paper: 25).
            ny: Cells along y (paper: 25).
            nt: Time steps (paper: 50).

        Returns:
            The grid.

        Raises:
            InvalidInputError: On empty or reversed bounds, or non-positive counts.
        """
        try:
            xmin, xmax, ymin, ymax = (float(v) for v in bounds)
            t0, t1 = (float(v) for v in t_range)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                "QueryGrid.regular: expected bounds=(xmin, xmax, ymin, ymax) and t_range=(t0, t1),"
                f" received bounds={bounds!r}, t_range={t_range!r}"
            ) from exc
        for name, count in (("nx", nx), ("ny", ny), ("nt", nt)):
            if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
                raise InvalidInputError(
                    f"QueryGrid.regular: expected {name} a positive integer, received {count!r}"
                )
        values = np.array([xmin, xmax, ymin, ymax, t0, t1])
        if not np.all(np.isfinite(values)) or not (xmax > xmin and ymax > ymin):
            raise InvalidInputError(
                "QueryGrid.regular: expected finite bounds with xmax > xmin and ymax > ymin, "
                f"received {bounds!r}"
            )
        if t1 < t0 or (nt > 1 and t1 == t0):
            raise InvalidInputError(
                f"QueryGrid.regular: expected t_range with t1 > t0 (t1 >= t0 when nt == 1), "
                f"received {t_range!r}"
            )
        xs = xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx
        ys = ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny
        ts = np.linspace(t0, t1, nt)
        return cls(xs=xs, ys=ys, ts=ts)

    @property
    def nx(self) -> int:
        """Number of x cells."""
        return int(self.xs.size)

    @property
    def ny(self) -> int:
        """Number of y cells."""
        return int(self.ys.size)

    @property
    def nt(self) -> int:
        """Number of times."""
        return int(self.ts.size)

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(nt, ny, nx)``: the shape of grid-valued results."""
        return (self.nt, self.ny, self.nx)

    @property
    def n_spatial(self) -> int:
        """Number of spatial cells ``ny * nx``."""
        return self.ny * self.nx

    @property
    def size(self) -> int:
        """Number of query points ``m = nt * ny * nx``."""
        return self.nt * self.ny * self.nx

    @property
    def spatial_points(self) -> np.ndarray:
        """Cell centres, shape ``(ny * nx, 2)``, columns ``x, y``, row ``iy * nx + ix``."""
        yy, xx = np.meshgrid(self.ys, self.xs, indexing="ij")
        return np.column_stack([xx.ravel(), yy.ravel()])

    def points(self) -> np.ndarray:
        """All query points, shape ``(m, 3)``, columns ``x, y, t``, rows ``(t, y, x)`` row-major.

        Returns:
            Points whose row ``(it * ny + iy) * nx + ix`` is ``(xs[ix], ys[iy], ts[it])``.
        """
        s = self.spatial_points
        return np.column_stack(
            [np.tile(s, (self.nt, 1)), np.repeat(self.ts, self.n_spatial)]
        )

    def __repr__(self) -> str:
        return (
            f"QueryGrid(nx={self.nx}, ny={self.ny}, nt={self.nt}, "
            f"x=[{self.xs[0]:g}, {self.xs[-1]:g}], y=[{self.ys[0]:g}, {self.ys[-1]:g}], "
            f"t=[{self.ts[0]:g}, {self.ts[-1]:g}])"
        )
