"""Closed-form scalar fields for the planning tests (exact values at any (x, y, t))."""

from __future__ import annotations

import numpy as np

from stipp_field_sim.field import ScalarField


class MovingBlob(ScalarField):
    """A Gaussian blob drifting along x at 3 map units per time unit (closed form)."""

    def __init__(self) -> None:
        self.bounds = (0.0, 500.0, 0.0, 500.0)
        self.t_range = (0.0, 100.0)
        self.units = "1"
        self.name = "moving blob"
        self.times = np.linspace(0.0, 100.0, 101)
        self.cell_size = 5.0

    def value(self, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
        x, y, t = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, t)))
        out = np.exp(-((x - 100.0 - 3.0 * t) ** 2 + (y - 250.0) ** 2) / (2 * 60.0**2))
        return np.where(self.is_valid(x, y), out, np.nan)

    def _valid_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.ones(np.shape(x), dtype=bool)

    def snapshot(self, t: float, nx: int = 25, ny: int = 25) -> np.ndarray:
        xs = (np.arange(nx) + 0.5) * 500.0 / nx
        ys = (np.arange(ny) + 0.5) * 500.0 / ny
        gx, gy = np.meshgrid(xs, ys)
        return self.value(gx, gy, np.full_like(gx, t))
