"""The mapper's accepted samples, stored as columns rather than as messages.

The mapper keeps every accepted sample (the bounded mapper: those of the temporal window) to
rebuild its GP after a parameter change or a refit and to publish ``training_set``. At sensor
rates a window holds hundreds of thousands of samples: as ``stipp_msgs/Sample`` objects that
is about 1 kB each, as columns 56 bytes. Messages are built again only when ``training_set``
is published.
"""

from __future__ import annotations

import numpy as np

from stipp_msgs.msg import Sample as SampleMsg

__all__ = ["AcceptedSamples"]


class AcceptedSamples:
    """Columns ``x, y, value, noise_variance, stamp`` plus stamp parts and interned names."""

    def __init__(self) -> None:
        self._chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._n = 0
        self._names: dict[str, int] = {}  # frame_id and sensor_id strings -> index

    def __len__(self) -> int:
        return self._n

    def _index(self, name: str) -> int:
        return self._names.setdefault(name, len(self._names))

    def extend(self, msgs: list[SampleMsg]) -> None:
        """Append messages (in order)."""
        if not msgs:
            return
        index = self._index
        rows = [(m.x, m.y, m.value, m.noise_variance, m.header.stamp.sec, m.header.stamp.nanosec,
                 index(m.header.frame_id), index(m.sensor_id)) for m in msgs]
        floats = np.array([r[:4] for r in rows], dtype=float)
        stamps = np.array([r[4:6] for r in rows], dtype=np.int64)
        # The same float seconds as ros_io.stamp_to_seconds (the GP's inputs on a rebuild).
        floats = np.column_stack([floats, stamps[:, 0] + stamps[:, 1] * 1e-9])
        names = np.array([r[6:] for r in rows], dtype=np.int32)
        self._chunks.append((floats, stamps, names))
        self._n += len(msgs)

    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._chunks:
            return np.zeros((0, 5)), np.zeros((0, 2), dtype=np.int64), \
                np.zeros((0, 2), dtype=np.int32)
        if len(self._chunks) > 1:
            self._chunks = [tuple(np.concatenate(c) for c in zip(*self._chunks, strict=True))]
        return self._chunks[0]

    def arrays(self, mission_start: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``X`` (n x 3: x, y, stamp - mission_start), values (n,), noise variances (n,)."""
        floats, _, _ = self._columns()
        X = np.column_stack([floats[:, 0], floats[:, 1], floats[:, 4] - mission_start])  # noqa: N806
        return X, floats[:, 2].copy(), floats[:, 3].copy()

    def keep_from(self, stamp: float) -> None:
        """Drop the samples stamped before ``stamp`` [s, ROS time]."""
        floats, stamps, names = self._columns()
        keep = floats[:, 4] >= stamp
        self._chunks = [(floats[keep], stamps[keep], names[keep])]
        self._n = int(keep.sum())

    def messages(self) -> list[SampleMsg]:
        """The samples as messages again, in order (for ``training_set``)."""
        floats, stamps, names = self._columns()
        strings = list(self._names)
        out = []
        for (x, y, value, noise, _), (sec, nsec), (frame, sensor) in zip(
                floats.tolist(), stamps.tolist(), names.tolist(), strict=True):
            m = SampleMsg(x=x, y=y, value=value, noise_variance=noise, sensor_id=strings[sensor])
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.header.frame_id = strings[frame]
            out.append(m)
        return out
