"""Memory estimates of size parameters, checked before anything is allocated.

A grid of 10000 x 10000 cells, ``ad_resolution: 100000`` or ``t_max: 1e12`` are each inside a
parameter's declared range and would make numpy ask for tens of GiB to TiB: a ``MemoryError``
traceback minutes into a run, or the machine swapping. Every place that turns size parameters
into arrays (the simulators, the planner's query grid, the mapper's posterior grid) first
estimates the bytes it will need with the functions here and refuses, with the estimate and
the limit, when they exceed ``max_memory_mb`` (a parameter of each node and config, default
:data:`DEFAULT_MAX_MEMORY_MB`).

The estimates count the large arrays (float64 unless said otherwise) and ignore constant
overheads; they are meant to be within a small factor of the peak, not exact. The simulator's
own estimate (``stipp_field_sim.resources``) uses :func:`check_memory` too.
"""

from __future__ import annotations

import math

from stipp_contract.errors import ResourceLimitError

__all__ = ["DEFAULT_MAX_MEMORY_MB", "F64_BYTES", "check_memory", "format_bytes",
           "grid_message_bytes"]

#: Default memory limit of one size-dependent allocation plan [MiB] (4 GiB).
DEFAULT_MAX_MEMORY_MB: float = 4096.0

#: Bytes of one float64.
F64_BYTES = 8
#: A float in a ROS message's Python list: the float object and the list's pointer [bytes].
_LIST_FLOAT = 32


def format_bytes(n: float) -> str:
    """``74.5 GiB``-style text for a byte count."""
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20), ("KiB", 2.0**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def check_memory(nbytes: float, limit_mb: float, what: str, fix: str) -> None:
    """Refuse a plan that needs more than ``limit_mb`` MiB.

    Args:
        nbytes: Estimated bytes [B].
        limit_mb: The limit [MiB] (the ``max_memory_mb`` parameter).
        what: What would be allocated (``"the advection-diffusion simulation (ad_resolution
            100000)"``).
        fix: Which parameters to lower.

    Raises:
        ResourceLimitError: If ``nbytes`` exceeds the limit; the message gives both.
    """
    limit = float(limit_mb) * 2.0**20
    if not nbytes <= limit:
        raise ResourceLimitError(
            f"{what} would need about {format_bytes(nbytes)}, more than max_memory_mb = "
            f"{limit_mb:g} ({format_bytes(limit)}); lower {fix}, or raise max_memory_mb")


def grid_message_bytes(nx: int, ny: int, layers: int = 2) -> float:
    """Bytes of one ``FieldGrid`` of ``nx x ny`` cells while it is built and published.

    ``layers`` float64 arrays (mean, variance), their float32 copies and the Python lists
    rclpy fills from them.
    """
    cells = float(nx) * float(ny)
    return cells * layers * (F64_BYTES + 4 + _LIST_FLOAT)
