r"""Final-map metrics of a survey: RMSE, mean posterior variance and NLPD over mission time.

Booth & Carpin, Section V ("Experimental Evaluation and Discussion", Table 1, Figure 3): the
final map of every planner is the GP posterior of all its samples under *the same*
spatiotemporal kernel (eq. 7: Matern-3/2 in space times RBF in time), a fair comparison
whatever the planner modelled while planning. It is evaluated on the query grid (25 x 25 cells
x 50 times over the mission) against the ground truth on that grid:

* RMSE at :math:`t_{max}`: the map at the last time index against the field at that time,
  :math:`\sqrt{\frac{1}{|V_K|}\sum_{i \in V_K} (\mu_{K,i} - f_{K,i})^2}`;
* RMSE over all times :math:`t_{all}`: the per-time RMSE :math:`\mathrm{RMSE}_k` of each time
  index's map against the field *at that time*, averaged over the :math:`n_t` indices;
* mean posterior variance :math:`\overline{V}` at :math:`t_{max}` and over all times (per-time
  means, averaged), of the latent field :math:`f`;
* NLPD, the negative log predictive density of the true field under the posterior,
  :math:`\frac{1}{|V_k|}\sum_i \tfrac12\log(2\pi\sigma^2_{k,i}) +
  \frac{(f_{k,i}-\mu_{k,i})^2}{2\sigma^2_{k,i}}` [nats per cell], at :math:`t_{max}` and averaged
  over times (not in the paper; a calibration check on the variance the planner optimises).

:math:`V_k` is the set of cells of time index :math:`k` where the truth is finite: NaN cells
(land in the ocean scenario) are excluded everywhere. The per-time curves are Figure 3's.

This module is ROS-free and shared by the headless experiments and the offline bag evaluator
(``stipp_planner evaluate``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP

__all__ = ["MapMetrics", "evaluate_map", "evaluate_samples", "final_map"]

#: Variances below this are treated as this in the NLPD [field units^2].
VARIANCE_FLOOR = 1e-12


@dataclass(frozen=True)
class MapMetrics:
    """Metrics of one final map on the evaluation grid.

    Attributes:
        rmse_t_max: RMSE at the last time index [field units].
        rmse_all: Per-time RMSE averaged over the time indices [field units].
        mean_variance_t_max: Mean posterior variance at the last time index [field units^2].
        mean_variance_all: Per-time mean variance averaged over time indices [field units^2].
        nlpd_t_max: NLPD at the last time index [nats per cell].
        nlpd_all: Per-time NLPD averaged over time indices [nats per cell].
        times: The grid's times, shape ``(nt,)`` [s of survey time].
        rmse_per_time: Per-time RMSE, shape ``(nt,)`` [field units].
        variance_per_time: Per-time mean variance, shape ``(nt,)`` [field units^2].
        nlpd_per_time: Per-time NLPD, shape ``(nt,)`` [nats per cell].
        valid_cells: Cells with a finite truth at each time, shape ``(nt,)`` [-].
        n_samples: Observations in the map (0 when only a map was given) [-].
        grid_shape: ``(nt, ny, nx)``.
        hyperparameters: The kernel the map was computed with (None for a given map).
        noise_in_nlpd: Whether the NLPD used the predictive variance of a new reading
            (latent variance + noise variance) instead of the latent variance.
        mean: The map's mean, shape ``(nt, ny, nx)`` (not in :meth:`to_dict`).
        variance: The map's latent variance, shape ``(nt, ny, nx)`` (not in :meth:`to_dict`).
    """

    rmse_t_max: float
    rmse_all: float
    mean_variance_t_max: float
    mean_variance_all: float
    nlpd_t_max: float
    nlpd_all: float
    times: np.ndarray
    rmse_per_time: np.ndarray
    variance_per_time: np.ndarray
    nlpd_per_time: np.ndarray
    valid_cells: np.ndarray
    n_samples: int = 0
    grid_shape: tuple[int, int, int] = (0, 0, 0)
    hyperparameters: GPHyperparameters | None = None
    noise_in_nlpd: bool = False
    mean: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)), repr=False,
                             compare=False)
    variance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)), repr=False,
                                 compare=False)

    @property
    def t_max(self) -> float:
        """The last evaluation time [s of survey time]."""
        return float(self.times[-1])

    def to_dict(self) -> dict[str, Any]:
        """Every metric and curve as plain JSON types (floats, ints, lists, strings)."""
        return {
            "rmse_t_max": float(self.rmse_t_max),
            "rmse_all": float(self.rmse_all),
            "mean_variance_t_max": float(self.mean_variance_t_max),
            "mean_variance_all": float(self.mean_variance_all),
            "nlpd_t_max": float(self.nlpd_t_max),
            "nlpd_all": float(self.nlpd_all),
            "t_max": self.t_max,
            "n_samples": int(self.n_samples),
            "grid_shape": [int(n) for n in self.grid_shape],
            "noise_in_nlpd": bool(self.noise_in_nlpd),
            "hyperparameters": (None if self.hyperparameters is None
                                else self.hyperparameters.to_dict()),
            "curves": {
                "times": [float(t) for t in self.times],
                "rmse": [float(v) for v in self.rmse_per_time],
                "mean_variance": [float(v) for v in self.variance_per_time],
                "nlpd": [float(v) for v in self.nlpd_per_time],
                "valid_cells": [int(v) for v in self.valid_cells],
            },
        }


def _as_cube(value: object, name: str, shape: tuple[int, int, int] | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected a numeric array (nt, ny, nx), received "
                                f"{type(value).__name__} ({exc})") from exc
    if arr.ndim != 3 or (shape is not None and arr.shape != shape):
        want = "(nt, ny, nx)" if shape is None else str(shape)
        raise InvalidInputError(f"{name}: expected shape {want}, received {arr.shape}")
    return arr


def evaluate_map(mean: np.ndarray, variance: np.ndarray, truth: np.ndarray,
                 times: np.ndarray, *, noise_variance: float | None = None,
                 n_samples: int = 0,
                 hyperparameters: GPHyperparameters | None = None) -> MapMetrics:
    """Metrics of a given map (mean and latent variance) against the truth.

    Args:
        mean: Posterior mean, shape ``(nt, ny, nx)`` [field units].
        variance: Posterior variance of the latent field, shape ``(nt, ny, nx)``
            [field units^2].
        truth: Ground truth on the same grid, shape ``(nt, ny, nx)``; NaN = excluded (land).
        times: Times of the ``nt`` indices, increasing, shape ``(nt,)`` [s]; the last is
            ``t_max``.
        noise_variance: If given, the NLPD uses ``variance + noise_variance`` (the density of
            a new noisy reading); if None, the latent variance (the truth is noise-free).
        n_samples: Observations behind the map (reported only).
        hyperparameters: Kernel behind the map (reported only).

    Returns:
        The metrics.

    Raises:
        InvalidInputError: On mismatched shapes, non-increasing times, a time index without a
            finite truth cell, or a NaN/negative mean or variance at a valid cell.
    """
    truth = _as_cube(truth, "truth", None)
    mean = _as_cube(mean, "mean", truth.shape)
    variance = _as_cube(variance, "variance", truth.shape)
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    nt = truth.shape[0]
    if times.shape != (nt,) or not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise InvalidInputError(f"times: expected {nt} finite increasing values, received "
                                f"{times.tolist()}")
    valid = np.isfinite(truth)
    counts = valid.reshape(nt, -1).sum(axis=1)
    if np.any(counts == 0):
        k = int(np.argmin(counts))
        raise InvalidInputError(f"truth: time index {k} (t = {times[k]:g} s) has no finite "
                                "cell; every time needs at least one cell that is not NaN")
    bad_mean = valid & ~np.isfinite(mean)
    if np.any(bad_mean):
        idx = tuple(int(i) for i in np.argwhere(bad_mean)[0])
        raise InvalidInputError(f"mean: expected finite values where the truth is finite, "
                                f"received {float(mean[idx])!r} at index {idx}")
    bad_var = valid & ~(np.isfinite(variance) & (variance >= 0.0))
    if np.any(bad_var):
        idx = tuple(int(i) for i in np.argwhere(bad_var)[0])
        raise InvalidInputError(f"variance: expected finite values >= 0 where the truth is "
                                f"finite, received {float(variance[idx])!r} at index {idx}")
    if noise_variance is not None and not (math.isfinite(noise_variance)
                                           and noise_variance > 0):
        raise InvalidInputError(f"noise_variance: expected a positive finite value or None, "
                                f"received {noise_variance!r}")

    sq_err = np.where(valid, (mean - truth) ** 2, 0.0).reshape(nt, -1)
    var_sum = np.where(valid, variance, 0.0).reshape(nt, -1)
    rmse_t = np.sqrt(sq_err.sum(axis=1) / counts)
    var_t = var_sum.sum(axis=1) / counts

    pred_var = variance + (0.0 if noise_variance is None else noise_variance)
    floored = valid & (pred_var < VARIANCE_FLOOR)
    if np.any(floored):
        warnings.warn(
            f"{int(floored.sum())} cells have a predictive variance below {VARIANCE_FLOOR:g}; "
            "the NLPD uses that floor there. Pass noise_variance to score noisy readings, or "
            "check the kernel's noise variance (it should be > 0)",
            RuntimeWarning, stacklevel=2)
    pred_var = np.maximum(pred_var, VARIANCE_FLOOR)
    with np.errstate(invalid="ignore"):
        nlpd_cell = 0.5 * np.log(2.0 * np.pi * pred_var) + (mean - truth) ** 2 / (2.0 * pred_var)
    nlpd_t = np.where(valid, nlpd_cell, 0.0).reshape(nt, -1).sum(axis=1) / counts

    return MapMetrics(
        rmse_t_max=float(rmse_t[-1]), rmse_all=float(rmse_t.mean()),
        mean_variance_t_max=float(var_t[-1]), mean_variance_all=float(var_t.mean()),
        nlpd_t_max=float(nlpd_t[-1]), nlpd_all=float(nlpd_t.mean()),
        times=times.copy(), rmse_per_time=rmse_t, variance_per_time=var_t,
        nlpd_per_time=nlpd_t, valid_cells=counts.astype(int), n_samples=int(n_samples),
        grid_shape=(int(truth.shape[0]), int(truth.shape[1]), int(truth.shape[2])),
        hyperparameters=hyperparameters, noise_in_nlpd=noise_variance is not None,
        mean=mean, variance=variance,
    )


def _as_samples(samples: object) -> np.ndarray:
    try:
        arr = np.asarray(samples, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"samples: expected a numeric array (n, 4) with columns x, y, "
                                f"t, value, received {type(samples).__name__} ({exc})") from exc
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise InvalidInputError(f"samples: expected shape (n, 4) with columns x, y, t, value, "
                                f"received {arr.shape}")
    return arr


def final_map(samples: np.ndarray, noise_variance: np.ndarray | float | None,
              hyperparameters: GPHyperparameters, grid: QueryGrid, *,
              prior_mean: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The final map: the GP posterior of every sample on the evaluation grid.

    Args:
        samples: Observations, shape ``(n, 4)``, columns ``x, y, t, value``
            [map units, map units, s, field units].
        noise_variance: Noise variance per sample (shape ``(n,)``), one for all, or None for
            ``hyperparameters.noise_variance`` [field units^2].
        hyperparameters: The survey's spatiotemporal kernel (the same for every planner).
        grid: Evaluation grid (paper: 25 x 25 x 50 over the mission).
        prior_mean: Constant prior mean of the field [field units].

    Returns:
        ``(mean, variance)``, each shape ``(nt, ny, nx)``; variance of the latent field.

    Raises:
        InvalidInputError: On a wrong shape, NaN/inf, or non-positive noise.
    """
    arr = _as_samples(samples)
    gp = SpatioTemporalGP(hyperparameters, mean=prior_mean)
    if arr.shape[0]:
        gp.add_observations(arr[:, :3], arr[:, 3], noise_variance=noise_variance)
    return gp.predict_grid(grid)


