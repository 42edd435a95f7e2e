r"""Spatiotemporal scalar fields: the ground truth a survey reconstructs.

A :class:`ScalarField` is the function :math:`f(x, y, t)` of the paper's environmental model
(Booth & Carpin, Sec. III-A "Environmental Model": observations
:math:`y_i = f(x_i) + \varepsilon_i` on a space-time grid :math:`\mathcal{X}`). Concrete
fields are the advection-diffusion simulation (:mod:`stipp_field_sim.advection_diffusion`,
Sec. IV-A "Experimental setting") and gridded ocean rasters (:mod:`stipp_field_sim.ocean`,
Sec. IV-C "Ocean particulate mapping scenario").

Conventions shared by every field:

* Space is a rectangle ``bounds = (xmin, xmax, ymin, ymax)`` in map units, time an interval
  ``t_range = (t0, t1)`` in time units.
* ``value`` is vectorised (arguments broadcast together) and interpolated in space and time.
  Points outside ``bounds`` or on masked cells (land) give NaN; times outside ``t_range`` raise
  :class:`~stipp_contract.errors.OutOfDomainError` because there is no data to interpolate.
* Snapshots are sampled at the *cell centres* of an ``nx x ny`` partition of ``bounds``
  (:func:`evaluation_grid`), the same convention as the planner's ``QueryGrid.regular``; arrays
  are indexed ``[iy, ix]`` (row = y), i.e. shape ``(ny, nx)``.
* Values are scaled so that a zero-mean GP with unit prior variance is a sensible prior: by default
  each field is standardised to mean 0 and standard deviation 1 over its space-time volume
  (see ``offset``/``scale`` on the concrete classes to recover physical units).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from stipp_contract.errors import InvalidInputError, OutOfDomainError

if TYPE_CHECKING:
    from stipp_contract.segments import Region

__all__ = ["ScalarField", "check_bounds", "evaluation_grid", "field_region",
           "nearest_valid_point", "segment_is_valid"]

#: Relative slack on ``t_range`` so that times computed as ``t0 + k * dt`` are not rejected.
_T_SLACK = 1e-9


def check_bounds(bounds: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Validate a ``(xmin, xmax, ymin, ymax)`` rectangle.

    Args:
        bounds: Rectangle ``(xmin, xmax, ymin, ymax)`` [map units].

    Returns:
        The bounds as a tuple of Python floats.

    Raises:
        InvalidInputError: If it does not have 4 finite entries with ``xmin < xmax``,
            ``ymin < ymax``.
    """
    b = np.asarray(bounds, dtype=float)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or b[0] >= b[1] or b[2] >= b[3]:
        raise InvalidInputError(
            f"bounds must be 4 finite numbers (xmin, xmax, ymin, ymax) with xmin < xmax and "
            f"ymin < ymax, got {bounds!r}"
        )
    return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))


