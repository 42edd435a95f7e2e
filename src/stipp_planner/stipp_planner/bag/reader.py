r"""Read rosbag2 MCAP bags: ours, ``ros2 bag record -s mcap`` ones, and ones cut short by a crash.

ROS-free (no rclpy). A bag on a robot may end mid-record because the recorder was killed, may
lack ``metadata.yaml`` (rosbag2 and :class:`~stipp_planner.bag.writer.BagWriter` write it on
close), and a survey may span several splits or bag folders (a restarted recorder). This
reader walks the MCAP records itself (with the ``mcap`` package's record parsers), so it needs
no summary section: it keeps every complete chunk, reports exactly how many bytes at the end
of a file could not be read, and merges any number of files by log time.

Accepted inputs (one path or several, merged in the order given):

* a bag directory with ``metadata.yaml`` (its ``relative_file_paths``, plus any unlisted
  ``.mcap`` split, reported);
* a bag directory without ``metadata.yaml``: its ``.mcap`` files are read directly (reported);
* a survey folder whose sub-directories are bags (the splits written by the recorder node);
* a single ``.mcap`` file.

Errors are :class:`~stipp_planner.errors.DataError` with a message that names the file and
what is wrong: a missing path, a file that is not MCAP, a corrupted record or chunk, a file
cut before its first complete chunk, an unsupported storage (sqlite3) or compression mode.

Reference: MCAP format specification (mcap.dev/spec); rosbag2 ``metadata.yaml`` version 9.
The recorded survey is that of Booth & Carpin, Section V.
"""

from __future__ import annotations

import os
import re
import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import get_chunk_data_stream
from rosbags.typesys.store import Typestore

from stipp_planner.bag.typestore import (
    register_embedded_schema,
    schema_difference,
    stipp_typestore,
)
from stipp_planner.errors import DataError

