r"""Continuous sensing: the readings a vehicle takes along the legs of a planning tree.

Booth & Carpin count one observation per tree node (Algorithm 1, eq. 10): the vehicle samples
once per sampling interval, at the waypoints. A real survey sensor reads at a fixed rate while
the vehicle moves. With ``sensing = "along_legs"`` a leg from a node at
:math:`(x_p, y_p, t_p)` to its child at :math:`(x_c, y_c, t_c)` takes :math:`r` readings at

.. math::

    z_j = (x_p, y_p, t_p) + \tfrac{j}{r} \left[(x_c, y_c, t_c) - (x_p, y_p, t_p)\right],
    \qquad j = 1, \dots, r,

the positions of a vehicle that flies the leg straight at constant speed (as
``stipp_field_sim.vehicle.Vehicle`` does on schedule), the last reading at the child itself.
``sample_interval`` gives :math:`r = \Delta t / \text{sample\_interval}` (the same for every
leg; ``sampling_interval`` must be a whole multiple of it); ``sample_spacing`` gives
:math:`r = \max(1, \lceil L / \text{sample\_spacing} \rceil)` for a leg of length :math:`L`,
readings evenly spread, at most ``sample_spacing`` apart.

The child's information is the exact joint gain of the leg's readings conditioned in order on
the branch's earlier readings: :math:`I(z_1, \dots, z_r \mid A) = \sum_j I(z_j \mid A, z_{<j})`
(the chain rule of eq. 10's grid entropy, which telescopes to
:math:`\sum_i \tfrac12[\log\sigma_{i|A} - \log\sigma_{i|A,z_{1..r}}]`). It is computed as
:math:`r` sequential single-observation updates of the branch state the tree already carries
(:meth:`~stipp_planner.gp.information.InformationModel.extend_batch`, the exact or compiled
path), each of a whole batch of legs at once; the intermediate states are hidden links of the
child's branch, not tree nodes. With one reading per leg the child is exactly the ``nodes``
child (same call, same arguments).

Not covered: a fleet's pending observations (other vehicles' plans,
:mod:`~stipp_planner.planning.fleet_rules`) are still their waypoints, not their leg readings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from stipp_planner.errors import InvalidInputError

__all__ = [
    "SENSING_MODES", "LegSensing", "extend_along_legs", "leg_readings", "sensor_interval",
]

#: Sensing models of the planner: one reading per tree node (the paper) or every reading the
#: vehicle takes along its legs.
SENSING_MODES: tuple[str, ...] = ("nodes", "along_legs")
_RATIO_TOL = 1e-9


@dataclass(frozen=True)
class LegSensing:
    """How many readings a leg takes, and where.

    Attributes:
        mode: ``"nodes"`` (one reading per node, the paper) or ``"along_legs"``.
        sample_interval: Time between two readings [time units]; ``0`` when unset.
        sample_spacing: Distance between two readings [map units]; ``0`` when unset.
            With ``"along_legs"`` exactly one of the two is set.

    Raises:
        InvalidInputError: On an unknown mode, a negative value, neither or both of the two
            set with ``"along_legs"``, or either set with ``"nodes"``.
    """

    mode: str = "nodes"
    sample_interval: float = 0.0
    sample_spacing: float = 0.0

    def __post_init__(self) -> None:
        """Validate the mode and the rate."""
        check_sensing(self.mode, self.sample_interval, self.sample_spacing)

    @property
    def along_legs(self) -> bool:
        """Whether readings along the legs are counted."""
        return self.mode == "along_legs"

    def counts(self, lengths: np.ndarray, sampling_interval: float) -> np.ndarray:
        """Readings per leg.

        Args:
            lengths: Leg lengths, shape ``(k,)`` [map units].
            sampling_interval: Time a leg spans [time units].

        Returns:
            Readings of each leg, shape ``(k,)``, each ``>= 1`` (int64).

        Raises:
            InvalidInputError: If ``sampling_interval`` is not a whole multiple of
                ``sample_interval``.
        """
        lengths = np.asarray(lengths, dtype=float).reshape(-1)
        if not self.along_legs:
            return np.ones(lengths.shape[0], dtype=np.int64)
        if self.sample_interval > 0:
            r = readings_per_interval(sampling_interval, self.sample_interval)
            return np.full(lengths.shape[0], r, dtype=np.int64)
        r = np.ceil(lengths / self.sample_spacing - _RATIO_TOL)
        return np.maximum(r, 1.0).astype(np.int64)

    def max_count(self, step_length: float, sampling_interval: float) -> int:
        """Most readings a leg of at most ``step_length`` takes."""
        return int(self.counts(np.array([step_length]), sampling_interval)[0])


def check_sensing(mode: object, sample_interval: object, sample_spacing: object) -> None:
    """Check a sensing mode and its rate (shared by :class:`LegSensing` and the configs).

    Raises:
        InvalidInputError: As :class:`LegSensing`.
    """
    if mode not in SENSING_MODES:
        raise InvalidInputError(f"sensing must be one of {list(SENSING_MODES)}, got {mode!r}")
    for name, value in (("sample_interval", sample_interval), ("sample_spacing", sample_spacing)):
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or value < 0):
            raise InvalidInputError(
                f"{name} must be a finite number >= 0 (0: unset), got {value!r}")
    both = (sample_interval > 0, sample_spacing > 0)  # type: ignore[operator]
    if mode == "nodes" and any(both):
        raise InvalidInputError(
            "sample_interval and sample_spacing apply only with sensing: along_legs, got "
            f"sensing: nodes with sample_interval={sample_interval}, "
            f"sample_spacing={sample_spacing}")
    if mode == "along_legs" and sum(both) != 1:
        raise InvalidInputError(
            "sensing: along_legs needs exactly one of sample_interval [time units] or "
            f"sample_spacing [map units] > 0, got sample_interval={sample_interval}, "
            f"sample_spacing={sample_spacing}")


def readings_per_interval(sampling_interval: float, sample_interval: float) -> int:
    """Readings per leg, ``sampling_interval / sample_interval``, a whole number ``>= 1``.

    Raises:
        InvalidInputError: If the ratio is not a whole number ``>= 1``.
    """
    ratio = sampling_interval / sample_interval
    r = round(ratio)
    if r < 1 or abs(ratio - r) > _RATIO_TOL * max(1.0, ratio):
        raise InvalidInputError(
            "sampling_interval must be a whole multiple (>= 1) of sample_interval, got "
            f"sampling_interval={sampling_interval} and sample_interval={sample_interval}")
    return int(r)


def leg_readings(start: np.ndarray, end: np.ndarray, count: int) -> np.ndarray:
    """The readings ``(x, y, t)`` of one leg, shape ``(count, 3)``, the last one ``end``.

    Args:
        start: The leg's start ``(x, y, t)`` (the parent node; its reading is not repeated).
        end: The leg's end ``(x, y, t)`` (the child node).
        count: Readings on the leg, ``>= 1``.
    """
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    frac = np.arange(1, count + 1, dtype=float) / count
    out = a[None, :] + frac[:, None] * (b - a)[None, :]
    out[-1] = b
    return out


def extend_along_legs(
    model: Any, parents: Sequence[Any], start: np.ndarray, end: np.ndarray,
    counts: np.ndarray, keep_variance: np.ndarray | None = None,
) -> tuple[list[Any], int]:
    """Child states of legs: ``parents[i]`` plus the ``counts[i]`` readings of leg ``i``.

    Reading ``j`` of every leg that has one is one batched model call, conditioned on
    reading ``j - 1`` of the same leg (the exact sequential update, see the module docstring).
    The hidden intermediate states' grid variances are released as soon as the next reading
    is computed; their store rows live on as links of the child's branch.

    Args:
        model: An information model (``extend_batch`` and ``release``; without
            ``extend_batch``, ``extend`` one reading at a time).
        parents: One branch state per leg.
        start: Leg starts ``(x, y, t)``, shape ``(k, 3)`` (the parents' nodes).
        end: Leg ends ``(x, y, t)``, shape ``(k, 3)`` (the children's nodes).
        counts: Readings per leg, shape ``(k,)``, each ``>= 1``.
        keep_variance: Whether each child's grid variance is kept, shape ``(k,)``
            (intermediate readings always keep theirs until the next one is computed).

    Returns:
        ``(children, readings)``: ``k`` child states and the readings evaluated.

    Raises:
        InvalidInputError: On mismatched shapes or a count below 1.
    """
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    c = np.asarray(counts, dtype=np.int64).reshape(-1)
    k = len(parents)
    if a.shape != (k, 3) or b.shape != (k, 3) or c.shape != (k,):
        raise InvalidInputError(
            f"extend_along_legs: expected start and end of shape ({k}, 3) and counts of shape "
            f"({k},), got {a.shape}, {b.shape} and {c.shape}")
    if k and int(c.min()) < 1:
        raise InvalidInputError(f"extend_along_legs: counts must be >= 1, got {c.tolist()}")
    keep = None if keep_variance is None else np.asarray(keep_variance, dtype=bool).reshape(-1)
    current = list(parents)
    out: list[Any] = list(parents)
    readings = 0
    extend_batch = getattr(model, "extend_batch", None)
    for j in range(1, int(c.max()) + 1 if k else 1):
        active = np.flatnonzero(c >= j)
        cj = c[active]
        last = cj == j
        pts = a[active] + (j / cj)[:, None] * (b[active] - a[active])
        pts[last] = b[active[last]]  # the node itself, bit for bit
        if keep is None:  # every state keeps its variance (the model's default)
            keep_j = None
        else:
            keep_j = np.where(last, keep[active], True)
        par = [current[i] for i in active.tolist()]
        if extend_batch is not None:
            if keep_j is None:
                states = extend_batch(par, pts)
            else:
                states = extend_batch(par, pts, keep_variance=keep_j)
        else:
            states = [model.extend(p, x[None, :])[0] for p, x in zip(par, pts, strict=True)]
        readings += active.size
        for i, s, was in zip(active.tolist(), states, par, strict=True):
            if j > 1:
                model.release(was)  # a hidden intermediate: its successor now exists
            current[i] = s
            if c[i] == j:
                out[i] = s
    return out, readings


def sensor_interval(config: Any, sample_interval: float | None = None) -> float:
    """Time between the simulated vehicle's readings [time units].

    Args:
        config: The planner's configuration (a :class:`~stipp_planner.planning.config.
            PlannerConfig`; not imported: config imports this module).
        sample_interval: An explicit rate (e.g. every arm of an experiment senses along its
            legs, whatever its planner counts); ``None``: the configuration's.

    Raises:
        InvalidInputError: If the rate is not a positive finite number, or ``None`` with
            ``sample_spacing``: the simulated sensor reads at a fixed rate in time.
    """
    if sample_interval is not None:
        if not (isinstance(sample_interval, (int, float)) and 0 < sample_interval < math.inf):
            raise InvalidInputError(
                f"sample_interval must be a positive finite time, got {sample_interval!r}")
        return float(sample_interval)
    if config.sensing != "along_legs":
        return config.sampling_interval
    if config.sample_interval > 0:
        return config.sample_interval
    raise InvalidInputError(
        "the simulated vehicle's sensor reads at a fixed rate in time; with sensing: "
        f"along_legs and sample_spacing={config.sample_spacing} give it a sample_interval")
