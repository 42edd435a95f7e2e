"""The mapper node's parameter rules: what its values mean for the GP, checked together.

Booth & Carpin, Methods A-B: the mapper's GP is set by its hyperparameters (``sigma^2``,
``l_s``, ``l_t``, ``sigma_n^2``, the kernels); a long mission's bounded-cost GP by its policy;
the posterior grid by its size within ``max_memory_mb``. The node declares the parameters and
calls these on every update (:func:`check_mapper_parameters` in its on-set callback, so rclpy
rejects a bad value with the reason).

Pure (no rclpy).
"""

from __future__ import annotations

import math
from typing import Any

from stipp_contract.resources import check_memory, grid_message_bytes
from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.admission import GP_REFUSALS
from stipp_planner.gp.bounded import BoundedPolicy
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.validation import ValueLimits

__all__ = ["BOUNDED_PARAMS", "HYPER_PARAMS", "REFIT_FAILURES", "check_bounds",
           "check_grid_memory", "check_mapper_parameters", "hyperparameters_from_values",
           "limits_from_values", "policy_from_values"]

#: The parameters of the bounded-cost GP.
BOUNDED_PARAMS = ("bounded", "bounded_epsilon", "bounded_merge_fraction",
                  "bounded_max_observations")
#: The parameters that are GPHyperparameters fields (same names).
HYPER_PARAMS = ("spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance",
                "spatial_kernel", "spatial_nu", "temporal_kernel", "temporal_nu")


def hyperparameters_from_values(values: dict[str, Any]) -> GPHyperparameters:
    """GP hyperparameters from node parameter values (same names as the dataclass fields).

    Raises:
        InvalidInputError: If a value is invalid (message from :class:`GPHyperparameters`).
    """
    return GPHyperparameters(**{k: values[k] for k in HYPER_PARAMS})


def check_bounds(bounds: Any) -> tuple[float, float, float, float]:
    """Validate a ``[xmin, xmax, ymin, ymax]`` parameter.

    Raises:
        InvalidInputError: If it is not 4 finite numbers with min < max.
    """
    b = [float(v) for v in bounds]
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[0] >= b[1] or b[2] >= b[3]:
        raise InvalidInputError(f"bounds must be [xmin, xmax, ymin, ymax] with min < max, got {b}")
    return (b[0], b[1], b[2], b[3])


#: What a failed refit may raise; the last good hyperparameters are kept on any of them.
REFIT_FAILURES: tuple[type[BaseException], ...] = GP_REFUSALS


def limits_from_values(values: dict[str, Any]) -> ValueLimits:
    """The plausible sample ranges from node parameter values."""
    return ValueLimits(max_abs_value=values["max_abs_value"],
                       max_abs_coordinate=values["max_abs_coordinate"])


def check_grid_memory(values: dict[str, Any], n_observations: int = 0) -> None:
    """Refuse a posterior grid whose arrays would exceed ``max_memory_mb``.

    The Kronecker prediction holds about three ``n x (grid_nx grid_ny)`` float64 factors for
    ``n`` observations, then the ``FieldGrid`` message (:mod:`stipp_contract.resources`).

    Raises:
        ResourceLimitError: With the estimate and the limit.
    """
    nx, ny = values["grid_nx"], values["grid_ny"]
    nbytes = 24.0 * n_observations * nx * ny + grid_message_bytes(nx, ny)
    check_memory(nbytes, values["max_memory_mb"],
                 f"the {nx} x {ny} posterior grid"
                 + (f" with {n_observations} observations" if n_observations else ""),
                 "grid_nx or grid_ny")


def policy_from_values(values: dict[str, Any]) -> BoundedPolicy:
    """The bounded-cost policy from node parameter values.

    Raises:
        InvalidInputError: If a value is invalid (message from :class:`BoundedPolicy`).
    """
    return BoundedPolicy(epsilon=values["bounded_epsilon"],
                         merge_fraction=values["bounded_merge_fraction"],
                         max_observations=values["bounded_max_observations"])


def check_mapper_parameters(values: dict[str, Any]) -> None:
    """Validate the mapper's parameter values together (its on-set parameters callback).

    Raises:
        InvalidInputError: On an invalid GP, policy, bounds, prior mean or value limit.
        ConfigError: On a posterior grid over ``max_memory_mb`` (a ResourceLimitError).
    """
    hyperparameters_from_values(values)
    policy_from_values(values)
    check_bounds(values["bounds"])
    if not math.isfinite(values["prior_mean"]):
        raise InvalidInputError(f"prior_mean must be finite, got {values['prior_mean']}")
    limits_from_values(values)
    check_grid_memory(values)