def evaluation_grid(
    bounds: tuple[float, float, float, float], nx: int = 25, ny: int = 25
) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres of a regular ``nx x ny`` partition of ``bounds``.

    This is the paper's evaluation grid (Sec. IV-B: "a 1/20 scale spatial resolution", i.e.
    25 x 25 for the 500 x 500 domain): ``x_i = xmin + (i + 1/2) (xmax - xmin) / nx``.

    Args:
        bounds: Rectangle ``(xmin, xmax, ymin, ymax)`` [map units].
        nx: Number of cells along x.
        ny: Number of cells along y.

    Returns:
        ``(X, Y)``, each of shape ``(ny, nx)`` [map units], as from ``np.meshgrid(xc, yc)``.

    Raises:
        InvalidInputError: If ``nx`` or ``ny`` is not a positive integer or bounds are invalid.
    """
    xmin, xmax, ymin, ymax = check_bounds(bounds)
    for name, n in (("nx", nx), ("ny", ny)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InvalidInputError(f"{name} must be a positive integer, got {n!r}")
    xc = xmin + (np.arange(nx) + 0.5) * (xmax - xmin) / nx
    yc = ymin + (np.arange(ny) + 0.5) * (ymax - ymin) / ny
    return np.meshgrid(xc, yc)


class ScalarField(ABC):
    """Abstract spatiotemporal scalar field :math:`f(x, y, t)`.

    Subclasses set the attributes in ``__init__`` and implement :meth:`value` and
    :meth:`_valid_cells`; snapshots and validity checks are shared.

    Attributes:
        bounds: ``(xmin, xmax, ymin, ymax)`` of the survey domain [map units].
        t_range: ``(t0, t1)`` of the available data [time units].
        units: Units of :meth:`value` (e.g. ``"1 (standardised)"``).
        name: Human-readable name of the quantity.
        times: Native time steps of the underlying data, shape ``(nt,)`` [time units].
        cell_size: Spatial resolution of the underlying data [map units]; used to check that
            straight segments do not cross masked cells.
    """

    bounds: tuple[float, float, float, float]
    t_range: tuple[float, float]
    units: str
    name: str
    times: np.ndarray
    cell_size: float

    @abstractmethod
    def value(self, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Field value at space-time points, interpolated in space and time.

        Args:
            x: x coordinates [map units], any shape broadcastable with ``y`` and ``t``.
            y: y coordinates [map units].
            t: Times [time units], within ``t_range``.

        Returns:
            Values of shape ``broadcast(x, y, t).shape`` [``units``]; NaN where
            :meth:`is_valid` is False.

        Raises:
            InvalidInputError: If coordinates are not finite or do not broadcast.
            OutOfDomainError: If a time lies outside ``t_range``.
        """

    @abstractmethod
    def _valid_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask of points (already inside bounds) that are not on masked cells."""

    def is_valid(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether points are inside ``bounds`` and not on masked cells (land).

        Args:
            x: x coordinates [map units], any shape broadcastable with ``y``.
            y: y coordinates [map units].

        Returns:
            Boolean array of shape ``broadcast(x, y).shape``; False for NaN coordinates.
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xmin, xmax, ymin, ymax = self.bounds
        with np.errstate(invalid="ignore"):
            inside = (xa >= xmin) & (xa <= xmax) & (ya >= ymin) & (ya <= ymax)
        out = np.zeros(xa.shape, dtype=bool)
        if np.any(inside):
            out[inside] = self._valid_cells(xa[inside], ya[inside])
        return out

    def snapshot(self, t: float, nx: int = 25, ny: int = 25) -> np.ndarray:
        """Ground truth on the evaluation grid at one time.

        Args:
            t: Time [time units], within ``t_range``.
            nx: Number of evaluation cells along x.
            ny: Number of evaluation cells along y.

        Returns:
            Array ``(ny, nx)`` of values at the cell centres of :func:`evaluation_grid`; NaN on
            masked cells.

        Raises:
            OutOfDomainError: If ``t`` lies outside ``t_range``.
        """
        return self.snapshots(np.array([t], dtype=float), nx, ny)[0]

    def snapshots(self, times: np.ndarray, nx: int = 25, ny: int = 25) -> np.ndarray:
        """Ground truth on the evaluation grid at several times.

        ``snapshots(field.times)`` gives the ground truth at every native time step.

        Args:
            times: Times, shape ``(nt,)`` [time units], within ``t_range``.
            nx: Number of evaluation cells along x.
            ny: Number of evaluation cells along y.

        Returns:
            Array ``(nt, ny, nx)``; NaN on masked cells.

        Raises:
            InvalidInputError: If ``times`` is not a 1-D array of finite numbers.
            OutOfDomainError: If a time lies outside ``t_range``.
        """
        ts = np.asarray(times, dtype=float)
        if ts.ndim != 1:
            raise InvalidInputError(f"times must be a 1-D array, got shape {ts.shape}")
        gx, gy = evaluation_grid(self.bounds, nx, ny)
        return self.value(gx[None, :, :], gy[None, :, :], ts[:, None, None])

    # Helpers for subclasses -------------------------------------------------------------

    def _broadcast_xyt(
        self, x: np.ndarray, y: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Broadcast and validate ``(x, y, t)``; raises for non-finite input or bad times."""
        try:
            xa, ya, ta = np.broadcast_arrays(
                np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(t, dtype=float)
            )
        except ValueError as exc:
            raise InvalidInputError(
                f"x, y, t must broadcast together, got shapes {np.shape(x)}, {np.shape(y)}, "
                f"{np.shape(t)}"
            ) from exc
        if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya)) and np.all(np.isfinite(ta))):
            raise InvalidInputError("x, y and t must be finite (no NaN or inf)")
        t0, t1 = self.t_range
        slack = _T_SLACK * max(1.0, abs(t1 - t0))
        if ta.size and (ta.min() < t0 - slack or ta.max() > t1 + slack):
            raise OutOfDomainError(
                f"time must lie in t_range [{t0:g}, {t1:g}] of field {self.name!r}, got values "
                f"in [{ta.min():g}, {ta.max():g}]"
            )
        return xa, ya, np.clip(ta, t0, t1)

    def __repr__(self) -> str:
        """Short description with domain and time range."""
        return (
            f"{type(self).__name__}(name={self.name!r}, bounds={self.bounds}, "
            f"t_range={self.t_range}, units={self.units!r})"
        )


