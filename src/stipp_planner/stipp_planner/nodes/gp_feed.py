"""The mapper's GP feed: admitted samples waiting for the GP, appended in pieces that fit.

Booth & Carpin, Methods B: the map is the exact GP posterior, updated incrementally. The mapper
admits what it received through its :class:`~stipp_planner.nodes.common.SampleGate` into
:attr:`GPFeed.pending`; every update :meth:`GPFeed.feed` takes the next piece that fits the
memory bound and the time budget (:class:`~stipp_planner.gp.intake.IntakeSizer`), appends it to
the GP in one block (one Cholesky extension), splits off only the samples the GP refuses
(``gp_refused``), refuses what an exact GP at ``max_memory_mb`` cannot hold
(``over_memory_bound``) and records each sample's update latency (arrival to being in the GP)
and compute time for ``/diagnostics``. A bounded GP's temporal cut is passed on to the
accepted-sample store and the gate's duplicate memory.

No rclpy: the node hands in its GP, gate, store and logger (anything with ``info``, ``warn``
and ``error`` taking ``throttle_duration_sec``, such as an rclpy logger).
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np

from stipp_planner.gp.admission import add_each
from stipp_planner.gp.bounded import BoundedSpatioTemporalGP
from stipp_planner.gp.intake import IntakeSizer
from stipp_planner.nodes.accepted_samples import AcceptedSamples
from stipp_planner.nodes.common import SampleGate

__all__ = ["GPFeed", "sample_arrays"]

#: Samples whose latency and compute time the percentiles of ``/diagnostics`` span.
STATS_WINDOW = 10_000


def sample_arrays(msgs: list[Any], mission_start: float,
                  use_noise: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The GP's inputs of ``stipp_msgs/Sample`` messages.

    Args:
        msgs: The samples (n).
        mission_start: ROS time of survey time 0 [s].
        use_noise: Whether each sample's own ``noise_variance`` is used.

    Returns:
        ``X`` (n x 3: x, y, survey time [s]), values (n,) and noise variances (n,) or ``None``
        if ``use_noise`` is false.
    """
    # Stamps in seconds as ros_io.stamp_to_seconds gives them (ros_io imports rclpy).
    cols = np.array([(m.x, m.y, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.value,
                      m.noise_variance) for m in msgs], dtype=float).reshape(-1, 5)
    X = cols[:, :3].copy()  # noqa: N806
    X[:, 2] -= mission_start
    noise = cols[:, 4].copy() if use_noise else None
    return X, cols[:, 3].copy(), noise


