"""Input checks shared by the GP modules: shapes, finiteness and positivity of user arrays.

Every public entry point of :mod:`stipp_planner.gp` funnels its arrays through these helpers, so a
wrong shape or a NaN fails early with an :class:`~stipp_planner.errors.InvalidInputError` that
names the argument, the expected form and what was received.

:class:`ValueLimits` and :func:`sample_problem` are the plausibility rules every place where
samples enter stipp applies (the nodes' sample gate, ``evaluate``, ``replay``): finite numbers
are not enough, a ``DBL_MAX`` value or a fill sentinel poisons a posterior as surely as a NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = ["PLAUSIBILITY_REASONS", "ValueLimits", "as_noise", "as_points", "as_values",
           "sample_problem", "screen_samples"]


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


#: Reasons :func:`sample_problem` gives, in the order its checks run.
PLAUSIBILITY_REASONS: tuple[str, ...] = ("non_finite", "bad_noise_variance",
                                         "implausible_position", "implausible_value")


@dataclass(frozen=True)
class ValueLimits:
    """Plausible magnitudes of a sample's numbers, beyond which it is poison, not data.

    Finite but absurd numbers (``DBL_MAX``, ``1e300``, the float fill sentinels ``-3.4e38`` and
    ``9.97e36`` of NetCDF and sensor drivers) pass a finiteness check and then overflow in the
    kernel, the Cholesky factor or the float32 ``posterior`` message. The defaults are generous
    for any survey: a field whose values reach 1e6 units should be rescaled anyway.

    Attributes:
        max_abs_value: Largest admissible ``|value|`` [field units].
        max_abs_coordinate: Largest admissible ``|x|``, ``|y|`` [map units] (UTM northings
            are below 1e7).
        max_noise_variance: Largest admissible noise variance [field units^2]; ``None`` for
            ``max_abs_value ** 2`` (a reading noisier than that carries no information).
    """

    max_abs_value: float = 1e6
    max_abs_coordinate: float = 1e9
    max_noise_variance: float | None = None

    def __post_init__(self) -> None:
        """Check that every limit is a positive finite number."""
        for name in ("max_abs_value", "max_abs_coordinate", "max_noise_variance"):
            v = getattr(self, name)
            if v is None and name == "max_noise_variance":
                continue
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InvalidInputError(f"{name}: expected a finite number > 0, received {v!r}")

    @property
    def noise_limit(self) -> float:
        """The effective noise-variance limit [field units^2]."""
        if self.max_noise_variance is not None:
            return float(self.max_noise_variance)
        return float(self.max_abs_value) ** 2


def sample_problem(x: float, y: float, t: float, value: float, noise_variance: float,
                   limits: ValueLimits | None = None) -> tuple[str, str] | None:
    """Why one sample is poison, or ``None`` if its numbers are plausible.

    Args:
        x: Position x [map units].
        y: Position y [map units].
        t: Time [s].
        value: Measured value [field units].
        noise_variance: Noise variance [field units^2].
        limits: The plausible ranges; :class:`ValueLimits` defaults if None.

    Returns:
        ``(reason, detail)`` with ``reason`` from :data:`PLAUSIBILITY_REASONS`, or ``None``.
    """
    lim = limits or ValueLimits()
    # Fast path for plain plausible numbers (the gate runs this per sample, 10^4 per second on
    # fast sensors): the same rules as below, without building the dicts of the error message.
    try:
        isfinite, coord = math.isfinite, lim.max_abs_coordinate
        if (isfinite(t) and isfinite(x) and isfinite(y) and isfinite(value)
                and 0.0 < noise_variance <= lim.noise_limit and abs(x) <= coord
                and abs(y) <= coord and abs(value) <= lim.max_abs_value):
            return None
    except (TypeError, ValueError, OverflowError):
        pass  # not plain numbers: the general path below says why
    numbers = {"x": x, "y": y, "t": t, "value": value, "noise_variance": noise_variance}
    try:
        floats = {k: float(v) for k, v in numbers.items()}
    except (TypeError, ValueError):
        return "non_finite", f"not numbers: {numbers!r}"
    bad = [k for k, v in floats.items() if not math.isfinite(v)]
    if bad:
        return "non_finite", ", ".join(f"{k}={floats[k]}" for k in bad)
    nv = floats["noise_variance"]
    if not nv > 0.0:
        return "bad_noise_variance", f"noise_variance {nv:g} must be > 0"
    if nv > lim.noise_limit:
        return ("bad_noise_variance",
                f"noise_variance {nv:g} is above the plausible limit {lim.noise_limit:g}")
    if max(abs(floats["x"]), abs(floats["y"])) > lim.max_abs_coordinate:
        return ("implausible_position", f"position ({floats['x']:g}, {floats['y']:g}) is beyond "
                f"|x|, |y| <= max_abs_coordinate {lim.max_abs_coordinate:g}")
    if abs(floats["value"]) > lim.max_abs_value:
        return ("implausible_value", f"value {floats['value']:g} is beyond |value| <= "
                f"max_abs_value {lim.max_abs_value:g} (a fill value or a sensor fault?)")
    return None


def screen_samples(X: np.ndarray, y: np.ndarray, noise: np.ndarray | None = None,  # noqa: N803
                   limits: ValueLimits | None = None
                   ) -> tuple[np.ndarray, dict[str, int], list[str]]:
    """Split samples into plausible ones and poison, per sample (:func:`sample_problem`).

    Args:
        X: Inputs, shape ``(n, 3)``, columns ``x, y, t`` [map units, s].
        y: Values, shape ``(n,)`` [field units].
        noise: Noise variances, shape ``(n,)``; ``None`` checks a nominal 1.0.
        limits: The plausible ranges.

    Returns:
        ``(keep, counts, details)``: a boolean mask of shape ``(n,)``, the number of rejected
        samples by reason, and the detail of the first rejection of each reason.
    """
    X = np.asarray(X, dtype=float).reshape(-1, 3)  # noqa: N806
    y = np.asarray(y, dtype=float).reshape(-1)
    n = X.shape[0]
    if y.shape[0] != n:
        raise InvalidInputError(f"y: expected shape ({n},), received {y.shape}")
    nv = np.ones(n) if noise is None else np.asarray(noise, dtype=float).reshape(-1)
    keep = np.ones(n, dtype=bool)
    counts: dict[str, int] = {}
    details: list[str] = []
    for i in range(n):
        verdict = sample_problem(X[i, 0], X[i, 1], X[i, 2], y[i], nv[i], limits)
        if verdict is not None:
            keep[i] = False
            if verdict[0] not in counts:
                details.append(f"{verdict[0]}: {verdict[1]}")
            counts[verdict[0]] = counts.get(verdict[0], 0) + 1
    return keep, counts, details
