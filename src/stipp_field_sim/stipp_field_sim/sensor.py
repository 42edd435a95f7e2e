r"""Point sensor: noisy samples of the ground-truth field.

Implements the observation model of Booth & Carpin, Sec. III-A "Environmental Model":
:math:`y_i = f(\mathbf{x}_i) + \varepsilon_i` with i.i.d. Gaussian noise
:math:`\varepsilon_i \sim \mathcal{N}(0, \sigma_n^2)`. Noise comes from an explicit
``numpy.random.Generator`` owned by the caller, so a seeded survey is reproducible. The samples
are the shared :class:`stipp_contract.sample.Sample`, the type the planner and mapper take.
"""

from __future__ import annotations

import math

import numpy as np

from stipp_contract.errors import InvalidInputError, OutOfDomainError
from stipp_contract.sample import Sample
from stipp_field_sim.field import ScalarField

__all__ = ["PointSensor"]


class PointSensor:
    r"""Samples a :class:`~stipp_field_sim.field.ScalarField` with additive Gaussian noise.

    Attributes:
        field: The ground truth.
        noise_variance: :math:`\sigma_n^2` [field units^2].
    """

    def __init__(
        self, field: ScalarField, noise_variance: float, rng: np.random.Generator
    ) -> None:
        """Create the sensor.

        Args:
            field: Ground-truth field to sample.
            noise_variance: Variance of the additive Gaussian noise, >= 0 [field units^2].
            rng: Source of the noise (seeded by the caller).

        Raises:
            InvalidInputError: If ``noise_variance`` is negative or not finite, ``field`` is
                not a ScalarField, or ``rng`` is not a ``numpy.random.Generator``.
        """
        if not isinstance(field, ScalarField):
            raise InvalidInputError(f"field must be a ScalarField, got {type(field).__name__}")
        nv = float(noise_variance)
        if not (math.isfinite(nv) and nv >= 0):
            raise InvalidInputError(
                f"noise_variance must be a finite number >= 0, got {noise_variance!r}"
            )
        if not isinstance(rng, np.random.Generator):
            raise InvalidInputError(
                f"rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed)), got "
                f"{type(rng).__name__}"
            )
        self.field = field
        self.noise_variance = nv
        self._rng = rng

    def measure(self, x: float, y: float, t: float) -> Sample:
        """Take one noisy sample.

        Args:
            x: Position x [map units].
            y: Position y [map units].
            t: Time [time units], inside the field's ``t_range``.

        Returns:
            The :class:`Sample`.

        Raises:
            InvalidInputError: If a coordinate is not a finite number.
            OutOfDomainError: If ``(x, y)`` is outside the field's bounds or on land, or ``t``
                is outside its time range.
        """
        try:
            xf, yf, tf = float(x), float(y), float(t)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"x, y, t must be numbers, got {x!r}, {y!r}, {t!r}") from exc
        if not (math.isfinite(xf) and math.isfinite(yf) and math.isfinite(tf)):
            raise InvalidInputError(f"x, y, t must be finite, got {xf}, {yf}, {tf}")
        if not bool(self.field.is_valid(xf, yf)):
            raise OutOfDomainError(
                f"cannot sample at ({xf:g}, {yf:g}): outside the bounds {self.field.bounds} of "
                f"{self.field.name!r} or on a masked (land) cell"
            )
        truth = float(self.field.value(xf, yf, tf))
        noise = self._rng.normal(0.0, math.sqrt(self.noise_variance))
        return Sample(x=xf, y=yf, t=tf, value=truth + float(noise),
                      noise_variance=self.noise_variance)
