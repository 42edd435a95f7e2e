r"""Bounded-cost GP posterior for long missions: a temporal window, cell merging and a hard cap.

Booth & Carpin, Methods A-B (eq. 4-7): the exact posterior of
:class:`~stipp_planner.gp.posterior.SpatioTemporalGP` costs :math:`O(n^2)` memory and
:math:`O(n^2)` time per new observation, so an hours-long mission (or a 1 kHz sensor) makes it
grow without bound. The separable kernel :math:`\sigma^2 k_s k_t` (eq. 7) says which data still
matter for the *current* map, and this module keeps only those.

Policy (three rules, applied in this order):

1. **Temporal window.** With a temporal correlation that decays in :math:`|\Delta t|`, an
   observation older than :math:`W` has prior correlation below :math:`\varepsilon` with every
   point at or after the newest observation's time. For the RBF factor (the paper's choice),

   .. math::

       k_t(\Delta t) = e^{-\Delta t^2 / (2 \ell_t^2)} < \varepsilon
       \iff \Delta t > W = \ell_t \sqrt{2 \ln(1/\varepsilon)}

   (:math:`W = 3.72\,\ell_t` at :math:`\varepsilon = 10^{-3}`); for a Matern factor :math:`W`
   solves :math:`k_t(W) = \varepsilon` (bisection, :func:`correlation_radius`). Observations with
   :math:`t < t_{newest} - W` are dropped, in batches: the factor is rebuilt once the oldest kept
   observation is more than :math:`(1 + s) W` old (hysteresis ``slack_fraction`` :math:`s`), so
   the :math:`O(m^3)` rebuild happens once per :math:`s W` of mission time, not per sample.
   ``temporal_kernel="none"`` (time ignored) has no window.

2. **Cell merging.** Space-time is cut into cells of :math:`\delta_s = f \ell_s` by
   :math:`\delta_s` by :math:`\delta_t = f \ell_t` (``merge_fraction`` :math:`f`). The samples of
   one cell become one observation: inputs at their precision-weighted centroid :math:`x_c`,
   value their precision-weighted mean, and noise variance

   .. math::

       \tilde\sigma_n^2 = \Big(\sum_i \sigma_i^{-2}\Big)^{-1}
           + \operatorname{Var}\Big[\sum_i w_i f(x_i) - f(x_c)\Big]
       = \Big(\sum_i \sigma_i^{-2}\Big)^{-1} + w^T K_{mm} w - 2 w^T k_{mc} + \sigma^2,

   with :math:`w_i \propto \sigma_i^{-2}`: the noise of the weighted mean plus the exact prior
   variance of the displacement error (computed on at most 256 evenly strided members). For
   members at one point this is exact (the posterior of :math:`f` given :math:`k` readings at
   :math:`x` equals the posterior given their precision-weighted mean). Cells of the newest
   time bin stay *open*: they sit at the end of the Cholesky factor and are re-appended on every
   update (truncate + re-append, :math:`O(m^2 k)`), so no sample waits for its bin to close.
   A cell's merged observation is kept up to date incrementally (running sums, and the
   quadratic form of the strided subset extended by its new members; :class:`_Cell`), so a new
   member costs at most 256 kernel evaluations amortised, and unchanged cells cost nothing.
   The open rows are brought up to date lazily, when the factor or the observations are next
   read (a prediction, :attr:`~BoundedSpatioTemporalGP.X`, ...), so a stream of small updates
   between two predictions costs one re-merge, not one per update.
   A sample that arrives for an already closed bin is appended as its own observation.

3. **Hard cap.** If more than ``max_observations`` remain, the oldest are dropped as well (the
   effective window shrinks; :attr:`BoundedSpatioTemporalGP.stats` counts them). This bounds the
   factor's memory by :math:`8 m_{max}^2` bytes (capacity doubling: at most :math:`32 m_{max}^2`)
   and a rebuild by :math:`m_{max}^3 / 3` flops, whatever the input rate or layout.

Error bound: for a query at :math:`t_\star \ge t_{cut} + W` (always true for the live map and
the planning horizon, :math:`t_\star \ge t_{newest}`, unless the cap fired) every dropped
observation's prior cross-covariance with :math:`f(x_\star)` is at most
:math:`\varepsilon \sigma^2`; their effect through the kept observations (screening) is not
bounded analytically and is measured instead: ``benchmarks/bench_bounded_gp.py`` on the paper's
survey. Merging replaces the members by one observation whose extra noise is the exact prior
variance of the merge error, so the merged posterior variance is conservative for the
displacement; it is exact for coincident members. Queries older than
:attr:`~BoundedSpatioTemporalGP.valid_from` may have lost correlated data: use the bag (exact
``evaluate``) for the past.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel, matern_correlation
from stipp_planner.gp.linalg import cholesky_with_jitter
from stipp_planner.gp.posterior import PosteriorPredictions
from stipp_planner.gp.validation import as_noise, as_points, as_values

__all__ = [
    "BoundedPolicy",
    "BoundedSpatioTemporalGP",
    "correlation_radius",
    "temporal_window",
]

#: Members used for the displacement variance of a merged cell (evenly strided).
_MAX_MERGE_MEMBERS = 256
#: Most open cells; beyond it the open block is closed early, so an update re-merges at most
#: this many rows (scattered, non-mergeable streams would otherwise re-append every sample).
_MAX_OPEN_CELLS = 64


@dataclass(frozen=True)
class BoundedPolicy:
    """Settings of the bounded-cost policy (see the module docstring).

    Attributes:
        epsilon: Correlation below which an old observation is dropped, in (0, 1).
        merge_fraction: Cell size as a fraction of ``(l_s, l_t)``; 0 disables merging.
        max_observations: Hard cap on the observations kept, >= 1.
        slack_fraction: Window hysteresis ``s`` (rebuild once per ``s * W``), > 0.

    Raises:
        InvalidInputError: If a value is out of range (the message names it).
    """

    epsilon: float = 1e-3
    merge_fraction: float = 0.1
    max_observations: int = 1500
    slack_fraction: float = 0.25

    def __post_init__(self) -> None:
        """Validate the ranges."""
        if not (0.0 < float(self.epsilon) < 1.0):
            raise InvalidInputError(f"BoundedPolicy.epsilon: expected a number in (0, 1), "
                                    f"received {self.epsilon!r}")
        if not (0.0 <= float(self.merge_fraction) <= 1.0):
            raise InvalidInputError(f"BoundedPolicy.merge_fraction: expected a number in [0, 1], "
                                    f"received {self.merge_fraction!r}")
        if isinstance(self.max_observations, bool) or int(self.max_observations) < 1 or \
                int(self.max_observations) != self.max_observations:
            raise InvalidInputError(f"BoundedPolicy.max_observations: expected an integer >= 1, "
                                    f"received {self.max_observations!r}")
        if not (float(self.slack_fraction) > 0.0 and math.isfinite(self.slack_fraction)):
            raise InvalidInputError(f"BoundedPolicy.slack_fraction: expected a finite number > 0, "
                                    f"received {self.slack_fraction!r}")


def correlation_radius(kind: str, nu: float, epsilon: float) -> float:
    """Scaled distance ``r`` at which a unit correlation function falls to ``epsilon``.

    Args:
        kind: ``"rbf"`` or ``"matern"``.
        nu: Matern smoothness (0.5, 1.5, 2.5); ignored for RBF.
        epsilon: Target correlation in (0, 1).

    Returns:
        ``r`` with ``k(r) = epsilon`` [dimensionless, multiply by the lengthscale].

    Raises:
        InvalidInputError: On an unknown kernel or an ``epsilon`` outside (0, 1).
    """
    if not 0.0 < epsilon < 1.0:
        raise InvalidInputError(f"correlation_radius: expected epsilon in (0, 1), "
                                f"received {epsilon!r}")
    if kind == "rbf":
        return math.sqrt(2.0 * math.log(1.0 / epsilon))
    if kind != "matern":
        raise InvalidInputError(f"correlation_radius: expected kind 'rbf' or 'matern', "
                                f"received {kind!r}")
    lo, hi = 0.0, 1.0
    while float(matern_correlation(np.array(hi), nu)) > epsilon:
        lo, hi = hi, 2.0 * hi
    for _ in range(100):  # the Matern correlations decrease monotonically in r
        mid = 0.5 * (lo + hi)
        if float(matern_correlation(np.array(mid), nu)) > epsilon:
            lo = mid
        else:
            hi = mid
    return hi


def temporal_window(hyper: GPHyperparameters, epsilon: float) -> float:
    """Window ``W`` beyond which the temporal correlation is below ``epsilon`` [time units].

    Args:
        hyper: Hyperparameters (temporal kernel, ``l_t``, ``nu``).
        epsilon: Correlation threshold in (0, 1).

    Returns:
        ``l_t * correlation_radius(...)``; ``inf`` for ``temporal_kernel="none"``.
    """
    if hyper.temporal_kernel == "none":
        return math.inf
    return hyper.temporal_lengthscale * correlation_radius(hyper.temporal_kernel,
                                                           hyper.temporal_nu, epsilon)


class _Factor:
    """Lower Cholesky factor that grows by block rows and shrinks from the end."""

    def __init__(self) -> None:
        self.buf = np.zeros((64, 64))
        self.n = 0
        self.total_jitter = 0.0

    def truncate(self, n: int) -> None:
        self.n = n

    def append(self, cross: np.ndarray, block: np.ndarray) -> None:
        n, k = self.n, block.shape[0]
        if n + k > self.buf.shape[0]:
            cap = max(2 * self.buf.shape[0], n + k)
            buf = np.zeros((cap, cap))
            buf[:n, :n] = self.buf[:n, :n]
            self.buf = buf
        if n:
            b = scipy.linalg.solve_triangular(self.buf[:n, :n], cross, lower=True,
                                              check_finite=False)
            schur = block - b.T @ b
        else:
            b = np.zeros((0, k))
            schur = np.array(block, dtype=np.float64, copy=True)
        schur = 0.5 * (schur + schur.T)
        lower, jitter = cholesky_with_jitter(schur, "Gram matrix of new observations",
                                             scale=float(np.max(np.diagonal(block))))
        self.total_jitter += jitter * k
        self.buf[n:n + k, :n] = b.T
        self.buf[n:n + k, n:n + k] = lower
        self.n = n + k

    def shrink_to(self, size: int) -> None:
        """Release memory after a rebuild made the factor much smaller than its buffer."""
        if self.buf.shape[0] > 4 * max(size, 64):
            cap = max(2 * size, 64)
            buf = np.zeros((cap, cap))
            buf[:self.n, :self.n] = self.buf[:self.n, :self.n]
            self.buf = buf

    def solve_lower(self, rhs: np.ndarray) -> np.ndarray:
        if self.n == 0:
            return np.zeros_like(rhs, dtype=np.float64)
        return scipy.linalg.solve_triangular(self.buf[:self.n, :self.n], rhs, lower=True,
                                             check_finite=False)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        low = self.buf[:self.n, :self.n]
        return scipy.linalg.solve_triangular(low, self.solve_lower(rhs), lower=True, trans="T",
                                             check_finite=False)


class _Cell:
    r"""Members of one open cell and its merged observation, brought up to date lazily.

    The sums :math:`\sum w_i`, :math:`\sum w_i x_i`, :math:`\sum w_i y_i` give the centroid and
    the mean (O(1) per member). The displacement variance needs the quadratic form
    :math:`q = \sum_{i,j \in S} w_i w_j k(x_i, x_j)` over the strided subset :math:`S`; it is
    extended by the members that joined :math:`S` since the last update (one kernel block) and
    recomputed only when the stride changes (once per 256 members), so a member costs
    O(256) kernel evaluations amortised, never a recomputation over the whole cell. The values
    equal the per-cell recomputation (module docstring) up to rounding
    (``tests/gp/test_gp_bounded_merge.py`` keeps that recomputation as the oracle).
    """

    __slots__ = ("x", "y", "w", "_done", "_sw", "_swx", "_swy", "_stride", "_sub_x", "_sub_w",
                 "_quad", "_merged")

    def __init__(self) -> None:
        self.x: list[list[float]] = []  # member inputs (x, y, t)
        self.y: list[float] = []
        self.w: list[float] = []  # precision weights 1 / sigma_i^2
        self._done = 0  # members already in the sums
        self._sw, self._swx, self._swy = 0.0, np.zeros(3), 0.0
        self._stride = 0  # stride of the subset _quad covers (0: none yet)
        self._sub_x, self._sub_w = np.zeros((0, 3)), np.zeros(0)
        self._quad = 0.0
        self._merged: tuple[np.ndarray, float, float] | None = None

    def add(self, x: list[float], y: float, w: float) -> None:
        self.x.append(x)
        self.y.append(y)
        self.w.append(w)
        self._merged = None

    def merged(self, kernel: SeparableKernel, outputscale: float
               ) -> tuple[np.ndarray, float, float]:
        """The cell as one observation: ``(x_c, value, noise variance)``."""
        if self._merged is not None:
            return self._merged
        k = len(self.w)
        if k == 1:
            self._merged = (np.asarray(self.x[0]), self.y[0], 1.0 / self.w[0])
            return self._merged
        w_new = np.asarray(self.w[self._done:])
        self._sw += float(w_new.sum())
        self._swx = self._swx + w_new @ np.asarray(self.x[self._done:])
        self._swy += float(w_new @ np.asarray(self.y[self._done:]))
        self._done = k
        xc = self._swx / self._sw
        stride = max(1, math.ceil(k / _MAX_MERGE_MEMBERS))
        if stride != self._stride:
            self._stride = stride
            self._sub_x = np.asarray(self.x[::stride])
            self._sub_w = np.asarray(self.w[::stride])
            self._quad = float(self._sub_w @ kernel(self._sub_x, self._sub_x) @ self._sub_w)
        elif self._sub_w.size * stride < k:
            px = np.asarray(self.x[self._sub_w.size * stride::stride])
            pw = np.asarray(self.w[self._sub_w.size * stride::stride])
            self._quad += float(2.0 * self._sub_w @ kernel(self._sub_x, px) @ pw
                                + pw @ kernel(px, px) @ pw)
            self._sub_x = np.vstack([self._sub_x, px])
            self._sub_w = np.concatenate([self._sub_w, pw])
        s = float(self._sub_w.sum())
        cross = float(self._sub_w @ kernel(self._sub_x, xc[None, :])[:, 0])
        disp = self._quad / s**2 - 2.0 * cross / s + outputscale
        self._merged = (xc, self._swy / self._sw, 1.0 / self._sw + max(disp, 0.0))
        return self._merged


class BoundedSpatioTemporalGP(PosteriorPredictions):
    """GP posterior over ``(x, y, t)`` with bounded memory and update cost (module docstring).

    Same prediction interface as :class:`~stipp_planner.gp.posterior.SpatioTemporalGP`.
    Observations are expected roughly in time order (a robot's stream); older ones are
    accepted but may be dropped at once if they are already outside the window.

    Args:
        hyper: Kernel and noise hyperparameters.
        policy: Window, merge and cap settings.
        mean: Constant prior mean m of the field [field units].

    Raises:
        InvalidInputError: If ``hyper`` or ``policy`` has the wrong type or ``mean`` is not
            finite.
    """

    def __init__(self, hyper: GPHyperparameters, policy: BoundedPolicy | None = None,
                 mean: float = 0.0) -> None:
        if not isinstance(hyper, GPHyperparameters):
            raise InvalidInputError(f"BoundedSpatioTemporalGP: expected GPHyperparameters, "
                                    f"received {type(hyper).__name__}")
        policy = BoundedPolicy() if policy is None else policy
        if not isinstance(policy, BoundedPolicy):
            raise InvalidInputError(f"BoundedSpatioTemporalGP: expected a BoundedPolicy, "
                                    f"received {type(policy).__name__}")
        if isinstance(mean, bool) or not np.isscalar(mean) or not math.isfinite(float(mean)):
            raise InvalidInputError(f"BoundedSpatioTemporalGP: expected a finite prior mean, "
                                    f"received {mean!r}")
        self._hyper, self._policy, self._mean = hyper, policy, float(mean)
        self._kernel = SeparableKernel(hyper)
        self.window = temporal_window(hyper, policy.epsilon)
        f = policy.merge_fraction
        self._ds = f * hyper.spatial_lengthscale
        # Time bins also decide when cells close, so they exist for temporal_kernel="none" too.
        self._dt = f * hyper.temporal_lengthscale
        self._factor = _Factor()
        # Closed observations (rows [0, n_closed) of the factor), then the open ones.
        self._cx = np.zeros((0, 3))
        self._cy = np.zeros(0)
        self._cn = np.zeros(0)
        self._open: dict[tuple[int, int], _Cell] = {}
        self._open_bin: int | None = None
        self._ox = np.zeros((0, 3))
        self._oy = np.zeros(0)
        self._on = np.zeros(0)
        self._alpha: np.ndarray | None = None
        self._open_dirty = False
        self.t_newest = -math.inf
        self.t_cut = -math.inf
        self._stats: dict[str, int] = {"absorbed": 0, "merged": 0, "expired_on_arrival": 0,
                                      "expired": 0, "capped": 0, "rebuilds": 0}

    # Properties --------------------------------------------------------------------------

    @property
    def policy(self) -> BoundedPolicy:
        """The bounded-cost policy (read-only)."""
        return self._policy

    @property
    def X(self) -> np.ndarray:  # noqa: N802 - the conventional name of the design matrix
        """Kept (merged) observation inputs, shape ``(m, 3)``."""
        self._ensure_open()
        return np.vstack([self._cx, self._ox])

    @property
    def y(self) -> np.ndarray:
        """Kept (merged) observation values, shape ``(m,)``."""
        self._ensure_open()
        return np.concatenate([self._cy, self._oy])

    @property
    def noise_variances(self) -> np.ndarray:
        """Noise variance of each kept observation, shape ``(m,)`` [field units^2]."""
        self._ensure_open()
        return np.concatenate([self._cn, self._on])

    @property
    def n_observations(self) -> int:
        """Observations in the factor now (after merging and dropping), ``m``."""
        return int(self._cy.size + len(self._open))

    @property
    def valid_from(self) -> float:
        """Earliest query time whose dropped data all have correlation <= epsilon [time units]."""
        return self.t_cut + self.window

    @property
    def stats(self) -> dict[str, int]:
        """Counters of what the policy did.

        Samples ``absorbed``, ``merged`` into another and ``expired_on_arrival``; observations
        dropped by the window (``expired``) and by the cap (``capped``); factor ``rebuilds``.
        """
        out = dict(self._stats)
        out["merged"] += sum(len(c.w) for c in self._open.values()) - len(self._open)
        return out

    @property
    def factor_bytes(self) -> int:
        """Memory held by the Cholesky buffer [bytes]."""
        return int(self._factor.buf.nbytes)

    # Updates -----------------------------------------------------------------------------

    def add_observations(self, X: np.ndarray, y: np.ndarray,  # noqa: N803
                         noise_variance: np.ndarray | float | None = None) -> None:
        """Absorb observations: merge, drop what left the window, enforce the cap.

        Args:
            X: Inputs, shape ``(k, 3)``, columns ``x, y, t`` [map units, time units].
            y: Observed values, shape ``(k,)`` [field units].
            noise_variance: Per-observation noise variance, scalar or ``(k,)``; ``None`` uses
                ``hyper.noise_variance`` [field units^2].

        Raises:
            InvalidInputError: On wrong shapes, NaN/inf, or a non-positive noise variance.
            NumericalError: If the Gram matrix is singular even with jitter.
        """
        x_new = as_points(X, "X")
        k = x_new.shape[0]
        y_new = as_values(y, "y", k)
        noise = as_noise(noise_variance, "noise_variance", k, self._hyper.noise_variance)
        if k == 0:
            return
        self._stats["absorbed"] += k
        order = np.argsort(x_new[:, 2], kind="stable")
        self.t_newest = max(self.t_newest, float(x_new[order[-1], 2]))
        late_x, late_y, late_n = [], [], []
        # Python floats: per-sample numpy scalar indexing cost more than the rest of the loop.
        rows, values = x_new[order].tolist(), y_new[order].tolist()
        weights = (1.0 / noise[order]).tolist()
        for xi, yi, wi, ni in zip(rows, values, weights, noise[order].tolist(), strict=True):
            if xi[2] < self.t_newest - self.window:
                self._stats["expired_on_arrival"] += 1
                continue
            b = self._bin(xi[2])
            if self._dt == 0 or (self._open_bin is not None and b < self._open_bin):
                late_x.append(xi)
                late_y.append(yi)
                late_n.append(ni)
                continue
            if self._open_bin is None or b > self._open_bin:
                self._close_open_cells()
                self._open_bin = b
            key = self._cell_key(xi)
            if key not in self._open and len(self._open) >= _MAX_OPEN_CELLS:
                self._close_open_cells()
            cell = self._open.get(key)
            if cell is None:
                cell = self._open[key] = _Cell()
            cell.add(xi, yi, wi)
        if late_x:  # merging off, or a bin that already closed: each its own observation
            self._close_open_cells()
            self._append_closed(np.array(late_x), np.array(late_y), np.array(late_n))
        self._open_dirty = True  # re-merged when next needed (a prediction, X, ...)
        self._enforce_bounds()
        self._alpha = None

    def _bin(self, t: float) -> int:
        return 0 if self._dt == 0 else math.floor(t / self._dt)

    def _cell_key(self, x: list[float]) -> tuple[int, int]:
        return (math.floor(x[0] / self._ds), math.floor(x[1] / self._ds))

    def _merged(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The open cells as merged observations (in insertion order); only changed cells work."""
        rows = [c.merged(self._kernel, self._hyper.outputscale) for c in self._open.values()]
        return (np.array([r[0] for r in rows]).reshape(-1, 3), np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]))

    def _append_closed(self, x: np.ndarray, y: np.ndarray, n: np.ndarray) -> None:
        """Append closed observations (the open block must be empty)."""
        self._factor.append(self._kernel(self._cx, x), self._block(x, n))
        self._cx = np.vstack([self._cx, x])
        self._cy = np.concatenate([self._cy, y])
        self._cn = np.concatenate([self._cn, n])

    def _block(self, x: np.ndarray, n: np.ndarray) -> np.ndarray:
        block = self._kernel(x, x)
        block[np.diag_indices(x.shape[0])] += n
        return block

    def _close_open_cells(self) -> None:
        if not self._open:
            return
        x, y, n = self._merged()
        self._stats["merged"] += sum(len(c.w) for c in self._open.values()) - len(self._open)
        self._factor.truncate(self._cy.size)
        self._ox, self._oy, self._on = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
        self._open = {}
        self._append_closed(x, y, n)

    def _ensure_open(self) -> None:
        """Bring the open cells' rows of the factor up to date if samples joined them."""
        if self._open_dirty:
            self._refresh_open()

    def _refresh_open(self) -> None:
        """Re-merge the open cells and put them back at the end of the factor."""
        self._open_dirty = False
        self._factor.truncate(self._cy.size)
        x, y, n = self._merged()
        if x.shape[0]:
            self._factor.append(self._kernel(self._cx, x), self._block(x, n))
        self._ox, self._oy, self._on = x, y, n

    def _enforce_bounds(self) -> None:
        """Drop what left the window (with hysteresis) and what exceeds the cap; rebuild."""
        if self._cy.size == 0:
            return
        t_oldest = float(self._cx[:, 2].min())
        cut = -math.inf
        if t_oldest < self.t_newest - (1.0 + self._policy.slack_fraction) * self.window:
            cut = self.t_newest - self.window
        keep = self._cx[:, 2] >= cut
        expired = int((~keep).sum())
        over = int(keep.sum()) + len(self._open) - self._policy.max_observations
        capped = 0
        if over > 0:
            # Keep the cap with room for one slack's worth of growth, so it is not hit per update.
            room = int(self._policy.slack_fraction * self._policy.max_observations)
            idx = np.flatnonzero(keep)
            capped = min(idx.size, over + room)
            keep[idx[np.argsort(self._cx[idx, 2], kind="stable")[:capped]]] = False
        if not (~keep).any():
            return
        if capped:
            cut = max(cut, float(self._cx[~keep, 2].max()))
        self.t_cut = max(self.t_cut, cut)
        self._stats["expired"] += expired
        self._stats["capped"] += capped
        self._stats["rebuilds"] += 1
        cx, cy, cn = self._cx[keep], self._cy[keep], self._cn[keep]
        self._cx, self._cy, self._cn = np.zeros((0, 3)), np.zeros(0), np.zeros(0)
        self._factor = _Factor()
        self._append_closed(cx, cy, cn)
        self._refresh_open()
        self._factor.shrink_to(self.n_observations)

    # Predictions -------------------------------------------------------------------------

    def _factorization(self) -> _Factor:
        self._ensure_open()
        return self._factor

    def summary(self) -> dict[str, Any]:
        """Counters and sizes for diagnostics: absorbed, merged, expired, capped, kept, window."""
        return {**self.stats, "kept": self.n_observations, "window_s": self.window,
                "valid_from": self.valid_from, "factor_mb": self.factor_bytes / 2**20}
