"""Spatiotemporal Gaussian process core of IIG-ST (Booth & Carpin, Methods A, B, E; Algorithm 1).

- :mod:`.hyperparameters`: :class:`GPHyperparameters`, the validated kernel and noise settings.
- :mod:`.kernels`: Matern / RBF factors and their separable product (eq. 7-8).
- :mod:`.grid`: :class:`QueryGrid`, the space x time product grid of query points.
- :mod:`.linalg`: incremental Cholesky factor and the jitter policy.
- :mod:`.posterior`: :class:`SpatioTemporalGP`, the exact, incrementally updated posterior.
- :mod:`.information`: :class:`InformationModel` and :class:`BranchState`, information gain
  (eq. 10) of candidate observations for the planning tree.
- :mod:`.gpytorch_model`: the same model in GPyTorch, hyperparameter fitting and LOVE
  (imported on demand: it loads GPyTorch).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel
from stipp_planner.gp.posterior import SpatioTemporalGP

if TYPE_CHECKING:
    from stipp_planner.gp.information import BranchState, InformationModel

__all__ = [
    "BranchState",
    "GPHyperparameters",
    "InformationModel",
    "QueryGrid",
    "SeparableKernel",
    "SpatioTemporalGP",
]


def __getattr__(name: str) -> Any:
    # information.py loads torch (~2.5 s): only pay for it when the planner needs it, not in
    # evaluate, the mapper or the recorder.
    if name in ("BranchState", "InformationModel"):
        from stipp_planner.gp import information

        return getattr(information, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
