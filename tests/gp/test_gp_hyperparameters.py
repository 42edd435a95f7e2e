"""GPHyperparameters: validation, copies and dict round trips."""

from __future__ import annotations

import math

import pytest

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.gp.hyperparameters import GPHyperparameters


def test_defaults_and_coercion() -> None:
    h = GPHyperparameters(30, 20)
    assert h.spatial_lengthscale == 30.0 and isinstance(h.spatial_lengthscale, float)
    assert (h.outputscale, h.noise_variance) == (1.0, 0.01)
    assert (h.spatial_kernel, h.spatial_nu, h.temporal_kernel) == ("matern", 1.5, "rbf")
    assert not h.is_spatial_only


@pytest.mark.parametrize(
    "field", ["spatial_lengthscale", "temporal_lengthscale", "outputscale", "noise_variance"]
)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "1.0", True])
def test_non_positive_or_non_finite_scales_rejected(field: str, bad: object) -> None:
    kwargs = {"spatial_lengthscale": 30.0, "temporal_lengthscale": 20.0, field: bad}
    with pytest.raises(InvalidInputError, match=f"{field}: expected a positive finite number"):
        GPHyperparameters(**kwargs)


def test_unknown_kernel_names_rejected() -> None:
    with pytest.raises(
        InvalidInputError, match=r"spatial_kernel: expected one of \['matern', 'rbf'\], "
        r"received 'exponential'"
    ):
        GPHyperparameters(30.0, 20.0, spatial_kernel="exponential")
    with pytest.raises(InvalidInputError, match=r"temporal_kernel: expected one of .*'periodic'"):
        GPHyperparameters(30.0, 20.0, temporal_kernel="periodic")


def test_unsupported_nu_rejected() -> None:
    with pytest.raises(InvalidInputError, match=r"spatial_nu: expected one of \(0.5, 1.5, 2.5\)"):
        GPHyperparameters(30.0, 20.0, spatial_nu=2.0)
    with pytest.raises(InvalidInputError, match=r"temporal_nu: expected one of"):
        GPHyperparameters(30.0, 20.0, temporal_nu="1.5")


def test_replace_spatial_only_and_round_trip() -> None:
    h = GPHyperparameters(30.0, 20.0, outputscale=2.0, spatial_nu=2.5)
    assert h.replace(temporal_lengthscale=50.0).temporal_lengthscale == 50.0
    s = h.spatial_only()
    assert s.temporal_kernel == "none" and s.is_spatial_only and s.spatial_nu == 2.5
    assert GPHyperparameters.from_dict(h.to_dict()) == h
    with pytest.raises(InvalidInputError, match=r"replace: expected field names .* \['ls'\]"):
        h.replace(ls=3.0)
    with pytest.raises(InvalidInputError, match="noise_variance: expected a positive"):
        h.replace(noise_variance=-0.1)


def test_from_dict_errors() -> None:
    with pytest.raises(ConfigError, match=r"received unknown \['lengthscale'\]"):
        GPHyperparameters.from_dict(
            {"spatial_lengthscale": 1.0, "temporal_lengthscale": 1.0, "lengthscale": 2.0}
        )
    with pytest.raises(ConfigError, match=r"expected required keys \['temporal_lengthscale'\]"):
        GPHyperparameters.from_dict({"spatial_lengthscale": 1.0})
    with pytest.raises(ConfigError, match="expected a dict, received list"):
        GPHyperparameters.from_dict([1.0, 2.0])  # type: ignore[arg-type]