MCAP_MAGIC = b"\x89MCAP0\r\n"
_KNOWN_OPCODES = frozenset(int(op) for op in Opcode)
_RECORD_HEADER = 9  # opcode (1 byte) + length (8 bytes)


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag.

    Attributes:
        name: Fully qualified topic name (``/samples``, ``/robot1/samples``).
        msgtype: ROS 2 type name (``stipp_msgs/msg/Sample``).
        count: Messages read on this topic (over every file) [messages].
        offered_qos: The ``offered_qos_profiles`` YAML the recorder stored (may be empty).
        encoding: Message encoding (``cdr`` for every ROS 2 bag).
    """

    name: str
    msgtype: str
    count: int
    offered_qos: str
    encoding: str


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes:
        topic: Fully qualified topic name.
        msgtype: ROS 2 type name.
        log_time_ns: Time the recorder received it [ns on the recorder's clock].
        data: The CDR bytes as published.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class FileReport:
    """What was read from one ``.mcap`` file.

    Attributes:
        path: The file.
        size_bytes: Its size [bytes].
        complete: True if it ends with a footer (the writer closed it).
        chunks: Complete chunks read [-].
        messages: Messages read [-].
        bytes_read: Bytes up to the end of the last complete record [bytes].
        bytes_lost: ``size_bytes - bytes_read`` (a partly written record at the end) [bytes].
        damaged: ``(start, end, reason)`` of each corrupted byte range skipped [bytes]; reading
            resumed at the next intact chunk after it.
        chunks_before_damage: Complete chunks read before the first damaged range [-].
    """

    path: Path
    size_bytes: int
    complete: bool = False
    chunks: int = 0
    messages: int = 0
    bytes_read: int = 0
    bytes_lost: int = 0
    damaged: list[tuple[int, int, str]] = field(default_factory=list)
    chunks_before_damage: int = 0


@dataclass
class _ParsedFile:
    report: FileReport
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (log_time, cid, data)
    unattributed: int = 0  # messages after damage whose channel was never defined


def _split_key(path: Path) -> tuple[str, int, str]:
    """Sort ``name_2`` before ``name_10`` (rosbag2 and the recorder number splits)."""
    stem = path.name[:-5] if path.name.endswith(".mcap") else path.name
    match = re.search(r"^(.*?)_(\d+)$", stem)
    if match:
        return match.group(1), int(match.group(2)), path.name
    return stem, -1, path.name


def _read_metadata(bag_dir: Path, notes: list[str]) -> dict[str, Any] | None:
    """Parse ``metadata.yaml``; None (with a note) if it is unreadable."""
    meta_path = bag_dir / "metadata.yaml"
    try:
        doc = yaml.safe_load(meta_path.read_text())
        info = doc["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("rosbag2_bagfile_information is not a mapping")
        return info
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        notes.append(f"{meta_path} is unreadable ({type(exc).__name__}: {exc}); "
                     "reading the bag's .mcap files directly")
        return None


def _bag_dir_files(bag_dir: Path, notes: list[str]) -> list[Path]:
    """The ``.mcap`` files of one bag directory (metadata first, then the directory)."""
    on_disk = sorted((p for p in bag_dir.iterdir() if p.suffix == ".mcap" and p.is_file()),
                     key=_split_key)
    if not (bag_dir / "metadata.yaml").is_file():
        if not on_disk:
            return []
        notes.append(f"{bag_dir} has no metadata.yaml (its recorder did not close it); "
                     f"reading its {len(on_disk)} .mcap file(s) directly")
        return on_disk
    info = _read_metadata(bag_dir, notes)
    if info is None:
        if not on_disk:
            raise DataError(f"{bag_dir}/metadata.yaml is unreadable and the directory holds "
                            "no .mcap file")
        return on_disk
    storage = str(info.get("storage_identifier", ""))
    if storage != "mcap":
        raise DataError(
            f"{bag_dir} uses the {storage or 'unknown'!r} storage; only mcap bags are read "
            "(record with `ros2 bag record -s mcap`, or convert with rosbags-convert)")
    if info.get("compression_mode") == "file":
        raise DataError(
            f"{bag_dir} is compressed per file ({info.get('compression_format')}); "
            "decompress it first (`ros2 bag decompress` or `zstd -d`)")
    listed = []
    for rel in info.get("relative_file_paths") or []:
        path = bag_dir / str(rel)
        if not path.is_file():
            raise DataError(f"{bag_dir}/metadata.yaml lists {rel}, which does not exist")
        listed.append(path)
    extra = [p for p in on_disk if p not in listed]
    if extra:
        notes.append(f"{bag_dir}: reading {', '.join(p.name for p in extra)} too, which "
                     "metadata.yaml does not list (a split its recorder did not close)")
    return sorted(listed + extra, key=_split_key)


def resolve_bag_files(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
                      notes: list[str] | None = None) -> list[Path]:
    """Every ``.mcap`` file of the given bags, splits and survey folders, in reading order.

    Args:
        paths: One path or several: bag directories, survey folders of split bags, or
            ``.mcap`` files.
        notes: Receives a line for every fallback taken (no ``metadata.yaml``, ...).

    Returns:
        The files, without duplicates.

    Raises:
        DataError: A path is missing or holds no MCAP bag.
    """
    notes = [] if notes is None else notes
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not paths:
        raise DataError("no bag path given")
    files: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if not path.exists():
            raise DataError(f"bag {path} does not exist")
        if path.is_file():
            if path.name == "metadata.yaml":
                found = _bag_dir_files(path.parent, notes)
            elif path.suffix == ".db3":
                raise DataError(f"{path} is a sqlite3 bag; only mcap bags are read (record "
                                "with `ros2 bag record -s mcap`, or convert with rosbags-convert)")
            else:
                found = [path]
        else:
            found = _bag_dir_files(path, notes)
            if not found:
                subdirs = sorted((d for d in path.iterdir() if d.is_dir()), key=_split_key)
                for sub in subdirs:
                    found.extend(_bag_dir_files(sub, notes))
                if found and len(subdirs) > 1:
                    notes.append(f"{path}: merging {len(found)} file(s) of "
                                 f"{len(subdirs)} bag folders")
            if not found:
                if any(path.glob("*.db3")):
                    raise DataError(f"{path} is a sqlite3 bag; only mcap bags are read")
                raise DataError(f"{path} holds no rosbag2 bag: no metadata.yaml, no .mcap "
                                "file, no bag sub-folder")
        for f in found:
            if f.resolve() not in (g.resolve() for g in files):
                files.append(f)
    return files


def _parse_file(path: Path, keep: frozenset[str] | None) -> _ParsedFile:
    """Walk one MCAP file's records; keep the data of topics in ``keep`` (all if None)."""
    size = path.stat().st_size
    parsed = _ParsedFile(FileReport(path=path, size_bytes=size))
    report = parsed.report
    try:
        fh: BinaryIO = path.open("rb")
    except OSError as exc:
        raise DataError(f"cannot open {path}: {exc.strerror}") from exc
    with fh:
        head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            if len(head) < len(MCAP_MAGIC) and MCAP_MAGIC.startswith(head):
                raise DataError(f"{path} is truncated ({size} bytes): it ends before the "
                                "MCAP header; nothing can be read")
            raise DataError(f"{path} is not an MCAP file (it does not start with the MCAP "
                            "magic bytes); is it corrupted, or a different format?")
        offset = len(MCAP_MAGIC)
        fh.seek(max(size - len(MCAP_MAGIC), 0))
        whole = size >= 2 * len(MCAP_MAGIC) and fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC
        fh.seek(offset)
        while True:
            header = fh.read(_RECORD_HEADER)
            if len(header) < _RECORD_HEADER:
                break  # clean end of data or a cut record header
            opcode, length = struct.unpack("<BQ", header)
            damage = None
            if opcode not in _KNOWN_OPCODES:
                damage = f"unknown MCAP record opcode 0x{opcode:02x} at byte {offset} of {size}"
            elif offset + _RECORD_HEADER + length > size:
                if not whole:
                    break  # the writer died while writing this record
                # The file ends with the MCAP magic (its writer closed it): not a truncation.
                damage = (f"the {_opcode_name(opcode)} at byte {offset} claims {length} bytes; "
                          f"the whole file has {size - offset - _RECORD_HEADER} after it")
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK):
                body = fh.read(length)
                try:
                    _parse_record(parsed, opcode, body, offset, keep)
                except DataError as exc:
                    if " is corrupted: " not in str(exc):
                        raise
                    damage = str(exc).split(" is corrupted: ", 1)[1]
            else:
                fh.seek(length, os.SEEK_CUR)
            if damage is not None:
                resume = _next_intact_chunk(fh, offset + 1, size)
                if not report.damaged:
                    report.chunks_before_damage = report.chunks
                report.damaged.append((offset, size if resume is None else resume, damage))
                if resume is None:
                    break
                offset = resume
                fh.seek(offset)
                continue
            offset += _RECORD_HEADER + length
            report.bytes_read = offset
            if opcode == Opcode.FOOTER:
                report.complete = True
                report.bytes_read = size  # the trailing magic
                break
    report.bytes_lost = size - report.bytes_read
    if report.damaged:
        report.bytes_lost = 0  # counted in the damaged ranges instead
    _attribute_messages(parsed, keep)
    return parsed


