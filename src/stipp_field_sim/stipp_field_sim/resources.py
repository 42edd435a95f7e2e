"""Memory estimate of the advection-diffusion simulation, checked before it allocates.

``ad_resolution: 100000`` or ``t_max: 1e12`` are inside the parameters' declared ranges and would
make numpy ask for tens of GiB to TiB. ``field_sim`` estimates the simulation's peak with
:func:`advection_diffusion_bytes` and refuses it through the shared
:func:`stipp_contract.resources.check_memory` (with the estimate and the ``max_memory_mb``
limit), as the planner and the mapper refuse their grids.
"""

from __future__ import annotations

import math
from typing import Any

from stipp_contract.resources import F64_BYTES

__all__ = ["advection_diffusion_bytes"]


def advection_diffusion_bytes(config: Any) -> float:
    """Peak bytes of :func:`~stipp_field_sim.advection_diffusion.simulate` for ``config``.

    The solver holds about a dozen full-resolution arrays (velocity, scalar, pressure, FFT
    buffers); the stored frames are ``t_end / dt + 1`` output-resolution rasters, kept twice
    (physical and standardised).

    Args:
        config: An ``AdvectionDiffusionConfig`` (``resolution``, ``output_resolution``,
            ``t_end``, ``dt``).
    """
    cells = float(config.resolution) ** 2
    frames = math.floor(float(config.t_end) / float(config.dt) + 1e-9) + 1
    return F64_BYTES * (12.0 * cells + 2.0 * frames * float(config.output_resolution) ** 2)
