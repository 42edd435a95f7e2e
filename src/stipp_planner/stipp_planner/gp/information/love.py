"""The LOVE variance backend: the information gain as the paper computed it (GPyTorch LOVE).

Booth & Carpin, Methods E and Algorithm 1: every candidate's grid variance from GPyTorch's
``fast_pred_var`` with the candidate added to the training inputs (``set_train_data``), float32
by default; see :mod:`~stipp_planner.gp.gpytorch_model`. One candidate at a time: this is the
baseline the exact backend is measured against, not a fast path.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information.backend import Evaluation, VarianceBackend
from stipp_planner.gp.information.cache import Entry, VariancePool
from stipp_planner.gp.information.state import BranchState

__all__ = ["LoveBackend"]


class LoveBackend(VarianceBackend):
    """GPyTorch LOVE variances (``love_dtype`` float32 as in the paper, or float64)."""

    name = "love"

    def __init__(
        self, hyper: GPHyperparameters, x_past: np.ndarray, grid: QueryGrid, noise: float,
        cache_bytes: int, love_dtype: str, pool: VariancePool | None = None,
    ) -> None:
        super().__init__(grid, hyper.outputscale, noise, cache_bytes, pool)
        from stipp_planner.gp.gpytorch_model import LoveVarianceBackend

        self._x_past = x_past
        self._love = LoveVarianceBackend(hyper, grid, noise, dtype=love_dtype)

    @property
    def time_rank(self) -> int:
        """LOVE does not factor time: ``nt``."""
        return self.nt

    def _u(self, x: np.ndarray) -> torch.Tensor:
        var = self._love.variance(x)
        return torch.from_numpy(var.reshape(self.nt, self.ns) / self.s2)

    def root_u(self) -> torch.Tensor:
        """Grid variance given the past observations."""
        return self._u(self._x_past)

    def recompute(self, state: BranchState) -> torch.Tensor:
        """A node's variance from its planned points."""
        return self._u(np.vstack([self._x_past, state.planned_points()]))

    def evaluate(
        self, parents: Sequence[BranchState], cand: np.ndarray, keep: np.ndarray | None,
        make: bool,
    ) -> Evaluation:
        """One LOVE prediction per candidate (``set_train_data`` then ``fast_pred_var``)."""
        k = cand.shape[0]
        gains, means = np.zeros(k), np.zeros(k)
        entries: list[Entry | None] = []
        logs: dict[int, tuple[np.ndarray, torch.Tensor]] = {}
        for i in range(k):
            p = parents[i]
            if id(p) not in logs:
                logs[id(p)] = (np.vstack([self._x_past, p.planned_points()]),
                               torch.log(self.node_entry(p).u).sum())
            x_a, log_par = logs[id(p)]
            u = self._u(np.vstack([x_a, cand[i : i + 1]]))
            gains[i] = max(0.0, 0.5 * float(log_par - torch.log(u).sum()))
            means[i] = self.s2 * float(u.mean())
            entries.append(Entry(u) if keep is None or keep[i] else None)
        if not make:
            return Evaluation(gains)
        return Evaluation(gains, means, entries, np.full(k, -1, dtype=np.int64))
