"""The mapper's ``query_posterior`` rules: which requests it answers, which points it flags.

Booth & Carpin, Methods B (eq. 6-7): the posterior can be asked at any space-time point. A
request is refused with a reason (:func:`query_problem`) unless its arrays are equally long,
non-empty, at most ``max_query_points``, finite and plausible; an answered point outside the
bounds, on land or before survey time 0 gets the prior's values and is flagged
(:func:`out_of_domain`); :func:`answer_query` predicts and flags an admitted request.

Pure (no rclpy).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from stipp_planner.errors import StippError

__all__ = ["answer_query", "out_of_domain", "query_problem"]


def query_problem(x: np.ndarray, y: np.ndarray, t: np.ndarray, max_points: int,
                  max_abs_coordinate: float) -> str:
    """Why a ``query_posterior`` request is refused, or ``""`` if it is answered.

    Args:
        x: Query x (n,) [map units].
        y: Query y (n,) [map units].
        t: Query survey times (n,) [s].
        max_points: ``max_query_points``.
        max_abs_coordinate: Largest plausible ``|x|``, ``|y|`` [map units].
    """
    if not (x.size == y.size == t.size):
        return f"x, y and t must have the same length, got {x.size}, {y.size} and {t.size}"
    if x.size == 0:
        return "empty query: give at least one point"
    if x.size > max_points:
        return f"too many points: {x.size} > max_query_points {max_points}"
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(t))):
        return "x, y and t must be finite (no NaN or inf)"
    if max(np.max(np.abs(x)), np.max(np.abs(y))) > max_abs_coordinate:
        return f"|x| and |y| must be <= max_abs_coordinate {max_abs_coordinate:g}"
    return ""


def out_of_domain(x: np.ndarray, y: np.ndarray, t: np.ndarray, bounds: Sequence[float],
                  is_valid: Callable[[float, float], bool] | None) -> np.ndarray:
    """Per point (n,) bool: outside the bounds, on land (not ``is_valid``), or before t = 0."""
    xmin, xmax, ymin, ymax = bounds
    out = (x < xmin) | (x > xmax) | (y < ymin) | (y > ymax) | (t < 0.0)
    if is_valid is not None:
        out |= np.array([not out[i] and not is_valid(float(x[i]), float(y[i]))
                         for i in range(x.size)], dtype=bool)
    return out


def answer_query(gp: Any, x: np.ndarray, y: np.ndarray, t: np.ndarray,
                 bounds: Sequence[float], is_valid: Callable[[float, float], bool] | None,
                 logger: Any) -> tuple[list[float], list[float], list[bool], str]:
    """The posterior at an admitted request's points (:func:`query_problem` said ``""``).

    Args:
        gp: The mapper's GP (``predict(X)`` of ``n x 3`` survey-time inputs).
        x: Query x (n,) [map units].
        y: Query y (n,) [map units].
        t: Query survey times (n,) [s].
        bounds: ``(xmin, xmax, ymin, ymax)`` [map units].
        is_valid: The free-space predicate (False on land), or None.
        logger: Where flagged points are logged (rate-limited).

    Returns:
        ``(mean, variance, out_of_domain, error)`` as the response's lists; on a GP error
        (:class:`~stipp_planner.errors.StippError`) empty lists and its message.
    """
    try:
        mean, var = gp.predict(np.column_stack([x, y, t]))
    except StippError as exc:
        return [], [], [], str(exc)
    flags = out_of_domain(x, y, t, bounds, is_valid).tolist()
    n_out = int(np.count_nonzero(flags))
    if n_out:
        logger.warn(f"query_posterior: {n_out} of {x.size} points outside the domain "
                    f"{bounds} (or on land, or before t = 0): flagged in out_of_domain; their "
                    "values are the prior's", throttle_duration_sec=5.0)
    return mean.tolist(), var.tolist(), flags, ""
