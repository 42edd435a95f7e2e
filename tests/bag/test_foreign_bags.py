"""Bags as ``ros2 bag record -s mcap`` writes them on a robot: zstd chunks, CRCs, splits.

rosbag2's MCAP storage plugin writes through the C++ ``mcap`` library; the Python ``mcap``
writer produces the same format (profile ``ros2``, ``ros2msg`` schemas with their dependencies,
``cdr`` channels carrying ``offered_qos_profiles``, zstd-compressed chunks with CRCs, a
``rosbag2`` metadata record), so it stands in for a robot's bag here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from bagdata import TOPICS, survey_messages
from mcap.writer import CompressionType, Writer

from stipp_planner.bag import BagReader, load_survey, stipp_typestore

TS = stipp_typestore()
QOS_YAML = ("- history: keep_last\n  depth: 10\n  reliability: reliable\n"
            "  durability: volatile\n")
FOREIGN_TYPE = "acme_msgs/msg/Depth"
FOREIGN_DEF = "std_msgs/Header header\nfloat64 depth  # [m]\nstring[] tags\n"


def _foreign_store():
    from rosbags.typesys import get_types_from_msg

    ts = stipp_typestore()
    ts.register(get_types_from_msg(FOREIGN_DEF, FOREIGN_TYPE))
    return ts


def _write_rosbag2_mcap(path: Path, messages: list[tuple[str, int, bytes]],
                        extra_foreign: int = 0, finish: bool = True) -> None:
    fts = _foreign_store()
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=8192, compression=CompressionType.ZSTD, enable_crcs=True)
        w.start(profile="ros2", library="rosbag2 (test stand-in)")
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}

        def channel(topic: str, msgtype: str, store) -> int:
            if msgtype not in schema_ids:
                text, _ = store.generate_msgdef(msgtype, ros_version=2)
                schema_ids[msgtype] = w.register_schema(msgtype, "ros2msg", text.encode())
            if topic not in channel_ids:
                channel_ids[topic] = w.register_channel(
                    topic, "cdr", schema_ids[msgtype], {"offered_qos_profiles": QOS_YAML})
            return channel_ids[topic]

        for i, (topic, stamp, data) in enumerate(messages):
            cid = channel(topic, TOPICS[topic][0], TS)
            w.add_message(cid, log_time=stamp, data=data, publish_time=stamp, sequence=i)
        for k in range(extra_foreign):
            cid = channel("/depth", FOREIGN_TYPE, fts)
            msg = fts.types[FOREIGN_TYPE](
                header=fts.types["std_msgs/msg/Header"](
                    stamp=fts.types["builtin_interfaces/msg/Time"](sec=k, nanosec=0),
                    frame_id="base"), depth=0.5 * k, tags=["a", "b"])
            w.add_message(cid, log_time=k, data=bytes(fts.serialize_cdr(msg, FOREIGN_TYPE)),
                          publish_time=k)
        if finish:
            w.add_metadata("rosbag2", {"serialized_metadata": "..."})
            w.finish()
        else:  # the recorder was killed: whatever chunks reached the file, no summary
            fh.flush()


def _metadata(files: list[str], count: int) -> str:
    return yaml.safe_dump({"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": files,
        "duration": {"nanoseconds": 1}, "starting_time": {"nanoseconds_since_epoch": 0},
        "message_count": count, "topics_with_message_count": [], "compression_format": "",
        "compression_mode": "", "files": [], "custom_data": {}, "ros_distro": "jazzy"}})


def test_robot_bag_with_zstd_chunks_and_a_foreign_type(tmp_path: Path) -> None:
    sv = survey_messages(TS)
    bag = tmp_path / "rosbag2_2025_01_01-12_00_00"
    bag.mkdir()
    _write_rosbag2_mcap(bag / f"{bag.name}_0.mcap", sv.messages, extra_foreign=5)
    (bag / "metadata.yaml").write_text(_metadata([f"{bag.name}_0.mcap"], len(sv.messages) + 5))
    reader = BagReader(bag)
    assert reader.notes == [] and reader.reports[0].complete
    assert reader.reports[0].chunks > 5
    assert set(reader.topics) == set(TOPICS) | {"/depth"}
    # the foreign type decodes from the definition the bag embeds
    depth = [reader.deserialize(m) for m in reader.messages(["/depth"])]
    assert [d.depth for d in depth] == [0.0, 0.5, 1.0, 1.5, 2.0] and depth[0].tags == ["a", "b"]
    rec = load_survey(reader)
    np.testing.assert_allclose(rec.samples, sv.samples)
    np.testing.assert_allclose(rec.truth, sv.truth.astype(np.float32), equal_nan=True)


def test_robot_bag_split_and_killed(tmp_path: Path) -> None:
    """Split 0 closed and listed; split 1 being written when the recorder was killed."""
    sv = survey_messages(TS)
    bag = tmp_path / "rec"
    bag.mkdir()
    half = len(sv.messages) // 2
    _write_rosbag2_mcap(bag / "rec_0.mcap", sv.messages[:half])
    _write_rosbag2_mcap(bag / "rec_1.mcap", sv.messages[half:], finish=False)
    (bag / "metadata.yaml").write_text(_metadata(["rec_0.mcap"], half))
    reader = BagReader(bag)
    assert [f.name for f in reader.files] == ["rec_0.mcap", "rec_1.mcap"]
    assert any("rec_1.mcap too, which metadata.yaml does not list" in n for n in reader.notes)
    assert reader.reports[1].complete is False and reader.reports[1].bytes_lost == 0
    n_read = len(reader.messages())
    # the killed split lost at most what the mcap writer had not yet put in a chunk (8 kB)
    assert half < n_read <= len(sv.messages)
    got = {(m.topic, m.log_time_ns, m.data) for m in reader.messages()}
    assert got <= set(sv.messages)


def test_crc_mismatch_is_corruption(tmp_path: Path) -> None:
    sv = survey_messages(TS)
    f = tmp_path / "x.mcap"
    _write_rosbag2_mcap(f, sv.messages)
    from mcap.reader import make_reader

    with f.open("rb") as fh:
        c = sorted(make_reader(fh).get_summary().chunk_indexes,
                   key=lambda c: c.chunk_start_offset)[2]
    data = bytearray(f.read_bytes())
    data[c.chunk_start_offset + 9 + 8 + 8 + 8] ^= 0xFF  # the stored CRC of chunk 2
    f.write_bytes(bytes(data))
    reader = BagReader(f)  # issue 25: recovered around the damaged chunk, and said so
    note = next(n for n in reader.notes if "is corrupted" in n)
    assert f"is corrupted: the chunk at byte {c.chunk_start_offset} does not decode " \
        "(CRCValidationError: crc validation" in note
    assert "2 before and" in note