class GPFeed:
    """Admitted samples on their way into the GP (see the module docstring).

    Args:
        max_memory_mb: The mapper's memory bound [MiB].
        grid_cells: Posterior grid cells (``grid_nx * grid_ny``).

    Attributes:
        pending: Admitted samples not yet in the GP, as (message, arrival [s, monotonic]).
        sizer: Sizes each piece.
        pieces: Blocks appended to the GP so far.
        latency: Arrival to being in the GP, per sample, of the newest ones [s].
        compute: Block update time per sample, of the newest ones [s].
        newest_stamp: ROS time of the newest sample in the GP [s].
    """

    def __init__(self, max_memory_mb: float, grid_cells: int) -> None:
        self.pending: list[tuple[Any, float]] = []
        self.sizer = IntakeSizer(max_memory_mb, grid_cells)
        self.pieces = 0
        self.latency: deque[float] = deque(maxlen=STATS_WINDOW)
        self.compute: deque[float] = deque(maxlen=STATS_WINDOW)
        self.newest_stamp = -math.inf
        self._t_cut = -math.inf
        self._next_progress_log = 0.0

    def take_piece(self, gp: Any, gate: SampleGate, max_memory_mb: float, grid_cells: int,
                   logger: Any) -> list[tuple[Any, float]]:
        """The next piece of the queue that fits the memory bound and the time budget.

        An exact GP as large as ``max_memory_mb`` allows refuses the rest (``over_memory_bound``,
        counted and logged) instead of losing it (gp.intake).
        """
        self.sizer.max_memory_mb = max_memory_mb
        self.sizer.grid_cells = grid_cells
        bounded = isinstance(gp, BoundedSpatioTemporalGP)
        capacity = None if bounded else gp.factor_capacity
        if capacity is not None:
            room = self.sizer.room(gp.n_observations, capacity)
            if room < len(self.pending):
                over = len(self.pending) - room
                self.pending = self.pending[:room]
                gate.refuse(over, "over_memory_bound")
                logger.error(
                    f"the exact GP holds {gp.n_observations} samples, the most max_memory_mb "
                    f"{max_memory_mb:g} allows: {over} refused (over_memory_bound); use "
                    "bounded:=true for long missions or raise max_memory_mb",
                    throttle_duration_sec=10.0)
        k = self.sizer.piece(len(self.pending), gp.n_observations, capacity,
                             gp.policy.max_observations if bounded else None)
        queued, self.pending = self.pending[:k], self.pending[k:]
        return queued

    def feed(self, gp: Any, gate: SampleGate, accepted: AcceptedSamples, use_noise: bool,
             max_memory_mb: float, grid_cells: int, logger: Any) -> bool:
        """Append the next piece of :attr:`pending` to ``gp`` in one block.

        Args:
            gp: The mapper's GP (exact or bounded).
            gate: The mapper's gate (refusals are counted there; its duplicate memory follows
                a bounded GP's temporal cut).
            accepted: The store of the samples in the GP (they are appended to it).
            use_noise: The ``use_sample_noise`` parameter.
            max_memory_mb: The ``max_memory_mb`` parameter [MiB].
            grid_cells: ``grid_nx * grid_ny``.
            logger: Where progress and refusals are logged.

        Returns:
            Whether samples reached the GP (the map's data changed).
        """
        if not self.pending:
            return False
        queued = self.take_piece(gp, gate, max_memory_mb, grid_cells, logger)
        n_before = gp.n_observations
        if not queued:
            return False
        batch = [m for m, _ in queued]
        tic = time.monotonic()
        X, y, noise = sample_arrays(batch, gate.mission_start, use_noise)  # noqa: N806
        try:
            refused = add_each(gp, X, y, noise)
        except MemoryError:  # the estimate was short: put the piece back, take smaller ones
            self.pending = queued + self.pending
            self.sizer.max_piece = max(1, len(queued) // 2)
            logger.error(f"no memory to add {len(queued)} samples to the GP; "
                         f"retrying in pieces of {self.sizer.max_piece}")
            return False
        self.sizer.took(n_before, len(queued), time.monotonic() - tic)
        self.pieces += 1
        if refused:  # one poison sample must not cost the others their place in the map
            gate.refuse(len(refused))
            logger.error(
                f"the GP refused {len(refused)} of {len(batch)} samples, counted as "
                f"gp_refused (first: {refused[0][1]})", throttle_duration_sec=5.0)
            bad = {i for i, _ in refused}
            keep = [i for i in range(len(queued)) if i not in bad]
            queued = [queued[i] for i in keep]
            batch = [m for m, _ in queued]
            X = X[keep]  # noqa: N806
            if not batch:
                return False
        done = time.monotonic()
        first = not self.latency  # nothing reached the GP before this batch
        self.compute.extend([(done - tic) / len(batch)] * len(batch))
        self.latency.extend(done - arrived for _, arrived in queued)
        self.newest_stamp = max(self.newest_stamp, float(X[:, 2].max()) + gate.mission_start)
        accepted.extend(batch)
        self._log_progress(first, len(batch), gate.counts["accepted"], done, logger)
        cut = getattr(gp, "t_cut", -math.inf)
        if cut > self._t_cut:  # bounded: keep only the window of raw samples and their keys
            self._t_cut = cut
            start = gate.mission_start
            accepted.keep_from(cut + start)
            gate.forget_before(cut + start)
        return True

    def _log_progress(self, first: bool, n_batch: int, n_gp: int, done: float,
                      logger: Any) -> None:
        """An operator replaying a bag or starting a robot wants to see data arrive."""
        # rclpy's logger inspects the caller's frame (os.path.realpath) on every call, even a
        # throttled one: at 100 updates/s that was a tenth of the mapper's time. Throttle here.
        if first:
            logger.info(f"first samples in the GP ({n_batch})")
        elif done >= self._next_progress_log:
            logger.info(f"{n_gp} samples accepted so far")
        if first or done >= self._next_progress_log:
            self._next_progress_log = done + 10.0
