r"""Crash-tolerant rosbag2 writer: MCAP storage, raw CDR in, small chunks flushed often.

ROS-free (no rclpy). A survey is hours of robot time, so a recorder killed mid-survey must
leave a file from which every complete chunk can be read (issue 8, "Faults"). ``rosbags``
writes standard rosbag2 bags (``metadata.yaml`` + one ``.mcap`` file, read by ``ros2 bag``
and Foxglove), but it closes a chunk only every 1 MiB and writes the MCAP summary only at
:meth:`close`. :class:`BagWriter` therefore also closes the pending chunk when it grows past
``chunk_bytes`` or when ``flush_interval`` seconds have passed since the last flush, and hands
the bytes to the operating system (``flush`` and, optionally, ``fsync``). At most the messages
of the last ``flush_interval`` seconds are lost if the process dies.

The flush reaches into ``rosbags``' MCAP storage (``storage.close_chunk()`` and ``storage.bio``);
``requirements.lock`` pins the version this was written against (0.11.9).

Layout of a recording made by the recorder node (``stipp_planner recorder``)::

    <bag_dir>/<bag_name>/                survey folder
        <bag_name>_0/                    split 0: a complete rosbag2 bag
            metadata.yaml
            <bag_name>_0.mcap
        <bag_name>_1/                    split 1 (a restarted recorder), and so on

Each split is a normal bag (``ros2 bag info <bag_name>_0``); :mod:`stipp_planner.bag.reader`
merges the splits of a survey folder.

Reference: the recorded survey is that of Booth & Carpin, Section V; the node graph and its
topics are those of issue 7.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys.store import Typestore

from stipp_planner.bag.typestore import stipp_typestore
from stipp_planner.errors import DataError, InvalidInputError

#: ``rmw``'s "infinite" duration as rosbag2 records it in ``offered_qos_profiles``.
_INFINITE = QosTime(2147483647, 4294967295)


@dataclass(frozen=True)
class QosSpec:
    """The QoS a topic was offered with, as recorded in the bag (for ``ros2 bag play``).

    Attributes:
        reliability: ``"reliable"`` or ``"best_effort"``.
        durability: ``"volatile"`` or ``"transient_local"``.
        history: ``"keep_last"`` or ``"keep_all"``.
        depth: History depth [messages].
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def to_rosbags(self) -> Qos:
        """The ``rosbags`` representation.

        Raises:
            InvalidInputError: A policy name is unknown.
        """
        try:
            reliability = QosReliability[self.reliability.upper()]
            durability = QosDurability[self.durability.upper()]
            history = QosHistory[self.history.upper()]
        except KeyError as exc:
            raise InvalidInputError(
                f"unknown QoS policy value {exc.args[0].lower()!r} in {self}; expected "
                "reliability reliable|best_effort, durability volatile|transient_local, "
                "history keep_last|keep_all"
            ) from None
        return Qos(history, int(self.depth), reliability, durability, _INFINITE, _INFINITE,
                   QosLiveliness.AUTOMATIC, _INFINITE, avoid_ros_namespace_conventions=False)


def next_split_path(survey_dir: Path, bag_name: str) -> Path:
    """The directory of the next split of a survey folder: ``<survey_dir>/<bag_name>_<k>``.

    Args:
        survey_dir: The survey folder (created by the caller if needed).
        bag_name: Base name of the splits.

    Returns:
        ``survey_dir / f"{bag_name}_{k}"`` with ``k`` one more than the highest existing split.
    """
    pattern = re.compile(rf"^{re.escape(bag_name)}_(\d+)$")
    taken = [int(m.group(1)) for p in survey_dir.iterdir() if (m := pattern.match(p.name))] \
        if survey_dir.is_dir() else []
    return survey_dir / f"{bag_name}_{max(taken, default=-1) + 1}"


