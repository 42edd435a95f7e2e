"""Hyperparameters of the separable spatiotemporal GP prior.

Booth & Carpin, Methods A-B: the field is a GP with the separable kernel
k((s, t), (s', t')) = sigma^2 k_s(s, s') k_t(t, t') (eq. 7), a Matern spatial factor (eq. 8) and
an RBF temporal factor, plus i.i.d. Gaussian observation noise of variance sigma_n^2. This module
holds the values as one immutable, validated record that every other part of ``stipp_planner.gp``
(exact posterior, information gain, GPyTorch fitting) reads.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

from stipp_planner.errors import ConfigError, InvalidInputError

__all__ = [
    "MATERN_NUS",
    "SPATIAL_KERNELS",
    "TEMPORAL_KERNELS",
    "GPHyperparameters",
]

#: Spatial kernel names: Matern (eq. 8) or RBF (squared exponential), both isotropic in 2-D.
SPATIAL_KERNELS: tuple[str, ...] = ("matern", "rbf")
#: Temporal kernel names; ``"none"`` ignores time (purely spatial model, the IIG baseline).
TEMPORAL_KERNELS: tuple[str, ...] = ("rbf", "matern", "none")
#: Matern smoothness values with closed forms (half-integers).
MATERN_NUS: tuple[float, ...] = (0.5, 1.5, 2.5)

_POSITIVE = {
    "spatial_lengthscale": "map units",
    "temporal_lengthscale": "time units",
    "outputscale": "field units^2",
    "noise_variance": "field units^2",
}


@dataclass(frozen=True)
class GPHyperparameters:
    """Hyperparameters of the separable kernel and the Gaussian likelihood.

    Attributes:
        spatial_lengthscale: l_s [map units], > 0.
        temporal_lengthscale: l_t [time units], > 0 (unused when ``temporal_kernel="none"``).
        outputscale: sigma^2, prior variance of the latent field [field units^2], > 0.
        noise_variance: sigma_n^2, observation noise variance [field units^2], > 0.
        spatial_kernel: ``"matern"`` or ``"rbf"``.
        spatial_nu: Matern smoothness of the spatial factor, one of 0.5, 1.5, 2.5.
        temporal_kernel: ``"rbf"``, ``"matern"`` or ``"none"`` (time ignored: IIG baseline).
        temporal_nu: Matern smoothness of the temporal factor, one of 0.5, 1.5, 2.5.

    Raises:
        InvalidInputError: On a non-positive or non-finite scale, an unknown kernel name or an
            unsupported smoothness; the message says what was expected and what was received.
    """

    spatial_lengthscale: float
    temporal_lengthscale: float
    outputscale: float = 1.0
    noise_variance: float = 0.01
    spatial_kernel: str = "matern"
    spatial_nu: float = 1.5
    temporal_kernel: str = "rbf"
    temporal_nu: float = 1.5

    def __post_init__(self) -> None:
        for name, unit in _POSITIVE.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Real):
                raise InvalidInputError(
                    f"GPHyperparameters.{name}: expected a positive finite number [{unit}], "
                    f"received {value!r} of type {type(value).__name__}"
                )
            value = float(value)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInputError(
                    f"GPHyperparameters.{name}: expected a positive finite number [{unit}], "
                    f"received {value!r}"
                )
            object.__setattr__(self, name, value)
        _check_name("spatial_kernel", self.spatial_kernel, SPATIAL_KERNELS)
        _check_name("temporal_kernel", self.temporal_kernel, TEMPORAL_KERNELS)
        for name in ("spatial_nu", "temporal_nu"):
            value = getattr(self, name)
            ok = not isinstance(value, bool) and isinstance(value, Real)
            if not ok or float(value) not in MATERN_NUS:
                raise InvalidInputError(
                    f"GPHyperparameters.{name}: expected one of {MATERN_NUS}, received {value!r}"
                )
            object.__setattr__(self, name, float(value))

    @property
    def is_spatial_only(self) -> bool:
        """Whether time is ignored (``temporal_kernel == "none"``)."""
        return self.temporal_kernel == "none"

    def replace(self, **changes: Any) -> GPHyperparameters:
        """Copy with some fields changed (validated again).

        Args:
            **changes: Field names and their new values.

        Returns:
            A new record.

        Raises:
            InvalidInputError: On an unknown field name or an invalid value.
        """
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise InvalidInputError(
                f"GPHyperparameters.replace: expected field names from "
                f"{[f.name for f in dataclasses.fields(self)]}, received unknown {unknown}"
            )
        return dataclasses.replace(self, **changes)

    def spatial_only(self) -> GPHyperparameters:
        """Copy that ignores time (``temporal_kernel="none"``): the IIG baseline's model."""
        return self.replace(temporal_kernel="none")

    def to_dict(self) -> dict[str, float | str]:
        """Plain ``dict`` of every field (JSON/YAML friendly)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GPHyperparameters:
        """Build from a mapping such as the output of :meth:`to_dict`.

        Args:
            data: Field names to values; the two lengthscales are required.

        Returns:
            The validated record.

        Raises:
            ConfigError: On unknown or missing keys.
            InvalidInputError: On an invalid value.
        """
        if not isinstance(data, dict):
            raise ConfigError(
                f"GPHyperparameters.from_dict: expected a dict, received {type(data).__name__}"
            )
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ConfigError(
                f"GPHyperparameters.from_dict: expected keys from {names}, "
                f"received unknown {unknown}"
            )
        missing = [k for k in ("spatial_lengthscale", "temporal_lengthscale") if k not in data]
        if missing:
            raise ConfigError(
                f"GPHyperparameters.from_dict: expected required keys {missing}, "
                f"received keys {sorted(data)}"
            )
        return cls(**data)


def _check_name(field: str, value: object, allowed: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in allowed:
        raise InvalidInputError(
            f"GPHyperparameters.{field}: expected one of {list(allowed)}, received {value!r}"
        )
