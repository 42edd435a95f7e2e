r"""Dense float64 reference computations of the GP posterior and the information gain.

Textbook forms of Booth & Carpin eq. 5-6 and eq. 10, with no structure exploited: the full
``n x n`` Gram matrix is factorised from scratch and the cross-covariance to every query point is
formed explicitly (``n x m``). Slow and memory hungry on purpose; the tests and the benchmark use
them as the oracle for :mod:`~stipp_planner.gp.posterior` and :mod:`~stipp_planner.gp.information`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel

__all__ = ["dense_information_gain", "dense_posterior", "dense_variance"]


def _factor(hyper: GPHyperparameters, x: np.ndarray, noise: np.ndarray | float) -> np.ndarray:
    k = SeparableKernel(hyper)(x, x)
    k[np.diag_indices(x.shape[0])] += noise
    return scipy.linalg.cholesky(k, lower=True)


def dense_variance(
    hyper: GPHyperparameters,
    X: np.ndarray,  # noqa: N803
    points: np.ndarray,
    noise: np.ndarray | float | None = None,
) -> np.ndarray:
    """Latent posterior variance at ``points`` given observations at ``X`` (dense).

    Args:
        hyper: Hyperparameters.
        X: Observation inputs, shape ``(n, 3)``.
        points: Query points, shape ``(p, 3)``.
        noise: Noise variance(s); ``None`` uses ``hyper.noise_variance``.

    Returns:
        Variances, shape ``(p,)`` [field units^2].
    """
    kern = SeparableKernel(hyper)
    prior = kern.diag(points)
    if X.shape[0] == 0:
        return prior
    noise = hyper.noise_variance if noise is None else noise
    q = scipy.linalg.solve_triangular(_factor(hyper, X, noise), kern(X, points), lower=True)
    return prior - np.einsum("ap,ap->p", q, q)


def dense_posterior(
    hyper: GPHyperparameters,
    X: np.ndarray,  # noqa: N803
    y: np.ndarray,
    points: np.ndarray,
    mean: float = 0.0,
    noise: np.ndarray | float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and latent variance at ``points`` (dense).

    Args:
        hyper: Hyperparameters.
        X: Observation inputs, shape ``(n, 3)``.
        y: Observed values, shape ``(n,)``.
        points: Query points, shape ``(p, 3)``.
        mean: Constant prior mean.
        noise: Noise variance(s); ``None`` uses ``hyper.noise_variance``.

    Returns:
        ``(mean, variance)``, each shape ``(p,)``.
    """
    noise = hyper.noise_variance if noise is None else noise
    low = _factor(hyper, X, noise)
    alpha = scipy.linalg.cho_solve((low, True), y - mean)
    cross = SeparableKernel(hyper)(X, points)
    return mean + cross.T @ alpha, dense_variance(hyper, X, points, noise)


def dense_information_gain(
    hyper: GPHyperparameters,
    X: np.ndarray,  # noqa: N803
    Z: np.ndarray,  # noqa: N803
    points: np.ndarray,
    noise: float | None = None,
) -> float:
    """Eq. 10: sum over ``points`` of 1/2 [log var | X - log var | X, Z] [nats] (dense).

    Args:
        hyper: Hyperparameters.
        X: Conditioning observations, shape ``(n, 3)``.
        Z: Added observations, shape ``(k, 3)``.
        points: Query points, shape ``(p, 3)``.
        noise: Noise variance; ``None`` uses ``hyper.noise_variance``.

    Returns:
        The information gain [nats].
    """
    v0 = dense_variance(hyper, X, points, noise)
    v1 = dense_variance(hyper, np.vstack([X, Z]), points, noise)
    return float(0.5 * np.sum(np.log(v0) - np.log(v1)))
