"""The mapper's online hyperparameter refits: when one is due, and one refit that may fail.

Booth & Carpin fit the GP hyperparameters offline; on a robot the mapper may re-estimate them
from its training set every ``refit_period`` s of survey time (``refit_period`` 0: never) by
exact marginal likelihood, warm-started from the current ones
(:func:`~stipp_planner.gp.gpytorch_model.fit_hyperparameters`). A refit that fails (GPyTorch's
``NotPSDError`` is a ``RuntimeError``, :data:`~stipp_planner.nodes.mapper_parameters.
REFIT_FAILURES`) is counted and logged, and the last good hyperparameters stay.

No rclpy: the node asks :meth:`OnlineRefit.due`, then hands the training set and a rebuild
function to :meth:`OnlineRefit.run`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.nodes.mapper_parameters import REFIT_FAILURES

__all__ = ["OnlineRefit"]


class OnlineRefit:
    """Schedule and outcome of the mapper's refits (see the module docstring).

    Attributes:
        failures: Refits that failed so far (``refit_failures`` on ``/diagnostics``).
        last_t: Survey time of the last refit [s] (None: none yet).
    """

    def __init__(self) -> None:
        self.failures = 0
        self.last_t: float | None = None

    def due(self, period: float, n_observations: int, min_samples: int, now_t: float) -> bool:
        """Whether a refit is due now (it is then taken as done at ``now_t``).

        Args:
            period: ``refit_period`` [s]; 0 disables refits.
            n_observations: Observations in the GP.
            min_samples: ``refit_min_samples``.
            now_t: Survey time [s].
        """
        if period <= 0 or n_observations < min_samples:
            return False
        if self.last_t is not None and now_t - self.last_t < period:
            return False
        self.last_t = now_t
        return True

    def fitter(self, logger: Any) -> Callable[..., GPHyperparameters] | None:
        """The fitting function, or None (counted, logged) if its module cannot be loaded."""
        try:
            from stipp_planner.gp.gpytorch_model import fit_hyperparameters
        except ImportError as exc:
            self.failures += 1
            logger.error(f"online refits need stipp_planner.gp.gpytorch_model: {exc}",
                         throttle_duration_sec=60.0)
            return None
        return fit_hyperparameters

    def run(self, fit: Callable[..., GPHyperparameters], X: np.ndarray, y: np.ndarray,  # noqa: N803
            init: GPHyperparameters, iterations: int,
            rebuild: Callable[[GPHyperparameters], None],
            logger: Any) -> GPHyperparameters | None:
        """Fit on the training set and rebuild the GP with the result.

        Args:
            fit: From :meth:`fitter`.
            X: Training inputs, ``n x 3`` (x, y, survey time) [map units, s].
            y: Training values (n,) [field units].
            init: The current hyperparameters (the warm start).
            iterations: ``refit_iterations``.
            rebuild: Rebuilds the node's GP with new hyperparameters.
            logger: Where a failure is logged.

        Returns:
            The new hyperparameters, or None if the fit or the rebuild failed (counted,
            logged; the previous ones stay).
        """
        try:
            hyper = fit(X, y, init=init, iterations=iterations)
            rebuild(hyper)
        except REFIT_FAILURES as exc:  # GPyTorch's NotPSDError is a RuntimeError
            self.failures += 1
            logger.warn(f"hyperparameter refit failed, keeping the previous ones: "
                        f"{type(exc).__name__}: {exc}", throttle_duration_sec=30.0)
            return None
        return hyper
