r"""Information gain of candidate observations over a space-time query grid (IIG-ST's utility).

Booth & Carpin, Methods E (eq. 9-10) and Algorithm 1. For a tree node whose branch holds the past
observations plus the planned ones on the way to it (set :math:`A`), the gain of a further
observation :math:`z` is the sum over the query grid of marginal entropy reductions,

.. math::

    I(z \mid A) = \sum_i \tfrac12 \left[\log \sigma_{i \mid A} - \log \sigma_{i \mid A, z}\right],
    \qquad
    \sigma_{i \mid A, z} = \sigma_{i \mid A} - \frac{c_A(g_i, z)^2}{\sigma_A^2(z) + \sigma_n^2},

with :math:`c_A(g, z) = k(g, z) - k(g, A) w` and :math:`w = K_A^{-1} k(A, z)` (a rank-one update of
the grid variance). A node's gain is cumulative along its branch (Algorithm 1 starts from
:math:`I_{near}`), so ``child.gain = parent.gain + I(z | A)``.

One concern per module, behind one backend interface (:mod:`.backend`):

- :mod:`.model`: :class:`InformationModel`, the public API (validation, node states);
- :mod:`.state`: :class:`BranchState`, what a tree node carries;
- :mod:`.cache`: the node-variance LRU cache over a pool of preallocated grid buffers;
- :mod:`.time_basis`: the rank-revealing compression of the temporal factor;
- :mod:`.exact`: the exact backend (float64 Kronecker rank-one updates over a node store,
  batched across parents);
- :mod:`.native_adapter`: the compiled kernel (``csrc/exact_gain.cpp``) evaluating a batch;
- :mod:`.torch_kernel`: the same arithmetic as torch operations (the fallback);
- :mod:`.love`: the LOVE backend (GPyTorch ``fast_pred_var``), the paper's method;
- :mod:`.threads`: intra-op threads or worker threads.

Memory: a node keeps its store rows (its point, its row of :math:`L^{-1}`, its grid factor rows:
about 6 kB at n = 100); the grid variances (float64, ``m`` values = 250 kB at m = 31,250) live
in the LRU cache of ``cache_bytes`` (default 256 MiB), only for nodes that may be extended
(:meth:`InformationModel.extend_batch`'s ``keep_variance``). An evicted node's variance is
recomputed exactly from its parent's when needed, so every number stays float64-exact.

Pending observations (``pending_X``: planned samples of other vehicles, with no value yet)
condition the root like past ones; the variance never depends on observed values.
"""

from stipp_planner.gp.information.cache import VariancePool
from stipp_planner.gp.information.exact import LOG_UNDERFLOW
from stipp_planner.gp.information.model import BACKENDS, KERNELS, InformationModel
from stipp_planner.gp.information.state import BranchState
from stipp_planner.gp.information.time_basis import TIME_BASIS_TOLERANCE, build_time_basis

#: Kept under its former name (tests and notebooks read it).
_LOG_UNDERFLOW = LOG_UNDERFLOW

__all__ = [
    "BACKENDS",
    "KERNELS",
    "TIME_BASIS_TOLERANCE",
    "BranchState",
    "InformationModel",
    "VariancePool",
    "build_time_basis",
]
