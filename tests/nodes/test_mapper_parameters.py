"""The mapper's parameter rules (nodes.mapper_parameters), without DDS."""

from __future__ import annotations

import math
from typing import Any

import pytest

from stipp_contract.errors import ResourceLimitError
from stipp_planner.errors import InvalidInputError
from stipp_planner.nodes.mapper_parameters import (
    check_bounds,
    check_mapper_parameters,
    hyperparameters_from_values,
    limits_from_values,
    policy_from_values,
)

VALUES: dict[str, Any] = {
    "spatial_lengthscale": 30.0, "temporal_lengthscale": 20.0, "outputscale": 1.0,
    "noise_variance": 0.01, "spatial_kernel": "matern", "spatial_nu": 1.5,
    "temporal_kernel": "rbf", "temporal_nu": 1.5, "bounded_epsilon": 1e-3,
    "bounded_merge_fraction": 0.1, "bounded_max_observations": 1500,
    "bounds": [0.0, 500.0, 0.0, 500.0], "prior_mean": 0.0, "max_abs_value": 1e6,
    "max_abs_coordinate": 1e9, "grid_nx": 25, "grid_ny": 25, "max_memory_mb": 4096.0,
}


def test_the_defaults_pass_and_build_the_gp_policy_and_limits() -> None:
    check_mapper_parameters(VALUES)
    assert hyperparameters_from_values(VALUES).spatial_lengthscale == 30.0
    assert policy_from_values(VALUES).max_observations == 1500
    assert limits_from_values(VALUES).max_abs_coordinate == 1e9
    assert check_bounds([0, 1, 2, 3]) == (0.0, 1.0, 2.0, 3.0)


@pytest.mark.parametrize("change,error,match", [
    ({"bounds": [0.0, 0.0, 0.0, 1.0]}, InvalidInputError, "bounds must be"),
    ({"bounds": [0.0, 1.0, 0.0]}, InvalidInputError, "bounds must be"),
    ({"prior_mean": math.nan}, InvalidInputError, "prior_mean must be finite, got nan"),
    ({"spatial_lengthscale": -1.0}, InvalidInputError, "spatial_lengthscale"),
    ({"grid_nx": 10_000, "grid_ny": 10_000}, ResourceLimitError, "posterior grid"),
])
def test_an_invalid_value_is_refused_with_its_name(change: dict[str, Any], error: type,
                                                   match: str) -> None:
    with pytest.raises(error, match=match):
        check_mapper_parameters(VALUES | change)
