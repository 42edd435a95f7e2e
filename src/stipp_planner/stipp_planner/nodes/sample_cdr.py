"""Fast decoding of serialized ``stipp_msgs/SampleArray`` messages (the mapper's batch topic).

rclpy turns every received ``Sample`` into a generated Python message (with its ``Header`` and
``Time``): 39-41 us per sample on this project's machine (``deserialize_message`` of a batch of
100, under load), so at 10,000 samples/s that alone is 0.4 of a core. The mapper therefore
subscribes to ``sample_batches`` raw (the CDR bytes as rmw delivers them) and reads the fields
here with ``struct`` into one light object per sample with the attribute names of
``stipp_msgs/Sample`` (``header.stamp.sec``, ``header.stamp.nanosec``, ``header.frame_id``,
``x``, ``y``, ``value``, ``noise_variance``, ``sensor_id``): 4.3 us per sample in the same
session. The same admission code then handles both topics.

Format: plain CDR (XCDR version 1, what rmw_fastrtps writes), as the OMG CDR / DDS-XTypes
specifications define it: a 4-byte encapsulation header (``00 01``: little-endian, ``00 00``:
big-endian), then the fields in declaration order, each primitive aligned to its size relative
to the end of that header; a string is a ``uint32`` length including the terminating NUL, then
the bytes; a sequence is a ``uint32`` count, then the elements. Any other encapsulation goes to
a fallback (the mapper: rclpy's own deserializer). Tested against ``rclpy.serialization`` on
strings of every length modulo 8 (``tests/nodes/test_sample_cdr.py``).
"""

from __future__ import annotations

import struct
from typing import Any

from stipp_planner.errors import InvalidInputError

__all__ = ["Sample", "decode_sample_array"]


class Sample:
    """The fields of one ``stipp_msgs/Sample`` (see the message for units), read-only use.

    One object per sample: ``header`` and ``header.stamp`` are the object itself, so
    ``s.header.stamp.sec`` and ``s.header.frame_id`` read as on the message.
    """

    __slots__ = ("sec", "nanosec", "frame_id", "x", "y", "value", "noise_variance",
                 "sensor_id")

    def __init__(self, sec: int, nanosec: int, frame_id: str, x: float, y: float, value: float,
                 noise_variance: float, sensor_id: str) -> None:
        self.sec, self.nanosec, self.frame_id = sec, nanosec, frame_id
        self.x, self.y, self.value, self.noise_variance = x, y, value, noise_variance
        self.sensor_id = sensor_id

    @property
    def header(self) -> Sample:
        """``std_msgs/Header``: ``stamp``, ``frame_id``."""
        return self

    @property
    def stamp(self) -> Sample:
        """``builtin_interfaces/Time``: ``sec`` [s], ``nanosec`` [ns]."""
        return self


def decode_sample_array(raw: bytes, fallback: Any = None) -> list[Any]:
    """The samples of a serialized ``stipp_msgs/SampleArray``, in order.

    Args:
        raw: The CDR bytes (an rclpy ``raw=True`` subscription's message).
        fallback: ``raw -> SampleArray`` for encapsulations other than plain CDR (e.g.
            ``lambda b: rclpy.serialization.deserialize_message(b, SampleArray)``); ``None``
            rejects them.

    Returns:
        One :class:`Sample` (or, through ``fallback``, ``stipp_msgs/Sample``) per sample.

    Raises:
        InvalidInputError: If the bytes are truncated or malformed, or the encapsulation is not
            plain CDR and there is no ``fallback``.
    """
    buf = memoryview(raw)
    if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
        if fallback is not None:
            return list(fallback(bytes(raw)).samples)
        head = bytes(buf[:4]).hex()
        raise InvalidInputError(f"SampleArray: expected plain CDR (encapsulation 0001 or 0000), "
                                f"received {head!r} ({len(buf)} bytes)")
    e = "<" if buf[1] == 1 else ">"
    u32 = struct.Struct(e + "I")
    i32_u32_u32 = struct.Struct(e + "iII").unpack_from
    four_f64_u32 = struct.Struct(e + "4dI").unpack_from  # 32 bytes of float64 keep u32 aligned
    base = 4  # alignment is relative to the end of the encapsulation header

    def string(o: int) -> tuple[str, int]:
        o += (-(o - base)) % 4
        (n,) = u32.unpack_from(buf, o)
        if n == 0 or o + 4 + n > len(buf):
            raise InvalidInputError(f"SampleArray: string of length {n} at byte {o} does not "
                                    f"fit in {len(buf)} bytes")
        return str(buf[o + 4:o + 3 + n], "utf-8"), o + 4 + n

    try:
        _, o = string(base + 8)  # the array's header: stamp (8 bytes), then frame_id
        o += (-(o - base)) % 4
        (count,) = u32.unpack_from(buf, o)
        o += 4
        if count > (len(buf) - o) // 48:  # each sample takes at least 48 bytes
            raise InvalidInputError(f"SampleArray: {count} samples cannot fit in {len(buf)} "
                                    "bytes")
        out = []
        append, size = out.append, len(buf)
        for _ in range(count):
            o += (-(o - base)) & 3
            sec, nanosec, n = i32_u32_u32(buf, o)
            if n == 0 or o + 12 + n > size:
                raise InvalidInputError(f"SampleArray: frame_id of length {n} at byte {o + 8} "
                                        f"does not fit in {size} bytes")
            frame_id = str(buf[o + 12:o + 11 + n], "utf-8")
            o += 12 + n
            o += (-(o - base)) & 7
            x, y, value, noise, n = four_f64_u32(buf, o)  # the string's length follows x..noise
            if n == 0 or o + 36 + n > size:
                raise InvalidInputError(f"SampleArray: sensor_id of length {n} at byte {o + 32} "
                                        f"does not fit in {size} bytes")
            append(Sample(sec, nanosec, frame_id, x, y, value, noise,
                          str(buf[o + 36:o + 35 + n], "utf-8")))
            o += 36 + n
    except (struct.error, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"SampleArray: malformed CDR ({len(buf)} bytes): {exc}") from exc
    return out