class BagWriter:
    """Write one rosbag2 bag (MCAP storage) from raw CDR bytes, losing at most one flush interval.

    Example::

        with BagWriter(path) as bag:
            bag.add_topic("/samples", "stipp_msgs/msg/Sample", QosSpec("reliable",
                          "transient_local", depth=20000))
            bag.write("/samples", stamp_ns, cdr_bytes)

    Args:
        path: Bag directory to create (must not exist).
        typestore: Types to describe the topics with; :func:`stipp_typestore` if None.
        chunk_bytes: Close the pending MCAP chunk once it holds this many bytes [bytes].
        flush_interval: Close and flush the pending chunk at least this often while messages
            arrive [s of the ``clock``]; the recorder also calls :meth:`flush` from a timer.
        fsync: Also ``fsync`` on every flush (survives power loss, not only a process crash).
        clock: Monotonic time source for ``flush_interval`` [s]; ``time.monotonic`` if None.

    Raises:
        DataError: The path exists already or cannot be created.
        InvalidInputError: ``chunk_bytes`` or ``flush_interval`` is not positive.
    """

    def __init__(self, path: str | os.PathLike[str], *, typestore: Typestore | None = None,
                 chunk_bytes: int = 64 * 1024, flush_interval: float = 1.0,
                 fsync: bool = True, clock: Callable[[], float] | None = None) -> None:
        if not chunk_bytes > 0:
            raise InvalidInputError(f"chunk_bytes must be > 0, got {chunk_bytes!r}")
        if not flush_interval > 0:
            raise InvalidInputError(f"flush_interval must be > 0 s, got {flush_interval!r}")
        self.path = Path(path)
        self.typestore = stipp_typestore() if typestore is None else typestore
        self.chunk_bytes = int(chunk_bytes)
        self.flush_interval = float(flush_interval)
        self.fsync = bool(fsync)
        self._clock = time.monotonic if clock is None else clock
        self._connections: dict[str, Connection] = {}
        self._writer: Writer | None = None
        self._last_flush = self._clock()
        self._unflushed = 0
        self.message_count = 0
        self.flush_count = 0
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
            self._storage().bio.flush()  # the magic and header: the file is MCAP from now on
        except WriterError as exc:
            self._writer = None
            raise DataError(f"cannot create the bag {self.path}: {exc}") from exc
        except OSError as exc:
            self._writer = None
            raise DataError(f"cannot create the bag {self.path}: {exc.strerror}") from exc

    @property
    def mcap_path(self) -> Path:
        """The ``.mcap`` file being written."""
        return self.path / f"{self.path.name}.mcap"

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every topic added so far."""
        return {name: c.msgtype for name, c in self._connections.items()}

    def _open_writer(self) -> Writer:
        if self._writer is None:
            raise DataError(f"the bag {self.path} is closed")
        return self._writer

    def _storage(self) -> Any:
        return self._open_writer().storage

    def add_topic(self, topic: str, msgtype: str, qos: QosSpec | None = None) -> None:
        """Declare a topic (once) before writing to it.

        Args:
            topic: Fully qualified topic name, e.g. ``"/samples"`` or ``"/robot1/samples"``.
            msgtype: ROS 2 type name, e.g. ``"stipp_msgs/msg/Sample"``.
            qos: The QoS it is offered with; reliable, volatile, depth 10 if None.

        Raises:
            InvalidInputError: The topic exists with another type, or the type is unknown.
        """
        writer = self._open_writer()
        if topic in self._connections:
            have = self._connections[topic].msgtype
            if have != msgtype:
                raise InvalidInputError(
                    f"topic {topic!r} is already recorded as {have}, cannot add it as {msgtype}")
            return
        if msgtype not in self.typestore.fielddefs:
            raise InvalidInputError(
                f"unknown message type {msgtype!r} for topic {topic!r}: the typestore holds "
                "ROS 2 Jazzy's standard types and stipp_msgs")
        self._connections[topic] = writer.add_connection(
            topic, msgtype, typestore=self.typestore,
            offered_qos_profiles=[(qos or QosSpec()).to_rosbags()])

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one message's CDR bytes, unchanged.

        Args:
            topic: A topic added with :meth:`add_topic`.
            timestamp_ns: Log (receive) time [ns since the epoch of the recording clock].
            data: The serialized message (CDR, as an rclpy ``raw=True`` subscription gives it).

        Raises:
            InvalidInputError: Unknown topic, or a negative timestamp.
        """
        writer = self._open_writer()
        connection = self._connections.get(topic)
        if connection is None:
            raise InvalidInputError(f"topic {topic!r} was not added to the bag {self.path}")
        if timestamp_ns < 0:
            raise InvalidInputError(f"timestamp must be >= 0 ns, got {timestamp_ns}")
        writer.write(connection, int(timestamp_ns), data)
        self.message_count += 1
        self._unflushed += 1
        storage: Any = writer.storage
        if (storage.chunk.bio.tell() >= self.chunk_bytes
                or self._clock() - self._last_flush >= self.flush_interval):
            self.flush()

    def flush(self) -> None:
        """Close the pending chunk (if it holds messages) and hand it to the OS (and disk)."""
        writer = self._open_writer()
        storage: Any = writer.storage
        self._last_flush = self._clock()
        if self._unflushed == 0:
            return
        storage.close_chunk()
        storage.bio.flush()
        if self.fsync:
            os.fsync(storage.bio.fileno())
        self._unflushed = 0
        self.flush_count += 1

    def close(self) -> None:
        """Write the MCAP summary and ``metadata.yaml``; idempotent."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.close()
        except (WriterError, OSError) as exc:
            raise DataError(f"cannot finish the bag {self.path}: {exc}") from exc

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._writer is None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