def segment_is_valid(
    field: ScalarField, p0: np.ndarray, p1: np.ndarray, spacing: float | None = None,
    clearance: float = 0.0,
) -> bool:
    """Whether the straight segment ``p0 -> p1`` stays in valid (non-masked) cells.

    Points are checked every ``spacing`` (default: a quarter of the field's ``cell_size``), so a
    segment can only miss a masked cell by clipping one of its corners by less than that. The
    check is :func:`stipp_contract.segments.segment_is_valid`, the one the planner uses.

    Args:
        field: The field whose domain and mask are checked.
        p0: Start ``(x, y)`` [map units].
        p1: End ``(x, y)`` [map units].
        spacing: Distance between checked points [map units].
        clearance: Distance the segment must keep from masked cells [map units].

    Returns:
        True if every checked point satisfies :meth:`ScalarField.is_valid`.
    """
    from stipp_contract.segments import segment_is_valid as check

    step = 0.25 * field.cell_size if spacing is None else float(spacing)
    return check(field.is_valid, p0, p1, step, clearance)


def nearest_valid_point(
    field: ScalarField, x: float, y: float, clearance: float = 0.0,
    resolution: float | None = None,
) -> tuple[float, float]:
    """The point nearest ``(x, y)`` that is valid and at least ``clearance`` from invalid cells.

    Candidates are the nodes of a raster over ``bounds`` with spacing ``resolution`` (default:
    half the field's ``cell_size``); a node qualifies if it is valid and its distance to the
    nearest invalid node (or the domain edge's outside) exceeds ``clearance``. Used for the
    default start (the water nearest the domain centre) and to name a valid start in errors.

    Args:
        field: The field.
        x: Query x [map units].
        y: Query y [map units].
        clearance: Distance kept from masked cells [map units], ``>= 0``.
        resolution: Raster spacing [map units].

    Returns:
        ``(x, y)`` itself if it is valid and ``clearance`` is 0, else the nearest qualifying
        node.

    Raises:
        OutOfDomainError: If no point of the domain qualifies.
    """
    from scipy.ndimage import distance_transform_edt

    if clearance <= 0 and bool(field.is_valid(float(x), float(y))):
        return float(x), float(y)
    res = 0.5 * field.cell_size if resolution is None else float(resolution)
    xmin, xmax, ymin, ymax = field.bounds
    xs = np.linspace(xmin, xmax, max(2, int(np.ceil((xmax - xmin) / res)) + 1))
    ys = np.linspace(ymin, ymax, max(2, int(np.ceil((ymax - ymin) / res)) + 1))
    gx, gy = np.meshgrid(xs, ys)
    valid = np.asarray(field.is_valid(gx, gy), dtype=bool)
    if clearance > 0:
        dx, dy = xs[1] - xs[0], ys[1] - ys[0]
        valid &= distance_transform_edt(valid, sampling=(dy, dx)) > clearance
    if not np.any(valid):
        raise OutOfDomainError(
            f"no point of {field.name!r} is valid and {clearance:g} map units clear of masked "
            f"cells (land); lower the clearance or check the mask"
        )
    d2 = np.where(valid, (gx - x) ** 2 + (gy - y) ** 2, np.inf)
    k = int(np.argmin(d2))
    return float(gx.flat[k]), float(gy.flat[k])


def field_region(field: ScalarField, clearance: float = 0.0) -> Region:
    """The field's free space (domain minus land) as a :class:`~stipp_contract.segments.Region`.

    Legs are checked every quarter cell, as :func:`segment_is_valid` checks them.
    """
    from stipp_contract.segments import Region

    return Region(field.is_valid, 0.25 * field.cell_size, clearance)
