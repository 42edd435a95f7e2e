"""Errors of the planner package: the shared stipp hierarchy plus planner-specific ones."""

from __future__ import annotations

from stipp_contract.errors import (
    ConfigError,
    DataError,
    InvalidInputError,
    OutOfDomainError,
    StippError,
)

__all__ = [
    "ConfigError",
    "DataError",
    "InvalidInputError",
    "NumericalError",
    "OutOfDomainError",
    "StippError",
]


class NumericalError(StippError, ArithmeticError):
    """A computation broke down numerically (e.g. a Gram matrix not positive definite)."""
