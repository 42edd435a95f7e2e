"""Shared cases of the information modules' tests: a small query grid, kernels, random points."""

from __future__ import annotations

import numpy as np

from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters

GRID = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=8, ny=6, nt=12)
HYPERS = {
    "m32-rbf": GPHyperparameters(30.0, 20.0),
    "m32-rbf-long": GPHyperparameters(100.0, 100.0, outputscale=1.7, noise_variance=0.05),
    "m12-mat": GPHyperparameters(40.0, 15.0, spatial_nu=0.5, temporal_kernel="matern"),
    "rbf-rbf": GPHyperparameters(60.0, 8.0, spatial_kernel="rbf"),
    "iig": GPHyperparameters(30.0, 20.0).spatial_only(),
}


def points(rng: np.random.Generator, k: int, t: tuple[float, float]) -> np.ndarray:
    """``k`` points uniform in the grid's box and in the time range ``t``, shape ``(k, 3)``."""
    return np.column_stack([rng.uniform(0, 200, k), rng.uniform(0, 160, k), rng.uniform(*t, k)])
