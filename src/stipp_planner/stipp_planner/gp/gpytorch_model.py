r"""The spatiotemporal GP in GPyTorch: exact model, hyperparameter fitting, LOVE variances.

Booth & Carpin, Methods B and E and the Experimental setting: the paper builds the separable
kernel in GPyTorch as
``ScaleKernel(MaternKernel(nu=1.5, active_dims=[0, 1]) * RBFKernel(active_dims=[2]))``
(eq. 7-8), fits its hyperparameters offline "using the baseline samples and a standard marginal
log likelihood function and the Adam optimizer in gpytorch", and evaluates posterior variances at
the query grid with LOVE (``gpytorch.settings.fast_pred_var``, Pleiss et al. 2018).

This module provides

- :class:`SpatioTemporalExactGP` and :func:`build_covar_module`: the model for every kernel
  choice of :class:`~.hyperparameters.GPHyperparameters` (``temporal_kernel="none"`` drops the
  time factor);
- :func:`fit_gp` / :func:`fit_hyperparameters`: exact marginal likelihood (Cholesky, float64),
  Adam, Interval constraints that keep every scale positive and within a data-derived range,
  optional log-normal lengthscale priors, warm start from a previous fit, bounded cost
  (``iterations`` and ``max_points``);
- :class:`LoveVarianceBackend`: grid variances through LOVE, the ``backend="love"`` of
  :class:`~.information.InformationModel`.

The LOVE trap and its fix. Stock GPyTorch 1.15 builds the prior covariance between all test points
(``ExactGP._get_test_prior_mean_and_covariances`` evaluates ``joint_covar[n:, n:]``): at the
paper's 31,250 query points that is a 31,250 x 31,250 matrix (11.8 GB, 11.5 s per call). LOVE only
needs its diagonal, so :class:`SpatioTemporalExactGP` overrides that documented hook and, when
``diagonal_test_covariance`` is set, returns ``DiagLinearOperator(k(x*, x*))`` instead (the same
change as the open upstream pull request cornellius-gp/gpytorch#2749). LOVE's mathematics, cache
and accuracy are unchanged; the benchmark measures this fixed form. For n <= 800 training points
GPyTorch's LOVE root is a Cholesky factor (``max_cholesky_size``), so float64 LOVE is exact to
rounding; float32 (GPyTorch's default, as in the paper) is accurate to about 1e-4 in variance.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import gpytorch
import numpy as np
import torch
from linear_operator.operators import DiagLinearOperator

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.validation import as_points, as_values

__all__ = [
    "FitBounds",
    "FitResult",
    "LoveVarianceBackend",
    "SpatioTemporalExactGP",
    "build_covar_module",
    "exact_gp_from_hyperparameters",
    "fit_gp",
    "fit_hyperparameters",
]

_DTYPES = {"float32": torch.float32, "float64": torch.float64}


def _spatial_kernel(hyper: GPHyperparameters, **kw: Any) -> gpytorch.kernels.Kernel:
    if hyper.spatial_kernel == "rbf":
        return gpytorch.kernels.RBFKernel(active_dims=[0, 1], **kw)
    return gpytorch.kernels.MaternKernel(nu=hyper.spatial_nu, active_dims=[0, 1], **kw)


def _temporal_kernel(hyper: GPHyperparameters, **kw: Any) -> gpytorch.kernels.Kernel | None:
    if hyper.temporal_kernel == "none":
        return None
    if hyper.temporal_kernel == "rbf":
        return gpytorch.kernels.RBFKernel(active_dims=[2], **kw)
    return gpytorch.kernels.MaternKernel(nu=hyper.temporal_nu, active_dims=[2], **kw)


def build_covar_module(
    hyper: GPHyperparameters,
    constraints: FitBounds | None = None,
    lengthscale_prior_std: float | None = None,
    dtype: torch.dtype = torch.float64,
) -> gpytorch.kernels.ScaleKernel:
    """GPyTorch kernel ``ScaleKernel(k_s(active_dims=[0, 1]) * k_t(active_dims=[2]))``.

    Values are initialised from ``hyper``.

    Args:
        hyper: Kernel choices and initial values.
        constraints: Interval bounds of the scales (``None``: positive, unbounded).
        lengthscale_prior_std: If given, log-normal priors on the lengthscales centred on the
            values in ``hyper`` with this standard deviation of the log.
        dtype: Parameter dtype. Values are set after the cast, as tensors of that dtype: set in
            float32 and cast later they would carry float32 rounding (about 1e-8 relative).

    Returns:
        The kernel.
    """
    s_kw: dict[str, Any] = {}
    t_kw: dict[str, Any] = {}
    o_kw: dict[str, Any] = {}
    if constraints is not None:
        s_kw["lengthscale_constraint"] = gpytorch.constraints.Interval(
            *constraints.spatial_lengthscale
        )
        t_kw["lengthscale_constraint"] = gpytorch.constraints.Interval(
            *constraints.temporal_lengthscale
        )
        o_kw["outputscale_constraint"] = gpytorch.constraints.Interval(*constraints.outputscale)
    if lengthscale_prior_std is not None:
        s_kw["lengthscale_prior"] = gpytorch.priors.LogNormalPrior(
            math.log(hyper.spatial_lengthscale), lengthscale_prior_std
        )
        t_kw["lengthscale_prior"] = gpytorch.priors.LogNormalPrior(
            math.log(hyper.temporal_lengthscale), lengthscale_prior_std
        )
    ks = _spatial_kernel(hyper, **s_kw)
    kt = _temporal_kernel(hyper, **t_kw)
    base: gpytorch.kernels.Kernel = ks if kt is None else ks * kt
    scale = gpytorch.kernels.ScaleKernel(base, **o_kw).to(dtype)
    ks.lengthscale = torch.tensor(hyper.spatial_lengthscale, dtype=dtype)
    if kt is not None:
        kt.lengthscale = torch.tensor(hyper.temporal_lengthscale, dtype=dtype)
    scale.outputscale = torch.tensor(hyper.outputscale, dtype=dtype)
    return scale


class SpatioTemporalExactGP(gpytorch.models.ExactGP):
    """Exact GP with constant mean and the separable kernel of eq. 7.

    Args:
        train_x: Training inputs ``(n, 3)`` (columns ``x, y, t``) or ``None``.
        train_y: Training targets ``(n,)`` or ``None``.
        likelihood: Gaussian likelihood.
        hyper: Kernel choices and initial values.
        constraints: Optional interval bounds (see :func:`build_covar_module`).
        lengthscale_prior_std: Optional log-normal lengthscale prior width.
        dtype: Parameter dtype (the likelihood is cast by the caller).

    Attributes:
        diagonal_test_covariance: When ``True``, predictions use only the diagonal of the
            test-test prior covariance (the LOVE fix described in the module docstring). Only
            marginal variances are then valid, not the predictive covariance matrix.
    """

    def __init__(
        self,
        train_x: torch.Tensor | None,
        train_y: torch.Tensor | None,
        likelihood: gpytorch.likelihoods.GaussianLikelihood,
        hyper: GPHyperparameters,
        constraints: FitBounds | None = None,
        lengthscale_prior_std: float | None = None,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__(train_x, train_y, likelihood)
        self.mean_module = gpytorch.means.ConstantMean().to(dtype)
        self.covar_module = build_covar_module(hyper, constraints, lengthscale_prior_std, dtype)
        self.hyper_template = hyper
        self.diagonal_test_covariance = False

    def forward(self, x: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        """Prior distribution at ``x`` ``(p, 3)``."""
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

    def _get_test_prior_mean_and_covariances(self, train_inputs, test_inputs, **kwargs):  # noqa: ANN001, ANN202, D102
        if not self.diagonal_test_covariance:
            return super()._get_test_prior_mean_and_covariances(
                train_inputs=train_inputs, test_inputs=test_inputs, **kwargs
            )
        # Only k(x*, x*)'s diagonal: LOVE's variance needs nothing else (gpytorch#2749).
        x_train, x_test = list(train_inputs)[0], list(test_inputs)[0]
        test_mean = self.mean_module(x_test)
        test_train = self.covar_module(x_test, x_train).to_dense()
        test_test = DiagLinearOperator(self.covar_module(x_test, diag=True))
        shape = torch.Size([x_test.shape[-2]])
        return (
            test_mean,
            test_test,
            test_train,
            torch.Size(),
            shape,
            gpytorch.distributions.MultivariateNormal,
        )

    def hyperparameters(self) -> GPHyperparameters:
        """Current values as :class:`GPHyperparameters` (kernel choices from the template)."""
        base = self.covar_module.base_kernel
        if self.hyper_template.temporal_kernel == "none":
            ks, lt = base, self.hyper_template.temporal_lengthscale
        else:
            ks, kt = base.kernels
            lt = float(kt.lengthscale.item())
        return self.hyper_template.replace(
            spatial_lengthscale=float(ks.lengthscale.item()),
            temporal_lengthscale=lt,
            outputscale=float(self.covar_module.outputscale.item()),
            noise_variance=float(self.likelihood.noise.item()),
        )


def exact_gp_from_hyperparameters(
    hyper: GPHyperparameters,
    X: np.ndarray | None = None,  # noqa: N803
    y: np.ndarray | None = None,
    mean: float = 0.0,
    dtype: str = "float64",
) -> SpatioTemporalExactGP:
    """An evaluation-mode :class:`SpatioTemporalExactGP` with fixed hyperparameters.

    Args:
        hyper: Hyperparameters.
        X: Training inputs ``(n, 3)`` or ``None``.
        y: Training targets ``(n,)`` or ``None`` (zeros if ``X`` is given without ``y``).
        mean: Constant mean [field units].
        dtype: ``"float64"`` or ``"float32"``.

    Returns:
        The model (with its likelihood as ``model.likelihood``), in eval mode.

    Raises:
        InvalidInputError: On an unknown dtype or invalid arrays.
    """
    tdtype = _dtype(dtype)
    likelihood = gpytorch.likelihoods.GaussianLikelihood(
        noise_constraint=gpytorch.constraints.GreaterThan(1e-12)
    ).to(tdtype)
    model = SpatioTemporalExactGP(None, None, likelihood, hyper, dtype=tdtype)
    likelihood.noise = torch.tensor(hyper.noise_variance, dtype=tdtype)
    model.mean_module.constant = torch.tensor(float(mean), dtype=tdtype)
    if X is not None:
        x = as_points(X, "X")
        yy = np.zeros(x.shape[0]) if y is None else as_values(y, "y", x.shape[0])
        model.set_train_data(
            torch.as_tensor(x, dtype=tdtype), torch.as_tensor(yy, dtype=tdtype), strict=False
        )
    model.eval()
    likelihood.eval()
    return model


class LoveVarianceBackend:
    """Grid posterior variances through GPyTorch LOVE (``fast_pred_var``), the paper's method.

    Each call sets the training inputs (``set_train_data``), which rebuilds LOVE's cache, and
    predicts at every grid point with only the diagonal test-test covariance (module docstring).

    Args:
        hyper: Hyperparameters.
        grid: Query grid.
        noise_variance: Observation noise variance [field units^2].
        dtype: ``"float32"`` (GPyTorch's default, as in the paper) or ``"float64"``.

    Raises:
        InvalidInputError: On an unknown dtype.
    """

    def __init__(
        self,
        hyper: GPHyperparameters,
        grid: QueryGrid,
        noise_variance: float,
        dtype: str = "float32",
    ) -> None:
        self.dtype = _dtype(dtype)
        self.hyper = hyper.replace(noise_variance=noise_variance)
        self.model = exact_gp_from_hyperparameters(self.hyper, dtype=dtype)
        self.model.diagonal_test_covariance = True
        self._x_grid = torch.as_tensor(grid.points(), dtype=self.dtype)

    def variance(self, X: np.ndarray) -> np.ndarray:  # noqa: N803
        """Latent posterior variance at every grid point given observations at ``X``.

        Args:
            X: Observation inputs, shape ``(n, 3)``.

        Returns:
            Variances, shape ``(m,)`` in grid order ``(t, y, x)`` [field units^2], float64.
        """
        if X.shape[0] == 0:
            return np.full(self._x_grid.shape[0], self.hyper.outputscale)
        tx = torch.as_tensor(X, dtype=self.dtype)
        self.model.set_train_data(tx, torch.zeros(tx.shape[0], dtype=self.dtype), strict=False)
        with torch.no_grad(), gpytorch.settings.fast_pred_var():
            var = self.model(self._x_grid).variance
        return var.to(torch.float64).numpy()


@dataclass(frozen=True)
class FitBounds:
    """Interval bounds ``(low, high)`` of the fitted scales (units as in GPHyperparameters)."""

    spatial_lengthscale: tuple[float, float]
    temporal_lengthscale: tuple[float, float]
    outputscale: tuple[float, float]
    noise_variance: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("spatial_lengthscale", "temporal_lengthscale", "outputscale",
                     "noise_variance"):
            lo, hi = (float(v) for v in getattr(self, name))
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
                raise InvalidInputError(
                    f"FitBounds.{name}: expected 0 < low < high, both finite, received "
                    f"{getattr(self, name)!r}"
                )
            object.__setattr__(self, name, (lo, hi))

    @classmethod
    def from_data(cls, X: np.ndarray, y: np.ndarray) -> FitBounds:  # noqa: N803
        """Default bounds from the data's extent and variance.

        Lengthscales within ``[1e-3, 10] x`` the spatial diagonal / time span, outputscale within
        ``[1e-3, 1e2] x var(y)``, noise within ``[1e-6, 10] x var(y)``.

        Args:
            X: Inputs ``(n, 3)``.
            y: Targets ``(n,)``.

        Returns:
            The bounds.
        """
        span = np.ptp(X, axis=0)
        ds = float(math.hypot(span[0], span[1])) or 1.0
        dt = float(span[2]) or 1.0
        vy = float(np.var(y)) or 1.0
        return cls(
            spatial_lengthscale=(1e-3 * ds, 10.0 * ds),
            temporal_lengthscale=(1e-3 * dt, 10.0 * dt),
            outputscale=(1e-3 * vy, 1e2 * vy),
            noise_variance=(1e-6 * vy, 10.0 * vy),
        )

    def clip(self, hyper: GPHyperparameters) -> GPHyperparameters:
        """Move each scale of ``hyper`` strictly inside its interval (for a warm start)."""
        changes = {}
        for name in ("spatial_lengthscale", "temporal_lengthscale", "outputscale",
                     "noise_variance"):
            lo, hi = getattr(self, name)
            # Geometric margin: an Interval constraint cannot represent its end points.
            margin = (hi / lo) ** 1e-3
            changes[name] = float(np.clip(getattr(hyper, name), lo * margin, hi / margin))
        return hyper.replace(**changes)


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_gp`.

    Attributes:
        hyper: Fitted hyperparameters (those of the lowest loss seen).
        mean: Fitted constant mean [field units].
        loss: Negative exact marginal log likelihood per observation at ``hyper`` [nats].
        iterations: Adam steps taken.
        n_points: Observations used (after the ``max_points`` cap).
        losses: Loss after every step.
    """

    hyper: GPHyperparameters
    mean: float
    loss: float
    iterations: int
    n_points: int
    losses: tuple[float, ...] = field(repr=False, default=())


def fit_gp(
    X: np.ndarray,  # noqa: N803
    y: np.ndarray,
    init: GPHyperparameters | None = None,
    iterations: int = 200,
    lr: float = 0.05,
    *,
    bounds: FitBounds | None = None,
    lengthscale_prior_std: float | None = None,
    max_points: int = 1000,
    rng: np.random.Generator | None = None,
    learn_mean: bool = True,
    init_mean: float | None = None,
) -> FitResult:
    """Fit hyperparameters by maximising the exact marginal likelihood with Adam (float64).

    The paper's protocol (Section V-B): fit offline on coverage samples; warm-start from the
    previous values for online refits during a survey.

    Args:
        X: Inputs, shape ``(n, 3)``, columns ``x, y, t``, ``n >= 2``.
        y: Observed values, shape ``(n,)``.
        init: Starting values and kernel choices (``None``: Matern-3/2 x RBF started at a fifth of
            the spatial diagonal and of the time span, ``var(y)`` and ``0.1 var(y)``). Values are
            clipped into ``bounds``.
        iterations: Adam steps (the cost bound: one Cholesky of ``n x n`` per step).
        lr: Adam learning rate (on the constraint-transformed parameters).
        bounds: Interval bounds (``None``: :meth:`FitBounds.from_data`).
        lengthscale_prior_std: If given, log-normal lengthscale priors centred on ``init``.
        max_points: At most this many observations are used: a random subset if ``rng`` is given,
            else the most recent ones (largest t).
        rng: Generator for the subset.
        learn_mean: Fit the constant mean too (else keep ``init_mean``).
        init_mean: Starting constant mean (``None``: ``mean(y)``).

    Returns:
        The fit (parameters at the lowest loss seen).

    Raises:
        InvalidInputError: On invalid arrays, fewer than 2 points, or bad settings.
    """
    x = as_points(X, "X")
    yy = as_values(y, "y", x.shape[0])
    if x.shape[0] < 2:
        raise InvalidInputError(
            f"fit_gp: expected at least 2 observations, received {x.shape[0]}"
        )
    for name, value in (("iterations", iterations), ("max_points", max_points)):
        if isinstance(value, bool) or not isinstance(value, int) or value < (
            0 if name == "iterations" else 2
        ):
            raise InvalidInputError(
                f"fit_gp: expected {name} an int >= {0 if name == 'iterations' else 2}, "
                f"received {value!r}"
            )
    if not (isinstance(lr, float | int) and math.isfinite(lr) and lr > 0):
        raise InvalidInputError(f"fit_gp: expected lr a positive number, received {lr!r}")
    if x.shape[0] > max_points:
        if rng is not None:
            idx = np.sort(rng.choice(x.shape[0], size=max_points, replace=False))
        else:
            idx = np.sort(np.argsort(x[:, 2], kind="stable")[-max_points:])
        x, yy = x[idx], yy[idx]
    if bounds is None:
        bounds = FitBounds.from_data(x, yy)
    if init is None:
        span = np.ptp(x, axis=0)
        vy = float(np.var(yy)) or 1.0
        init = GPHyperparameters(
            spatial_lengthscale=0.2 * (float(math.hypot(span[0], span[1])) or 1.0),
            temporal_lengthscale=0.2 * (float(span[2]) or 1.0),
            outputscale=vy,
            noise_variance=0.1 * vy,
        )
    elif not isinstance(init, GPHyperparameters):
        raise InvalidInputError(
            f"fit_gp: expected init a GPHyperparameters or None, received {type(init).__name__}"
        )
    init = bounds.clip(init)
    mean0 = float(np.mean(yy)) if init_mean is None else float(init_mean)

    tx = torch.as_tensor(x, dtype=torch.float64)
    ty = torch.as_tensor(yy, dtype=torch.float64)
    likelihood = gpytorch.likelihoods.GaussianLikelihood(
        noise_constraint=gpytorch.constraints.Interval(*bounds.noise_variance)
    ).double()
    model = SpatioTemporalExactGP(tx, ty, likelihood, init, bounds, lengthscale_prior_std)
    likelihood.noise = torch.tensor(init.noise_variance, dtype=torch.float64)
    model.mean_module.constant = torch.tensor(mean0, dtype=torch.float64)
    if not learn_mean:
        model.mean_module.raw_constant.requires_grad_(False)
    model.train()
    likelihood.train()
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(params, lr=float(lr))
    mll = gpytorch.mlls.ExactMarginalLogLikelihood(likelihood, model)
    losses: list[float] = []
    best_loss, best_state = math.inf, copy.deepcopy(model.state_dict())
    with gpytorch.settings.max_cholesky_size(max_points + 1):
        for _ in range(iterations):
            optimizer.zero_grad()
            loss = -mll(model(tx), ty)
            value = float(loss.item())
            if value < best_loss:
                best_loss, best_state = value, copy.deepcopy(model.state_dict())
            loss.backward()
            optimizer.step()
            losses.append(value)
        model.load_state_dict(best_state)
        if iterations == 0 or not math.isfinite(best_loss):
            with torch.no_grad():
                best_loss = float(-mll(model(tx), ty).item())
    return FitResult(
        hyper=model.hyperparameters(),
        mean=float(model.mean_module.constant.item()),
        loss=best_loss,
        iterations=iterations,
        n_points=int(x.shape[0]),
        losses=tuple(losses),
    )


def fit_hyperparameters(
    X: np.ndarray,  # noqa: N803
    y: np.ndarray,
    init: GPHyperparameters | None = None,
    iterations: int = 200,
    lr: float = 0.05,
    **kwargs: Any,
) -> GPHyperparameters:
    """Fitted hyperparameters only (see :func:`fit_gp` for the arguments and errors).

    Args:
        X: Inputs, shape ``(n, 3)``.
        y: Observed values, shape ``(n,)``.
        init: Starting values and kernel choices, or ``None``.
        iterations: Adam steps.
        lr: Adam learning rate.
        **kwargs: Further options of :func:`fit_gp`.

    Returns:
        The fitted hyperparameters.
    """
    return fit_gp(X, y, init=init, iterations=iterations, lr=lr, **kwargs).hyper


def _dtype(name: str) -> torch.dtype:
    if name not in _DTYPES:
        raise InvalidInputError(
            f"expected dtype in {list(_DTYPES)}, received {name!r}"
        )
    return _DTYPES[name]
