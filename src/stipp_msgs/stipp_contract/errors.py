"""Exception hierarchy shared by every stipp package.

Part of the shared contract (:mod:`stipp_contract`): ``stipp_field_sim`` raises these, and
``stipp_planner`` re-exports them (``stipp_planner.errors``). Messages say what was expected and
what was received, so a user can fix the input without reading the code.
"""

from __future__ import annotations


class StippError(Exception):
    """Base class of every error stipp raises on purpose."""


class InvalidInputError(StippError, ValueError):
    """An argument has the wrong shape, type or value (NaN, inf, non-positive, ...)."""


class OutOfDomainError(InvalidInputError):
    """A position lies outside the survey domain or on masked cells (land)."""


class ConfigError(StippError, ValueError):
    """A configuration file or parameter set is malformed, unknown or out of range."""


class DataError(StippError):
    """An input file (bag, NetCDF raster, cache) is missing, truncated or malformed."""


class ResourceLimitError(ConfigError):
    """A size parameter would need more memory than the configured limit allows."""