def evaluate_samples(samples: np.ndarray, noise_variance: np.ndarray | float | None,
                     hyperparameters: GPHyperparameters, truth: np.ndarray, grid: QueryGrid,
                     *, prior_mean: float = 0.0, noise_in_nlpd: bool = False) -> MapMetrics:
    """Compute a survey's final map from its samples and score it against the truth.

    Args:
        samples: Observations, shape ``(n, 4)``, columns ``x, y, t, value``.
        noise_variance: Per-sample noise variance ``(n,)``, a scalar, or None for
            ``hyperparameters.noise_variance`` [field units^2].
        hyperparameters: The survey's spatiotemporal kernel.
        truth: Ground truth on ``grid``, shape ``grid.shape`` = ``(nt, ny, nx)``; NaN = land.
        grid: Evaluation grid.
        prior_mean: Constant prior mean [field units].
        noise_in_nlpd: Score the NLPD against a new noisy reading (latent variance plus
            ``hyperparameters.noise_variance``) instead of the latent field.

    Returns:
        The metrics, with the map in ``mean`` and ``variance``.

    Raises:
        InvalidInputError: On wrong shapes or values (see :func:`final_map`,
            :func:`evaluate_map`).
    """
    if not isinstance(grid, QueryGrid):
        raise InvalidInputError(f"grid: expected a QueryGrid, received {type(grid).__name__}")
    truth = _as_cube(truth, "truth", grid.shape)
    mean, variance = final_map(samples, noise_variance, hyperparameters, grid,
                               prior_mean=prior_mean)
    return evaluate_map(
        mean, variance, truth, grid.ts,
        noise_variance=hyperparameters.noise_variance if noise_in_nlpd else None,
        n_samples=_as_samples(samples).shape[0], hyperparameters=hyperparameters)
