"""Point sensor: exact values plus seeded Gaussian noise, typed errors off the domain."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_contract.errors import InvalidInputError, OutOfDomainError
from stipp_contract.sample import Sample
from stipp_field_sim.ocean import OceanField
from stipp_field_sim.sensor import PointSensor


def linear_field() -> OceanField:
    """Linear field 0.01 x + 0.02 y + 0.1 t on [0, 1000]^2 x [0, 50], land at cells 5..6."""
    x = np.linspace(0.0, 1000.0, 11)
    y = np.linspace(0.0, 1000.0, 11)
    t = np.array([0.0, 25.0, 50.0])
    frames = 0.01 * x[None, None, :] + 0.02 * y[None, :, None] + 0.1 * t[:, None, None]
    frames = np.array(frames)
    frames[:, 5:7, 5:7] = np.nan
    return OceanField(frames, x, y, t, standardise=False, name="linear", physical_units="u")


def test_noise_free_sample_is_the_field_value() -> None:
    f = linear_field()
    s = PointSensor(f, 0.0, np.random.default_rng(0)).measure(120.0, 340.0, 12.5)
    assert s == Sample(x=120.0, y=340.0, t=12.5, value=pytest.approx(1.2 + 6.8 + 1.25),
                       noise_variance=0.0)


def test_noise_is_drawn_from_the_given_generator() -> None:
    f = linear_field()
    sensor = PointSensor(f, 0.25, np.random.default_rng(42))
    got = np.array([sensor.measure(100.0, 100.0, 10.0).value for _ in range(5)])
    expected = 0.01 * 100 + 0.02 * 100 + 0.1 * 10 + np.random.default_rng(42).normal(0, 0.5, 5)
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_noise_statistics() -> None:
    f = linear_field()
    sensor = PointSensor(f, 0.04, np.random.default_rng(7))
    vals = np.array([sensor.measure(300.0, 200.0, 0.0).value for _ in range(4000)]) - 7.0
    # Standard errors: mean 0.2/sqrt(n) = 0.0032, variance 0.04*sqrt(2/n) = 0.0009.
    assert abs(vals.mean()) < 5 * 0.0032
    assert abs(vals.var() - 0.04) < 5 * 0.0009


@pytest.mark.parametrize(
    "xyt,error,message",
    [
        ((-1.0, 10.0, 0.0), OutOfDomainError, r"cannot sample at \(-1, 10\): outside the bounds"),
        ((550.0, 550.0, 0.0), OutOfDomainError, "on a masked \\(land\\) cell"),
        ((10.0, 10.0, 60.0), OutOfDomainError, r"time must lie in t_range \[0, 50\]"),
        ((np.nan, 10.0, 0.0), InvalidInputError, "x, y, t must be finite"),
        (("a", 10.0, 0.0), InvalidInputError, "x, y, t must be numbers"),
    ],
)
def test_measure_errors(xyt: tuple, error: type, message: str) -> None:
    sensor = PointSensor(linear_field(), 0.1, np.random.default_rng(0))
    with pytest.raises(error, match=message):
        sensor.measure(*xyt)


def test_constructor_errors() -> None:
    f = linear_field()
    with pytest.raises(InvalidInputError, match="noise_variance must be a finite number >= 0"):
        PointSensor(f, -0.1, np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="rng must be a numpy.random.Generator"):
        PointSensor(f, 0.1, np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="field must be a ScalarField"):
        PointSensor(np.zeros(3), 0.1, np.random.default_rng(0))  # type: ignore[arg-type]
