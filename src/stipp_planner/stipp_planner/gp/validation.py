"""Input checks shared by the GP modules: shapes, finiteness and positivity of user arrays.

Every public entry point of :mod:`stipp_planner.gp` funnels its arrays through these helpers, so a
wrong shape or a NaN fails early with an :class:`~stipp_planner.errors.InvalidInputError` that
names the argument, the expected form and what was received.
"""

from __future__ import annotations

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = ["as_points", "as_values", "as_noise"]


def as_points(value: object, name: str, columns: int = 3) -> np.ndarray:
    """Validate a point array of shape ``(k, columns)``.

    Args:
        value: Array-like; a single point of shape ``(columns,)`` is accepted as ``(1, columns)``.
        name: Argument name used in error messages.
        columns: Number of columns (3 for ``x, y, t``).

    Returns:
        A C-contiguous float64 copy of shape ``(k, columns)``.

    Raises:
        InvalidInputError: On a wrong shape, a non-numeric dtype, NaN or inf.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}: expected a numeric array of shape (k, {columns}), received "
            f"{type(value).__name__} ({exc})"
        ) from exc
    if arr.ndim == 1 and arr.shape[0] == columns:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != columns:
        raise InvalidInputError(
            f"{name}: expected an array of shape (k, {columns}) with columns x, y, t, "
            f"received shape {arr.shape}"
        )
    _check_finite(arr, name)
    return np.ascontiguousarray(arr)


def as_values(value: object, name: str, length: int) -> np.ndarray:
    """Validate a 1-D value array of a given length.

    Args:
        value: Array-like of shape ``(length,)``.
        name: Argument name used in error messages.
        length: Expected length.

    Returns:
        A float64 copy of shape ``(length,)``.

    Raises:
        InvalidInputError: On a wrong shape, NaN or inf.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}: expected a numeric array of shape ({length},), received "
            f"{type(value).__name__} ({exc})"
        ) from exc
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.shape != (length,):
        raise InvalidInputError(
            f"{name}: expected shape ({length},) (one value per point), received {arr.shape}"
        )
    _check_finite(arr, name)
    return arr


def as_noise(value: object, name: str, length: int, default: float) -> np.ndarray:
    """Validate per-observation noise variances (a scalar, an array or ``None``).

    Args:
        value: ``None`` (use ``default``), a positive scalar, or an array of shape ``(length,)``.
        name: Argument name used in error messages.
        length: Number of observations.
        default: Value used when ``value`` is ``None``.

    Returns:
        Float64 array of shape ``(length,)``, every entry positive and finite.

    Raises:
        InvalidInputError: On a wrong shape, NaN, inf or a non-positive entry.
    """
    if value is None:
        value = default
    arr = np.array(value, dtype=np.float64) if not np.isscalar(value) else None
    if arr is None:
        arr = np.full(length, float(value))  # type: ignore[arg-type]
    elif arr.ndim == 0:
        arr = np.full(length, float(arr))
    arr = as_values(arr, name, length)
    if np.any(arr <= 0.0):
        bad = arr[arr <= 0.0][0]
        raise InvalidInputError(
            f"{name}: expected positive noise variances [field units^2], received {bad!r}"
        )
    return arr


def _check_finite(arr: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        idx = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInputError(
            f"{name}: expected finite values, received {float(arr[tuple(idx)])!r} at index "
            f"{tuple(int(i) for i in idx)}"
        )
