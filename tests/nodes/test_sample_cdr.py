"""The fast SampleArray decoder (``stipp_planner.nodes.sample_cdr``) against rclpy's own.

Oracle: ``rclpy.serialization.serialize_message`` writes the bytes (every string length modulo
8, so every padding case, non-ASCII text, extreme values); the decoder must read back exactly
the fields rclpy's ``deserialize_message`` reads. Truncated or foreign bytes give a clear error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from stipp_msgs.msg import Sample, SampleArray
from stipp_planner.errors import InvalidInputError
from stipp_planner.nodes.sample_cdr import decode_sample_array


def fields(s: object) -> tuple:
    h = s.header
    return (h.stamp.sec, h.stamp.nanosec, h.frame_id, s.x, s.y, s.value, s.noise_variance,
            s.sensor_id)


def random_array(rng: np.random.Generator, n: int) -> SampleArray:
    arr = SampleArray()
    arr.header.frame_id = "map" * int(rng.integers(0, 4))
    arr.header.stamp.sec, arr.header.stamp.nanosec = 12, 34
    for i in range(n):
        m = Sample(x=float(rng.normal() * 1e3), y=float(rng.uniform(-1, 1)),
                   value=float(rng.normal()), noise_variance=float(rng.uniform(1e-6, 1.0)),
                   sensor_id="s" * (i % 11) + ("é" if i % 5 == 0 else ""))
        m.header.frame_id = "m" * ((i * 3) % 9)
        m.header.stamp.sec = int(rng.integers(-2**31, 2**31))
        m.header.stamp.nanosec = int(rng.integers(0, 10**9))
        arr.samples.append(m)
    return arr


@pytest.mark.parametrize("n", [0, 1, 2, 17, 100])
def test_decoder_reads_what_rclpy_reads(n: int) -> None:
    rng = np.random.default_rng(n)
    raw = serialize_message(random_array(rng, n))
    expected = [fields(s) for s in deserialize_message(raw, SampleArray).samples]
    assert [fields(s) for s in decode_sample_array(raw)] == expected
    assert len(expected) == n


def test_special_floats_pass_through_for_the_gate() -> None:
    arr = SampleArray()
    for v in (math.nan, math.inf, -0.0, 5e-324):
        arr.samples.append(Sample(x=v, y=1.0, value=v, noise_variance=v, sensor_id="a"))
    got = decode_sample_array(serialize_message(arr))
    assert [s.x for s in got][1:] == [math.inf, -0.0, 5e-324] and math.isnan(got[0].x)


def test_truncated_bytes_are_a_clear_error() -> None:
    raw = serialize_message(random_array(np.random.default_rng(1), 3))
    for cut in (2, 10, 30, len(raw) - 1):
        with pytest.raises(InvalidInputError, match="SampleArray: "):
            decode_sample_array(raw[:cut])


def test_a_huge_count_is_rejected_before_any_work() -> None:
    raw = bytearray(serialize_message(SampleArray()))
    raw[-4:] = (2**31).to_bytes(4, "little")
    with pytest.raises(InvalidInputError, match="2147483648 samples cannot fit in 24 bytes"):
        decode_sample_array(bytes(raw))


def test_foreign_encapsulation_uses_the_fallback_or_fails() -> None:
    raw = bytearray(serialize_message(random_array(np.random.default_rng(2), 2)))
    raw[1] = 0x07  # not plain CDR
    with pytest.raises(InvalidInputError, match="expected plain CDR .* received '00070000'"):
        decode_sample_array(bytes(raw))
    seen: list[bytes] = []

    def fallback(b: bytes) -> SampleArray:
        seen.append(b)
        return random_array(np.random.default_rng(2), 2)
    assert len(decode_sample_array(bytes(raw), fallback)) == 2 and seen == [bytes(raw)]
