r"""Which past observations the planner plans with: all of them, bounded for long missions.

Booth & Carpin plan on every observation of a 100 s survey (21 samples). The information model
costs :math:`O(n^2)` memory and :math:`O(n)` per candidate in the number :math:`n` of past
observations (:mod:`~stipp_planner.gp.information`), so a robot that surveys for hours, or
samples at a high rate, would make every replanning slower and larger without bound. Two
rules, both off in the paper's settings (21 samples, no window):

1. **Temporal window** (``window`` finite): observations older than ``window`` before the
   newest one are left out. With the separable kernel, an observation older than
   :math:`W = \ell_t \sqrt{2 \ln(1/\varepsilon)}` (RBF time factor;
   :func:`~stipp_planner.gp.bounded.temporal_window`) has prior correlation below
   :math:`\varepsilon` with every planned observation, so its effect on a candidate's gain
   is of that order.
2. **Cap** (``max_samples``): at most the newest ``max_samples`` are kept, so one replanning's
   cost is bounded whatever the mission length or the sample rate.
"""

from __future__ import annotations

import math

import numpy as np

from stipp_planner.errors import ConfigError

__all__ = ["planning_samples"]


def planning_samples(
    samples_X: np.ndarray,  # noqa: N803 - the conventional name of the design matrix
    samples_y: np.ndarray,
    max_samples: int,
    window: float = math.inf,
) -> tuple[np.ndarray, np.ndarray]:
    """The observations to plan with (see the module docstring).

    Args:
        samples_X: Observation inputs ``(x, y, t)``, shape ``(n, 3)``, in arrival order.
        samples_y: Observed values, shape ``(n,)``.
        max_samples: Most observations kept, the newest (by time) first (``>= 1``).
        window: Observations older than ``window`` before the newest are dropped [time units];
            ``inf`` keeps every time.

    Returns:
        ``(X, y)``: the kept observations in their arrival order (views when nothing is
        dropped).

    Raises:
        ConfigError: If ``max_samples < 1`` or ``window`` is not positive.
    """
    if isinstance(max_samples, bool) or int(max_samples) != max_samples or max_samples < 1:
        raise ConfigError(f"max_planning_samples must be an integer >= 1, got {max_samples!r}")
    if not window > 0:
        raise ConfigError(f"the planning window must be > 0 [time units], got {window!r}")
    n = samples_y.shape[0]
    if n == 0:
        return samples_X, samples_y
    t = samples_X[:, 2]
    keep = None
    if math.isfinite(window):
        recent = t >= float(t.max()) - window
        if not recent.all():
            keep = recent
    if (n if keep is None else int(keep.sum())) > max_samples:
        # The newest max_samples by time (stable among equal times), within the window.
        order = np.argsort(-t, kind="stable")
        if keep is not None:
            order = order[keep[order]]
        keep = np.zeros(n, dtype=bool)
        keep[order[:max_samples]] = True
    if keep is None:
        return samples_X, samples_y
    return samples_X[keep], samples_y[keep]