def _opcode_name(opcode: int) -> str:
    return "chunk" if opcode == Opcode.CHUNK else Opcode(opcode).name.lower() + " record"


def _next_intact_chunk(fh: BinaryIO, start: int, size: int) -> int | None:
    """Byte offset of the first intact chunk (it decodes, CRC included) at or after ``start``."""
    fh.seek(start)
    data = fh.read(size - start)
    pos = data.find(bytes([Opcode.CHUNK]))
    while pos >= 0:
        if pos + _RECORD_HEADER <= len(data):
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            end = pos + _RECORD_HEADER + length
            if end <= len(data):
                try:
                    chunk = Chunk.read(ReadDataStream(BytesIO(data[pos + _RECORD_HEADER:end])))
                    _chunk_records(chunk)
                except Exception:  # noqa: BLE001, S112 - any failure: not a chunk start
                    pass
                else:
                    return start + pos
        pos = data.find(bytes([Opcode.CHUNK]), pos + 1)
    return None


def _attribute_messages(parsed: _ParsedFile, keep: frozenset[str] | None) -> None:
    """Count the file's messages by channel; drop (and count) those of a lost definition."""
    path, kept = parsed.report.path, []
    for log_time, cid, data in parsed.messages:
        channel = parsed.channels.get(cid)
        if channel is None:
            if not parsed.report.damaged:
                raise DataError(f"{path} is corrupted: a message refers to channel {cid}, "
                                "which was never defined")
            parsed.unattributed += 1
            continue
        parsed.counts[cid] = parsed.counts.get(cid, 0) + 1
        parsed.report.messages += 1
        if keep is None or channel.topic in keep:
            kept.append((log_time, cid, data))
    parsed.messages = kept


