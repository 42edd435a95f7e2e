"""A batch of (parent, candidate) pairs of the exact backend, and what evaluates one.

Booth & Carpin, Algorithm 1: each candidate's new row of :math:`L^{-1}` over its parent's set
:math:`A` (past plus planned observations) is computed for the whole batch by
:class:`~.exact.ExactBackend`; an evaluator (:class:`~.native_adapter.NativeKernel` or
:class:`~.torch_kernel.TorchFallback`, chosen once per model) turns the batch into gains,
child variances and mean variances.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch

from stipp_planner.gp.information.cache import Entry, VariancePool
from stipp_planner.gp.information.threads import ThreadPolicy

__all__ = ["BatchEvaluator", "ExactContext", "NodeRows", "TreeBatch"]


@dataclass
class TreeBatch:
    """``k`` candidates, each extending one of the batch's distinct parents.

    Attributes:
        pidx: Index into ``parent_entries`` per candidate, ``(k,)`` int64.
        parent_entries: Cached variances of the distinct parents.
        depth: Planned observations on each candidate's parent branch, ``(k,)`` int64.
        anc: Node-store slots of each parent's branch, ``(k, D)`` int64 (0-padded).
        lam: Coefficients over past and branch, ``(k, n + D)`` (times sigma).
        coef: Own coefficients, ``(k,)`` (times sigma).
        ks_c: Spatial grid rows of the candidates, ``(k, ns)``.
        f_c: Their projected temporal rows, ``(k, r)``.
        group: Time steps per product group.
        floor: Lower clamp of the new variances, or ``None``.
        make: Whether child variances and mean variances are wanted.
        keep: Whether each child's variance is kept (``None``: all).
    """

    pidx: np.ndarray
    parent_entries: list[Entry]
    depth: np.ndarray
    anc: np.ndarray
    lam: torch.Tensor
    coef: torch.Tensor
    ks_c: torch.Tensor
    f_c: torch.Tensor
    group: int
    floor: float | None
    make: bool
    keep: np.ndarray | None

    @property
    def k(self) -> int:
        """Number of candidates."""
        return int(self.pidx.shape[0])


class NodeRows(Protocol):
    """The node store's grid-factor rows (see :class:`~.exact.NodeStore`)."""

    ks: torch.Tensor
    f: torch.Tensor


class ExactContext(Protocol):
    """What an evaluator reads of the exact backend."""

    nt: int
    ns: int
    n: int
    r: int
    s2: float
    basis: torch.Tensor | None
    ks_past: torch.Tensor
    ks_past_tiles: torch.Tensor | None
    f_past: torch.Tensor
    store: NodeRows
    pool: VariancePool
    policy: ThreadPolicy

    def branch_rows(self, anc: np.ndarray) -> tuple[torch.Tensor | None, torch.Tensor]:
        """Spatial rows ``(d, ns)`` of a branch and the projected temporal rows of its A."""


class BatchEvaluator(Protocol):
    """Turns a batch into gains ``(k,)``, child entries (``None``: not kept) and means."""

    name: str

    def run(
        self, b: TreeBatch, ctx: ExactContext
    ) -> tuple[np.ndarray, list[Entry | None], np.ndarray]:
        """Evaluate the batch."""
