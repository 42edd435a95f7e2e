"""The information model of IIG-ST: grid variance and information gain of tree nodes.

Booth & Carpin, Methods E (eq. 9-10) and Algorithm 1; see the package docstring for the
formulas. :class:`InformationModel` validates input, owns the node states and delegates every
number to one variance backend chosen at construction (:mod:`.exact` or :mod:`.love`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information.backend import VarianceBackend
from stipp_planner.gp.information.cache import Entry, VariancePool
from stipp_planner.gp.information.exact import ExactBackend
from stipp_planner.gp.information.love import LoveBackend
from stipp_planner.gp.information.state import BranchState
from stipp_planner.gp.information.threads import ThreadPolicy
from stipp_planner.gp.validation import as_points

__all__ = ["BACKENDS", "KERNELS", "InformationModel"]

#: Variance backends of :class:`InformationModel`.
BACKENDS: tuple[str, ...] = ("exact", "love")
#: Evaluation kernels of the exact backend (see :mod:`~stipp_planner.gp.native`).
KERNELS: tuple[str, ...] = ("auto", "compiled", "torch")
#: Target size of one batch's grid buffer of the torch path [bytes] (8 candidates at m = 31,250).
_BATCH_BYTES = 2 * 2**20


def _positive_int(name: str, value: object, allow_none: bool) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        what = "a positive int or None" if allow_none else "a positive int"
        raise InvalidInputError(f"InformationModel: expected {name} {what}, received {value!r}")


class InformationModel:
    """Posterior grid variance and information gain for the nodes of a planning tree.

    Args:
        hyper: GP hyperparameters; ``hyper.spatial_only()`` gives the time-blind IIG baseline.
        observed_X: Past observation inputs, shape ``(n, 3)``, columns ``x, y, t`` (values are
            not needed: the variance does not depend on them). ``n = 0`` is allowed.
        grid: Query grid the variance and the gain are evaluated on.
        backend: ``"exact"`` (Kronecker rank-one updates, float64) or ``"love"`` (GPyTorch LOVE).
        noise_variance: Noise variance of past and planned observations; ``None`` uses
            ``hyper.noise_variance`` [field units^2].
        cache_bytes: Budget of the LRU cache of node grid variances [bytes]; evicted nodes are
            recomputed exactly when needed.
        candidate_batch: Candidates per batched product of the torch path (``None``: about 2 MB
            of grid buffer); not the planner's ``batch_size``, the tree iterations per model
            call (:class:`~stipp_planner.planning.config.PlannerConfig`).
        love_dtype: ``"float32"`` (GPyTorch's default, as in the paper) or ``"float64"``; only
            for ``backend="love"``.
        workers: ``None`` (default): the exact path uses the caller's torch intra-op threads;
            an int ``>= 2``: that many single-threaded worker threads instead (more robust
            when other processes load the cores; see :mod:`.threads`).
        kernel: How the exact path evaluates candidates: ``"auto"`` (default) the compiled
            kernel (:mod:`~stipp_planner.gp.native`) when it is usable (built for AVX2 + FMA
            or AVX-512; any time rank), else torch operations; ``"torch"`` always torch;
            ``"compiled"`` like ``"auto"``, but an error when the library is not built or not
            loadable. :attr:`kernel` says which one runs.
        pending_X: Pending observations without values, shape ``(p, 3)`` (e.g. other
            vehicles' planned samples): the root map is conditioned on them as on the past
            ones (a GP's variance does not depend on observed values), so gains count only
            what they leave to learn. ``None``: none.
        variance_pool: A :class:`~.cache.VariancePool` for the grid's ``(nt, ns)`` that
            outlives this model (a planner's, across its replanning calls): the compiled
            kernel's node grid-variance buffers come from it and go back to it, so a new
            tree reuses the pages of the last one instead of faulting in fresh memory.
            ``None``: a pool of this model's own.

    Raises:
        InvalidInputError: On a wrong argument type, shape or value, or an unknown backend.
        NumericalError: If the Gram matrix of the past observations is singular even with jitter.
    """

    def __init__(
        self,
        hyper: GPHyperparameters,
        observed_X: np.ndarray,  # noqa: N803
        grid: QueryGrid,
        backend: str = "exact",
        noise_variance: float | None = None,
        *,
        cache_bytes: int = 256 * 2**20,
        candidate_batch: int | None = None,
        love_dtype: str = "float32",
        workers: int | None = None,
        kernel: str = "auto",
        pending_X: np.ndarray | None = None,  # noqa: N803
        variance_pool: VariancePool | None = None,
    ) -> None:
        if not isinstance(hyper, GPHyperparameters):
            raise InvalidInputError(
                f"InformationModel: expected GPHyperparameters, received {type(hyper).__name__}"
            )
        if not isinstance(grid, QueryGrid):
            raise InvalidInputError(
                f"InformationModel: expected a QueryGrid, received {type(grid).__name__}"
            )
        if backend not in BACKENDS:
            raise InvalidInputError(
                f"InformationModel: expected backend in {list(BACKENDS)}, received {backend!r}"
            )
        if noise_variance is None:
            noise_variance = hyper.noise_variance
        if (
            isinstance(noise_variance, bool)
            or not np.isscalar(noise_variance)
            or not math.isfinite(float(noise_variance))
            or float(noise_variance) <= 0.0
        ):
            raise InvalidInputError(
                "InformationModel: expected a positive finite noise_variance [field units^2], "
                f"received {noise_variance!r}"
            )
        if isinstance(cache_bytes, bool) or not isinstance(cache_bytes, int) or cache_bytes < 0:
            raise InvalidInputError(
                f"InformationModel: expected cache_bytes a non-negative int, received "
                f"{cache_bytes!r}"
            )
        _positive_int("candidate_batch", candidate_batch, allow_none=True)
        _positive_int("workers", workers, allow_none=True)
        if kernel not in KERNELS:
            raise InvalidInputError(
                f"InformationModel: expected kernel in {list(KERNELS)}, received {kernel!r}"
            )
        if kernel == "compiled" and not native.available():
            raise InvalidInputError(
                f"InformationModel: kernel='compiled' but the compiled kernel is "
                f"{native.load_error()}"
            )
        if variance_pool is not None and (
                not isinstance(variance_pool, VariancePool)
                or (variance_pool.nt, variance_pool.ns) != (grid.nt, grid.n_spatial)):
            raise InvalidInputError(
                f"InformationModel: expected variance_pool a VariancePool of the grid's (nt, ns) "
                f"= ({grid.nt}, {grid.n_spatial}), received "
                + (f"one of ({variance_pool.nt}, {variance_pool.ns})"
                   if isinstance(variance_pool, VariancePool) else type(variance_pool).__name__))
        self._hyper, self._grid, self._backend_name = hyper, grid, backend
        # Identity of this model in its states. Not id(self): a freed model's address is
        # reused, while a state keeps this token alive, so no other model can hold it.
        self._token = object()
        self._noise = float(noise_variance)
        x_obs = as_points(observed_X, "observed_X")
        self._pending = (np.zeros((0, 3)) if pending_X is None
                         else as_points(pending_X, "pending_X"))
        x_past = np.vstack([x_obs, self._pending]) if self._pending.shape[0] else x_obs
        self._backend: VarianceBackend
        if backend == "love":
            self._backend = LoveBackend(hyper, x_past, grid, self._noise, cache_bytes,
                                        love_dtype, variance_pool)
        else:
            batch = candidate_batch or max(1, _BATCH_BYTES // (8 * grid.size))
            compiled = kernel != "torch" and native.usable()
            self._backend = ExactBackend(hyper, x_past, grid, self._noise, cache_bytes, batch,
                                         ThreadPolicy(workers), compiled, variance_pool)
        u_root = self._backend.root_u()
        self._backend.root_entry = Entry(u_root, float(u_root.min()), tiled=self._backend.tiled)
        self._root = BranchState(0, None, 0.0, hyper.outputscale * float(u_root.mean()), None,
                                 key=0, owner=self._token)

    # ------------------------------------------------------------------ properties

    @property
    def hyper(self) -> GPHyperparameters:
        """Hyperparameters of the model."""
        return self._hyper

    @property
    def grid(self) -> QueryGrid:
        """The query grid."""
        return self._grid

    @property
    def backend(self) -> str:
        """``"exact"`` or ``"love"``."""
        return self._backend_name

    @property
    def noise_variance(self) -> float:
        """Noise variance of past and planned observations [field units^2]."""
        return self._noise

    @property
    def kernel(self) -> str:
        """What evaluates candidates: ``"compiled"``, ``"torch"`` or ``"love"``."""
        return self._backend.name

    @property
    def time_rank(self) -> int:
        """Columns of the temporal basis (``nt`` when the full-rank form is used)."""
        return self._backend.time_rank

    @property
    def pending_X(self) -> np.ndarray:  # noqa: N802
        """Pending observations the root is conditioned on, shape ``(p, 3)`` (a copy)."""
        return self._pending.copy()

    @property
    def prior_mean_variance(self) -> float:
        """Mean grid variance with no observations at all (= outputscale) [field units^2]."""
        return self._hyper.outputscale

    @property
    def root_mean_variance(self) -> float:
        """Mean grid variance given the past (and pending) observations [field units^2]."""
        return self._root.mean_variance

    @property
    def cache_nbytes(self) -> int:
        """Bytes held by cached node variances (the root's excluded)."""
        return self._backend.cache.nbytes

    @property
    def n_cached(self) -> int:
        """Number of non-root nodes whose grid variance is cached."""
        return len(self._backend.cache)

    # ------------------------------------------------------------------ nodes

    def root(self) -> BranchState:
        """State of the current map: past observations only, gain 0."""
        return self._root

    def gains(
        self, parent: BranchState, candidates: np.ndarray, cumulative: bool = False
    ) -> np.ndarray:
        """Information gain of each candidate observation given a node (no state is kept).

        Args:
            parent: The node; its branch's planned observations count as observed.
            candidates: Candidate observations, shape ``(k, 3)``, columns ``x, y, t``.
            cumulative: Add ``parent.gain`` (the gain the child would have) if ``True``.

        Returns:
            Gains, shape ``(k,)`` [nats], each ``>= 0``.

        Raises:
            InvalidInputError: On a foreign state, a wrong shape or NaN/inf.
        """
        self._check_state(parent)
        cand = as_points(candidates, "candidates")
        gains = self._run([parent] * cand.shape[0], cand, None, make=False).gains
        return gains + parent.gain if cumulative else gains

    def gains_batch(self, parents: Sequence[BranchState], candidates: np.ndarray) -> np.ndarray:
        """Gain of ``candidates[i]`` given ``parents[i]``, all in one batch (no state kept).

        Args:
            parents: One node per candidate (any mix of nodes of this model).
            candidates: Candidate observations, shape ``(k, 3)``.

        Returns:
            Gains (not cumulative), shape ``(k,)`` [nats].

        Raises:
            InvalidInputError: On a foreign state, a length mismatch, a wrong shape or NaN/inf.
        """
        cand = self._check_batch(parents, candidates)
        return self._run(parents, cand, None, make=False).gains

    def extend(self, parent: BranchState, candidates: np.ndarray) -> list[BranchState]:
        """Child states of a node, one per candidate observation (batched).

        Args:
            parent: The node to extend.
            candidates: Planned observations, shape ``(k, 3)``, columns ``x, y, t``.

        Returns:
            ``k`` child states; child ``i`` = parent + planned observation ``candidates[i]``.

        Raises:
            InvalidInputError: On a foreign state, a wrong shape or NaN/inf.
        """
        self._check_state(parent)
        cand = as_points(candidates, "candidates")
        return self._children([parent] * cand.shape[0], cand, None)

    def extend_batch(
        self, parents: Sequence[BranchState], candidates: np.ndarray,
        keep_variance: np.ndarray | None = None,
    ) -> list[BranchState]:
        """Child states of many nodes in one batch: ``parents[i]`` + ``candidates[i]``.

        The planning tree's batched form of Algorithm 1 (the near-node extensions of one or more
        iterations, across different parents, in one evaluation). Results equal those of
        :meth:`extend` one at a time (same arithmetic per candidate).

        Args:
            parents: One node per candidate.
            candidates: Planned observations, shape ``(k, 3)``.
            keep_variance: Optional ``(k,)`` booleans: whether each child's grid variance is
                cached for further extension (a child that will not be extended, e.g. at the
                horizon, need not cost 8 m bytes; it is recomputed if ever needed).

        Returns:
            ``k`` child states.

        Raises:
            InvalidInputError: On a foreign state, a length mismatch, a wrong shape or NaN/inf.
        """
        cand = self._check_batch(parents, candidates)
        keep = None
        if keep_variance is not None:
            keep = np.asarray(keep_variance, dtype=bool).reshape(-1)
            if keep.shape != (cand.shape[0],):
                raise InvalidInputError(
                    f"InformationModel: expected keep_variance of shape ({cand.shape[0]},), "
                    f"received {np.shape(keep_variance)}")
        return self._children(parents, cand, keep)

    def variance(self, state: BranchState) -> np.ndarray:
        """Posterior grid variance at a node.

        Args:
            state: The node.

        Returns:
            Variances of the latent field, shape ``(nt, ny, nx)`` [field units^2].

        Raises:
            InvalidInputError: On a foreign state.
        """
        self._check_state(state)
        u = self._backend.node_entry(state).row_major()
        self._backend.settle()
        return (self._hyper.outputscale * u).numpy().reshape(self._grid.shape).copy()

    def release(self, state: BranchState) -> None:
        """Free the cached grid variance of a node (it is recomputed if needed again).

        Args:
            state: The node (the root is kept).
        """
        self._check_state(state)
        self._backend.cache.pop(state._key)

    def predicted_mean_variance(self, planned_X: np.ndarray) -> float:  # noqa: N803
        """Mean grid variance after the past plus the given planned observations.

        Used by the stopping rule (paper eq. 11: stop when it falls below a threshold).

        Args:
            planned_X: Planned observations, shape ``(p, 3)``, columns ``x, y, t``.

        Returns:
            Mean posterior variance over the grid [field units^2].

        Raises:
            InvalidInputError: On a wrong shape or NaN/inf.
        """
        planned = as_points(planned_X, "planned_X")
        state = self._root
        for p in planned:
            state = self._children([state], p[None, :], None)[0]
        return state.mean_variance

    # ------------------------------------------------------------------ internals

    def _run(self, parents: Sequence[BranchState], cand: np.ndarray,
             keep: np.ndarray | None, make: bool):  # noqa: ANN202
        try:
            return self._backend.evaluate(parents, cand, keep, make)
        finally:
            self._backend.settle()

    def _children(
        self, parents: Sequence[BranchState], cand: np.ndarray, keep: np.ndarray | None
    ) -> list[BranchState]:
        ev = self._run(parents, cand, keep, make=True)
        assert ev.entries is not None and ev.slots is not None  # noqa: S101 - make=True
        assert ev.mean_variance is not None  # noqa: S101
        be, owner = self._backend, self._token
        gains, means, slots = ev.gains.tolist(), ev.mean_variance.tolist(), ev.slots.tolist()
        points = list(cand.copy())  # one copy, a row view per child
        put, next_key = be.cache.put, be.next_key
        out = []
        for i, (parent, entry) in enumerate(zip(parents, ev.entries, strict=True)):
            key = next_key()
            out.append(BranchState(parent.depth + 1, points[i], parent.gain + gains[i],
                                   means[i], parent, key=key, owner=owner, slot=slots[i],
                                   home=be))
            if entry is not None:
                put(key, entry)
        be.settle()
        return out

    def _check_batch(self, parents: Sequence[BranchState], candidates: np.ndarray) -> np.ndarray:
        cand = as_points(candidates, "candidates")
        if len(parents) != cand.shape[0]:
            raise InvalidInputError(
                f"InformationModel: expected one parent per candidate, received "
                f"{len(parents)} parents for {cand.shape[0]} candidates")
        for p in parents:
            self._check_state(p)
        return cand

    def _check_state(self, state: object) -> None:
        if not isinstance(state, BranchState) or state._owner is not self._token:
            raise InvalidInputError(
                "InformationModel: expected a BranchState created by this model (root() or "
                f"extend()), received {type(state).__name__}"
                + ("" if not isinstance(state, BranchState) else " from another model")
            )