def _chunk_records(chunk: Chunk) -> list[Schema | Channel | Message]:
    """The schema, channel and message records of a chunk, checking every record's framing.

    ``mcap``'s own ``breakup_chunk`` skips records whose length overruns the chunk; a
    recording must not silently yield garbage, so a framing error here is corruption.
    """
    stream, size = get_chunk_data_stream(chunk, validate_crc=True)  # zero CRC = "not set"
    data = stream.read(size) if size else b""
    records: list[Schema | Channel | Message] = []
    pos = 0
    while pos < size:
        if size - pos < _RECORD_HEADER:
            raise ValueError(f"{size - pos} stray bytes at the end of the chunk")
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode not in _KNOWN_OPCODES:
            raise ValueError(f"unknown record opcode 0x{opcode:02x} at offset {pos} in the chunk")
        if pos + _RECORD_HEADER + length > size:
            raise ValueError(f"the record at offset {pos} in the chunk claims {length} bytes, "
                             f"{size - pos - _RECORD_HEADER} remain")
        body = ReadDataStream(BytesIO(data[pos + _RECORD_HEADER: pos + _RECORD_HEADER + length]))
        if opcode == Opcode.SCHEMA:
            records.append(Schema.read(body))
        elif opcode == Opcode.CHANNEL:
            records.append(Channel.read(body))
        elif opcode == Opcode.MESSAGE:
            records.append(Message.read(body, length))
        pos += _RECORD_HEADER + length
    return records


def _parse_record(parsed: _ParsedFile, opcode: int, body: bytes, offset: int,
                  keep: frozenset[str] | None) -> None:
    path = parsed.report.path
    try:
        if opcode == Opcode.CHUNK:
            chunk = Chunk.read(ReadDataStream(BytesIO(body)))
            if chunk.compression not in ("", "zstd", "lz4"):
                raise DataError(f"{path}: chunk at byte {offset} uses the unsupported "
                                f"compression {chunk.compression!r}")
            records = _chunk_records(chunk)
            parsed.report.chunks += 1
        elif opcode == Opcode.SCHEMA:
            records = [Schema.read(ReadDataStream(BytesIO(body)))]
        elif opcode == Opcode.CHANNEL:
            records = [Channel.read(ReadDataStream(BytesIO(body)))]
        else:
            records = [Message.read(ReadDataStream(BytesIO(body)), len(body))]
    except DataError:
        raise
    except Exception as exc:  # the mcap parsers raise assorted errors on garbage
        kind = "chunk" if opcode == Opcode.CHUNK else Opcode(opcode).name.lower() + " record"
        raise DataError(f"{path} is corrupted: the {kind} at byte {offset} does not decode "
                        f"({type(exc).__name__}: {exc})") from exc
    for rec in records:
        if isinstance(rec, Schema):
            parsed.schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            parsed.channels[rec.id] = rec
        elif isinstance(rec, Message):  # attributed to its channel at the end of the file
            parsed.messages.append((rec.log_time, rec.channel_id, bytes(rec.data)))


class BagReader:
    """All messages of one survey's bags, splits and files, merged by log time.

    Example::

        bag = BagReader("bags/survey_2024")
        for note in bag.notes:
            print(note)
        for msg in bag.messages(["/samples"]):
            sample = bag.deserialize(msg)

    Args:
        paths: One path or several (see the module docstring).
        typestore: Types to decode with; :func:`stipp_typestore` if None. Types the store does
            not know are registered from the definitions the bag embeds.

    Attributes:
        files: The ``.mcap`` files read, in order.
        reports: One :class:`FileReport` per file.
        notes: One line per fallback taken or problem tolerated (for the user to see).
        topics: Topic name -> :class:`BagTopic`.
        schema_mismatches: Type name -> how the bag's embedded definition differs from the
            installed one; messages of such a type raise a "schema mismatch" ``DataError``.

    Raises:
        DataError: Missing path, no bag, a corrupted file, or no readable message at all.
    """

    def __init__(self, paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *,
                 typestore: Typestore | None = None) -> None:
        self.notes: list[str] = []
        self.files = resolve_bag_files(paths, self.notes)
        self.typestore = stipp_typestore() if typestore is None else typestore
        self.reports: list[FileReport] = []
        self.schema_mismatches: dict[str, str] = {}
        topics: dict[str, dict[str, Any]] = {}
        for path in self.files:
            parsed = _parse_file(path, keep=frozenset())
            rep = parsed.report
            self.reports.append(rep)
            if rep.damaged:
                first = rep.damaged[0]
                skipped = sum(b - a for a, b, _ in rep.damaged)
                self.notes.append(
                    f"{path} is corrupted: {first[2]}; skipped {len(rep.damaged)} damaged "
                    f"range(s), {skipped} bytes (first: bytes {first[0]}-{first[1]}); recovered "
                    f"{rep.chunks} intact chunk(s), {rep.chunks_before_damage} before and "
                    f"{rep.chunks - rep.chunks_before_damage} after the damage "
                    f"({rep.messages} messages"
                    + (f"; {parsed.unattributed} more lost their channel definition"
                       if parsed.unattributed else "") + ")")
            elif not rep.complete:
                what = (f"read {rep.chunks} complete chunk(s) ({rep.messages} messages)"
                        if rep.messages else "no complete chunk: nothing readable")
                self.notes.append(
                    f"{path} is truncated (its writer did not finish it): {what}; the last "
                    f"{rep.bytes_lost} of {rep.size_bytes} bytes are lost")
            for cid, channel in parsed.channels.items():
                schema = parsed.schemas.get(channel.schema_id)
                msgtype = schema.name if schema is not None else "(no schema)"
                entry = topics.setdefault(channel.topic, {
                    "msgtype": msgtype, "count": 0,
                    "qos": channel.metadata.get("offered_qos_profiles", ""),
                    "encoding": channel.message_encoding})
                if entry["msgtype"] != msgtype:
                    raise DataError(f"topic {channel.topic} is {entry['msgtype']} in one file "
                                    f"and {msgtype} in {path}: not one survey")
                entry["count"] += parsed.counts.get(cid, 0)
                if schema is not None:
                    text = schema.data.decode(errors="replace")
                    diff = schema_difference(self.typestore, msgtype, text, schema.encoding)
                    if diff is not None and msgtype not in self.schema_mismatches:
                        self.schema_mismatches[msgtype] = diff
                        self.notes.append(f"schema mismatch on {channel.topic}: {diff}")
                    register_embedded_schema(self.typestore, msgtype, text, schema.encoding)
        if not any(r.messages for r in self.reports):
            damaged = [r for r in self.reports if r.damaged]
            if damaged:
                raise DataError(f"{damaged[0].path} is corrupted: {damaged[0].damaged[0][2]}; "
                                "no intact chunk with messages was found after it")
            truncated = [r.path for r in self.reports if not r.complete]
            if truncated and len(truncated) == len(self.reports):
                raise DataError(f"{truncated[0]} is truncated before its first complete chunk "
                                f"({self.reports[0].size_bytes} bytes): nothing can be read")
            raise DataError(f"{', '.join(map(str, self.files))}: the bag holds no message")
        self.topics = {name: BagTopic(name, t["msgtype"], t["count"], t["qos"], t["encoding"])
                       for name, t in sorted(topics.items())}

    @property
    def bytes_lost(self) -> int:
        """Bytes at the ends of truncated files that could not be read [bytes]."""
        return sum(r.bytes_lost for r in self.reports)

    def topics_of_type(self, msgtype: str) -> list[str]:
        """Names of the topics carrying ``msgtype`` (with at least one message)."""
        return [t.name for t in self.topics.values() if t.msgtype == msgtype and t.count]

    def messages(self, topics: Iterable[str] | None = None) -> list[BagMessage]:
        """The messages of ``topics`` (every topic if None), in log-time order.

        Messages with equal log times keep their order in the files (files in the order
        of :attr:`files`).
        """
        keep = None if topics is None else frozenset(topics)
        out: list[BagMessage] = []
        for path in self.files:
            parsed = _parse_file(path, keep=keep)
            for log_time, cid, data in parsed.messages:
                channel = parsed.channels[cid]
                schema = parsed.schemas.get(channel.schema_id)
                out.append(BagMessage(channel.topic, schema.name if schema else "",
                                      log_time, data))
        out.sort(key=lambda m: m.log_time_ns)
        return out

    def deserialize(self, message: BagMessage) -> Any:
        """Decode a message's CDR bytes into a ``rosbags`` message object.

        Raises:
            DataError: The type is unknown or the bytes do not decode (corruption).
        """
        if message.msgtype not in self.typestore.fielddefs:
            raise DataError(f"cannot decode {message.topic}: type {message.msgtype!r} is "
                            "unknown and the bag embeds no usable definition")
        if message.msgtype in self.schema_mismatches:
            raise DataError(
                f"schema mismatch on {message.topic}: "
                f"{self.schema_mismatches[message.msgtype]}; the bag was recorded with another "
                f"version of {message.msgtype.split('/')[0]} (not corrupted): read it with "
                "that version installed")
        try:
            return self.typestore.deserialize_cdr(message.data, message.msgtype)
        except Exception as exc:  # rosbags raises assorted errors on malformed CDR
            raise DataError(
                f"a {message.msgtype} message on {message.topic} (log time "
                f"{message.log_time_ns} ns) does not decode ({type(exc).__name__}: {exc}); "
                "the bag is corrupted") from exc

    def iter_decoded(self, topics: Iterable[str]) -> Iterator[tuple[BagMessage, Any]]:
        """``(message, decoded)`` for the messages of ``topics``, in log-time order."""
        for msg in self.messages(topics):
            yield msg, self.deserialize(msg)
