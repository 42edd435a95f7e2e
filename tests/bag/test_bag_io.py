"""Bag writer and reader: round trips through three readers, crash tolerance, merging, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from bagdata import TOPICS, survey_messages, write_survey_bag
from mcap.reader import make_reader
from mcap.records import ChunkIndex
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader

from stipp_planner.bag import BagReader, BagWriter, QosSpec, load_survey, stipp_typestore
from stipp_planner.bag.typestore import find_stipp_msg_dir
from stipp_planner.errors import DataError, InvalidInputError

TS = stipp_typestore()


@pytest.fixture(scope="module")
def survey():
    return survey_messages(TS)


@pytest.fixture
def bag(tmp_path: Path, survey) -> Path:
    return write_survey_bag(tmp_path / "survey_0", survey, TS)


def test_every_topic_reads_back_with_our_reader(bag: Path, survey) -> None:
    reader = BagReader(bag)
    assert reader.notes == []
    assert set(reader.topics) == set(TOPICS)
    for topic, (msgtype, _) in TOPICS.items():
        assert reader.topics[topic].msgtype == msgtype
        assert reader.topics[topic].count == survey.count(topic) > 0
    got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert sorted(got) == sorted(survey.messages)  # byte-identical CDR
    assert reader.reports[0].complete and reader.bytes_lost == 0


def test_every_topic_reads_back_with_rosbags(bag: Path, survey) -> None:
    with RosbagsReader(bag) as rd:
        assert {c.topic for c in rd.connections} == set(TOPICS)
        got = [(c.topic, t, bytes(d)) for c, t, d in rd.messages()]
        sample = next(TS.deserialize_cdr(d, c.msgtype) for c, _, d in rd.messages()
                      if c.topic == "/samples")
    assert sorted(got) == sorted(survey.messages)
    assert sample.x == pytest.approx(survey.samples[0, 0])


def test_every_topic_decodes_with_mcap_ros2_from_embedded_schemas(bag: Path, survey) -> None:
    with (bag / "survey_0.mcap").open("rb") as fh:
        rd = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = list(rd.iter_decoded_messages())
    assert {ch.topic for _, ch, _, _ in decoded} == set(TOPICS)
    assert len(decoded) == len(survey.messages)
    samples = [d for _, ch, _, d in decoded if ch.topic == "/samples"]
    np.testing.assert_allclose([s.value for s in samples], survey.samples[:, 3])
    assert [s.header.stamp.sec for s in samples] == [int(t) for t in survey.samples[:, 2]]
    grids = [d for _, ch, _, d in decoded if ch.topic == "/ground_truth"]
    np.testing.assert_allclose(np.asarray(grids[-1].mean, float).reshape(25, 25),
                               survey.truth[-1].astype(np.float32), equal_nan=True)


def test_metadata_has_qos_and_the_real_type_hashes(bag: Path) -> None:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    assert meta["relative_file_paths"] == ["survey_0.mcap"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == set(TOPICS)
    qos = topics["/samples"]["topic_metadata"]["offered_qos_profiles"][0]
    assert (qos["reliability"], qos["durability"], qos["depth"]) == (
        "reliable", "transient_local", 20000)
    # The hash rosidl generated for the installed/built stipp_msgs (ros2 bag play checks it).
    msg_dir = find_stipp_msg_dir()
    for name in ("Sample", "FieldGrid", "GPHyperparameters", "SurveyConfig", "PlannerStatus"):
        js = msg_dir / f"{name}.json"
        if not js.is_file():
            pytest.skip("no rosidl .json next to the .msg files (source tree only)")
        want = json.loads(js.read_text())["type_hashes"][0]["hash_string"]
        topic = next(t for t in topics.values()
                     if t["topic_metadata"]["type"] == f"stipp_msgs/msg/{name}")
        assert topic["topic_metadata"]["type_description_hash"] == want


def test_open_file_holds_every_message_up_to_the_last_flush(tmp_path: Path, survey) -> None:
    """A copy of the file taken mid-write (what a kill -9 leaves) has every flushed chunk."""
    now = [0.0]
    path = tmp_path / "b"
    bag = BagWriter(path, typestore=TS, clock=lambda: now[0], flush_interval=1.0,
                    chunk_bytes=10**9)
    msgs = [m for m in survey.messages if m[0] == "/samples"]
    bag.add_topic("/samples", "stipp_msgs/msg/Sample", QosSpec(depth=20000))
    flushed_upto = 0
    for i, (topic, stamp, data) in enumerate(msgs):
        now[0] = 0.3 * i  # a message every 0.3 s of wall time
        before = bag.flush_count
        bag.write(topic, stamp, data)
        if bag.flush_count > before:
            flushed_upto = i + 1
        crash = tmp_path / f"crash_{i}.mcap"
        shutil.copy(bag.mcap_path, crash)
        if flushed_upto == 0:
            with pytest.raises(DataError, match="truncated before its first complete chunk"):
                BagReader(crash)
        else:
            reader = BagReader(crash)
            assert len(reader.messages()) == flushed_upto
            assert reader.reports[0].complete is False
        # only the messages of the last flush interval (< 1 s) are missing
        assert 0.3 * i - 0.3 * flushed_upto < 1.0
        crash.unlink()
    assert bag.flush_count == 5  # at 1.2, 2.4, 3.6, 4.8 and 6.0 s
    bag.close()
    assert len(BagReader(path).messages()) == len(msgs)


def test_chunk_bytes_closes_chunks(tmp_path: Path, survey) -> None:
    path = write_survey_bag(tmp_path / "b", survey, TS, chunk_bytes=4096, flush_interval=1e9)
    with (path / "b.mcap").open("rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    sizes = [c.uncompressed_size for c in chunks]
    assert len(chunks) > 10
    # a chunk closes on the first message that takes it past 4096 bytes
    biggest = max(len(m[2]) for m in survey.messages) + 9 + 22  # record header and fields
    assert max(sizes) < 4096 + biggest


def test_truncated_file_yields_every_complete_chunk(tmp_path: Path, survey) -> None:
    path = write_survey_bag(tmp_path / "b", survey, TS, chunk_bytes=4096, flush_interval=1e9)
    full = (path / "b.mcap").read_bytes()
    with (path / "b.mcap").open("rb") as fh:
        rd = make_reader(fh)
        chunks = sorted(rd.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        # messages per chunk, from the index (the oracle)
        per_chunk = [sum(len(v) for v in _message_index(fh, c).values()) for c in chunks]
    for k in (1, 3, len(chunks) // 2, len(chunks) - 1):
        c = chunks[k]
        for cut in (c.chunk_start_offset + 5, c.chunk_start_offset + c.chunk_length - 1):
            cut_file = tmp_path / f"cut_{k}_{cut}.mcap"
            cut_file.write_bytes(full[:cut])
            reader = BagReader(cut_file)
            assert len(reader.messages()) == sum(per_chunk[:k])
            rep = reader.reports[0]
            assert rep.chunks == k and not rep.complete
            # everything before the cut chunk's record was read, the rest is reported lost
            assert rep.bytes_read == c.chunk_start_offset
            assert rep.bytes_lost == cut - c.chunk_start_offset
            assert any("is truncated" in n and f"the last {rep.bytes_lost} of {cut} bytes"
                       in n for n in reader.notes)


def _message_index(fh, chunk: ChunkIndex) -> dict[int, list]:
    from mcap.data_stream import ReadDataStream
    from mcap.records import MessageIndex

    out: dict[int, list] = {}
    for cid, offset in chunk.message_index_offsets.items():
        fh.seek(offset + 9)
        out[cid] = MessageIndex.read(ReadDataStream(fh)).records
    return out


def test_bag_without_metadata_is_read_from_its_mcap_files(bag: Path, survey) -> None:
    (bag / "metadata.yaml").unlink()
    reader = BagReader(bag)
    assert len(reader.messages()) == len(survey.messages)
    assert reader.notes == [f"{bag} has no metadata.yaml (its recorder did not close it); "
                            "reading its 1 .mcap file(s) directly"]


def test_unreadable_metadata_falls_back(bag: Path, survey) -> None:
    (bag / "metadata.yaml").write_text("{{{ not yaml")
    reader = BagReader(bag)
    assert len(reader.messages()) == len(survey.messages)
    assert "metadata.yaml is unreadable" in reader.notes[0]


def test_splits_of_a_survey_folder_merge(tmp_path: Path, survey) -> None:
    half = len(survey.messages) // 2
    first, second = survey_messages(TS), survey_messages(TS)
    first.messages = survey.messages[:half]
    # the restarted recorder receives the transient-local samples again
    second.messages = [m for m in survey.messages[:half] if m[0] == "/samples"] \
        + survey.messages[half:]
    folder = tmp_path / "survey"
    write_survey_bag(folder / "survey_0", first, TS)
    write_survey_bag(folder / "survey_1", second, TS)
    (folder / "survey_1" / "metadata.yaml").unlink()  # killed, never closed
    reader = BagReader(folder)
    assert [f.parent.name for f in reader.files] == ["survey_0", "survey_1"]
    assert any("merging 2 file(s) of 2 bag folders" in n for n in reader.notes)
    rec = load_survey(reader)
    np.testing.assert_allclose(rec.samples, survey.samples)
    assert any("duplicate sample" in n for n in rec.notes)
    # the same result from the two bag paths given explicitly
    rec2 = load_survey(BagReader([folder / "survey_0", folder / "survey_1"]))
    np.testing.assert_array_equal(rec2.samples, rec.samples)


def test_load_survey_arrays(bag: Path, survey) -> None:
    rec = load_survey(BagReader(bag))
    assert rec.namespace == "/"
    np.testing.assert_allclose(rec.samples, survey.samples)
    np.testing.assert_allclose(rec.noise_variance, survey.noise)
    np.testing.assert_allclose(rec.truth, survey.truth.astype(np.float32), equal_nan=True)
    np.testing.assert_allclose(rec.truth_times, survey.grid.ts)
    assert rec.bounds == (0.0, 500.0, 0.0, 500.0) and rec.grid_shape == (25, 25)
    assert rec.hyperparameters == survey.hyper  # temporal_nu 0 (ignored for rbf) -> default
    assert rec.config["scenario"] == "synthetic" and rec.config["seed"] == 7
    assert rec.config["planner"] == "IIG-ST"
    assert set(rec.config["parameters"]) == {"field_sim", "mapper"}  # merged by node
    assert rec.config_hyperparameters()["spatial_lengthscale"] == 100.0
    assert rec.config_value("prior_mean") == 0.0
    np.testing.assert_allclose(rec.poses[:, :2], survey.samples[:, :2])
    assert rec.waypoints.shape == (4, 3)


def test_wall_clock_stamps_are_shifted_to_survey_time(tmp_path: Path, survey) -> None:
    sv = survey_messages(TS, mission_start=1.7e9)
    rec = load_survey(BagReader(write_survey_bag(tmp_path / "b", sv, TS)))
    np.testing.assert_allclose(rec.samples, survey.samples, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rec.poses[:, 2], survey.samples[:, 2], rtol=0, atol=1e-6)
    assert "survey time = ROS time - 1.7e+09 s (the ground truth's stamps)" in rec.notes


def test_namespaced_survey_is_found(tmp_path: Path) -> None:
    sv = survey_messages(TS, namespace="robot1")
    reader = BagReader(write_survey_bag(tmp_path / "b", sv, TS))
    rec = load_survey(reader)
    assert rec.namespace == "/robot1/" and rec.topics["samples"] == "/robot1/samples"
    assert load_survey(reader, namespace="robot1").samples.shape == (21, 4)


def test_two_namespaces_need_a_choice(tmp_path: Path) -> None:
    a, b = survey_messages(TS, namespace="r1"), survey_messages(TS, namespace="r2")
    a.messages += [m for m in b.messages if m[0] != "/clock"]
    reader = BagReader(write_survey_bag(tmp_path / "b", a, TS))
    with pytest.raises(DataError, match="the bag holds 2 surveys, in namespaces /r1/, /r2/; "
                                        "choose one with --namespace"):
        load_survey(reader)
    assert load_survey(reader, namespace="/r2/").namespace == "/r2/"


# ---- errors ------------------------------------------------------------------------------

def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(DataError, match=f"bag {tmp_path / 'nope'} does not exist"):
        BagReader(tmp_path / "nope")


def test_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="holds no rosbag2 bag: no metadata.yaml, no .mcap file"):
        BagReader(tmp_path)


def test_not_an_mcap_file(tmp_path: Path) -> None:
    f = tmp_path / "x.mcap"
    f.write_bytes(b"SQLite format 3\x00" + bytes(100))
    with pytest.raises(DataError, match="is not an MCAP file"):
        BagReader(f)


def test_sqlite_bag(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "b_0.db3").write_bytes(b"SQLite format 3\x00")
    with pytest.raises(DataError, match="is a sqlite3 bag; only mcap bags are read"):
        BagReader(tmp_path / "b")


def test_metadata_of_another_storage(bag: Path) -> None:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["storage_identifier"] = "sqlite3"
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(DataError, match="uses the 'sqlite3' storage; only mcap bags are read"):
        BagReader(bag)


def test_metadata_lists_a_missing_file(bag: Path) -> None:
    (bag / "survey_0.mcap").rename(bag / "elsewhere.bin")
    with pytest.raises(DataError, match="metadata.yaml lists survey_0.mcap, which does not exist"):
        BagReader(bag)


def test_truncated_before_the_first_chunk(bag: Path) -> None:
    f = bag / "survey_0.mcap"
    f.write_bytes(f.read_bytes()[:200])
    with pytest.raises(DataError, match="is truncated before its first complete chunk"):
        BagReader(bag)
    f.write_bytes(b"\x89MCA")
    with pytest.raises(DataError, match="ends before the MCAP header"):
        BagReader(bag)


def test_corrupted_record_opcode(bag: Path) -> None:
    f = bag / "survey_0.mcap"
    with f.open("rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    data = bytearray(f.read_bytes())
    data[chunks[1].chunk_start_offset] = 0x7F  # the opcode of the second chunk
    f.write_bytes(bytes(data))
    reader = BagReader(bag)  # issue 25: the intact chunks before and after are recovered
    assert reader.reports[0].chunks == len(chunks) - 1
    assert reader.reports[0].chunks_before_damage == 1
    assert any(f"is corrupted: unknown MCAP record opcode 0x7f at byte "
               f"{chunks[1].chunk_start_offset}" in n and "1 before and "
               f"{len(chunks) - 2} after the damage" in n for n in reader.notes), reader.notes


def test_corrupted_chunk_contents(bag: Path) -> None:
    f = bag / "survey_0.mcap"
    with f.open("rb") as fh:
        first = min(make_reader(fh).get_summary().chunk_indexes,
                    key=lambda c: c.chunk_start_offset)
    data = bytearray(f.read_bytes())
    body = first.chunk_start_offset + 9 + 8 * 3 + 4 + 4 + 8  # the chunk's first record
    data[body: body + 9] = b"\x05" + (2**40).to_bytes(8, "little")  # a message of 1 TB
    f.write_bytes(bytes(data))
    reader = BagReader(bag)
    note = next(n for n in reader.notes if "is corrupted" in n)
    assert (f"is corrupted: the chunk at byte {first.chunk_start_offset} does not decode "
            "(ValueError: the record at offset 0 in the chunk claims 1099511627776 bytes") in note
    assert "0 before and" in note and reader.reports[0].chunks >= 1


def test_foreign_topics_only(tmp_path: Path) -> None:
    ts = stipp_typestore()
    with BagWriter(tmp_path / "b", typestore=ts) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", 1, bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](
            data="hi"), "std_msgs/msg/String")))
    reader = BagReader(tmp_path / "b")
    with pytest.raises(DataError, match=r"holds no stipp survey topics \(no "
                                        r"stipp_msgs/msg/Sample on a 'samples' topic\); it "
                                        r"has: /chatter \[std_msgs/msg/String\]"):
        load_survey(reader)


def test_writer_errors(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="exists already"):
        BagWriter(tmp_path, typestore=TS)
    with pytest.raises(InvalidInputError, match="flush_interval must be > 0 s"):
        BagWriter(tmp_path / "a", typestore=TS, flush_interval=0)
    with BagWriter(tmp_path / "b", typestore=TS) as w:
        with pytest.raises(InvalidInputError, match="unknown message type 'foo/msg/Bar'"):
            w.add_topic("/x", "foo/msg/Bar")
        with pytest.raises(InvalidInputError, match="topic '/x' was not added"):
            w.write("/x", 0, b"")
        w.add_topic("/x", "std_msgs/msg/String")
        with pytest.raises(InvalidInputError, match="already recorded as std_msgs/msg/String"):
            w.add_topic("/x", "std_msgs/msg/Int32")
        with pytest.raises(InvalidInputError, match="unknown QoS policy value 'sometimes'"):
            w.add_topic("/y", "std_msgs/msg/String", QosSpec(reliability="sometimes"))
    with pytest.raises(DataError, match="is closed"):
        w.write("/x", 0, b"")


def test_survey_config_messages_merge_by_node() -> None:
    from types import SimpleNamespace

    from stipp_planner.bag.survey import _merged_config

    def msg(scenario: str, planner: str, seed: int, doc: str) -> SimpleNamespace:
        return SimpleNamespace(scenario=scenario, planner=planner, seed=seed,
                               parameters_yaml=doc)

    notes: list[str] = []
    merged = _merged_config([
        msg("", "IIG", 4, "planner: {ros__parameters: {max_iterations: 10}}\n"),
        msg("ocean", "", 9, "field_sim: {ros__parameters: {t_max: 182.0}}\n"),
        msg("", "", 0, "mapper: [unclosed\n"),
        msg("", "IIG", 4, "planner: {ros__parameters: {max_iterations: 20}}\n"),
    ], notes)
    assert merged is not None
    assert (merged["scenario"], merged["planner"], merged["seed"]) == ("ocean", "IIG", 9)
    assert merged["parameters"] == {"planner": {"ros__parameters": {"max_iterations": 20}},
                                    "field_sim": {"ros__parameters": {"t_max": 182.0}}}
    assert len(notes) == 1 and "does not parse" in notes[0]
    # Without field_sim's message the others name what they can.
    alone = _merged_config([msg("", "circle", 0, "")], [])
    assert alone == {"scenario": "", "planner": "circle", "seed": 0, "parameters": None}
    assert _merged_config([], []) is None


def test_a_fleets_bag_is_merged_into_one_survey(tmp_path: Path, survey) -> None:
    """Vehicles' streams in /robot_0/, /robot_1/ (recorder ``fleet``), shared ones at the root."""
    from bagdata import _header, _pose

    shared = ("/ground_truth", "/posterior", "/gp/hyperparameters", "/survey/config", "/clock")
    root = survey_messages(TS)
    sv = survey_messages(TS)
    sv.messages = [m for m in root.messages if m[0] in shared]
    sv.messages += [("/robot_0" + t, s, d) for t, s, d in root.messages if t not in shared]
    # Vehicle 1: four samples of its own on the other side of the domain, and a pose each.
    own = np.array([[100.0 + 10 * k, 400.0, 5.0 * k, 0.1 * k] for k in range(4)])
    for x, y, t, v in own:
        msg = TS.types["stipp_msgs/msg/Sample"](header=_header(TS, t), x=x, y=y, value=v,
                                                noise_variance=0.01, sensor_id="field_sim/r1")
        sv.messages.append(("/robot_1/samples", int(t * 1e9) + 2,
                            bytes(TS.serialize_cdr(msg, TOPICS["/samples"][0]))))
        sv.messages.append(("/robot_1/vehicle/pose", int(t * 1e9) + 3, bytes(TS.serialize_cdr(
            _pose(TS, x, y, t), TOPICS["/vehicle/pose"][0]))))
    rec = load_survey(BagReader(write_survey_bag(tmp_path / "b", sv, TS)))
    assert rec.namespace == "/"
    assert "a fleet of 2 vehicles (/robot_0/, /robot_1/): their samples merged into one map" \
        in rec.notes
    want = np.vstack([survey.samples, own])
    want = want[np.argsort(want[:, 2], kind="stable")]
    assert rec.samples.shape == (25, 4)
    np.testing.assert_allclose(np.sort(rec.samples, axis=0), np.sort(want, axis=0), atol=1e-9)
    assert rec.truth is not None and rec.hyperparameters is not None
    assert rec.config is not None and rec.config["scenario"] == "synthetic"
    # One track per vehicle, each closed by a NaN row (the report draws them apart).
    assert rec.poses.shape == (21 + 1 + 4 + 1, 3)
    assert np.all(np.isnan(rec.poses[[21, 26]])) and np.all(np.isfinite(rec.poses[:21]))
    np.testing.assert_allclose(rec.poses[22:26], own[:, :3], atol=1e-9)


def _chunks(f: Path) -> list:
    with f.open("rb") as fh:
        return sorted(make_reader(fh).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def test_a_corrupt_chunk_length_is_corruption_not_truncation(bag: Path, survey) -> None:
    """Issue 25: a chunk whose length field is 2**62 was reported as "truncated"."""
    f = bag / "survey_0.mcap"
    chunks = _chunks(f)
    data = bytearray(f.read_bytes())
    start = chunks[1].chunk_start_offset
    data[start + 1: start + 9] = (2**62).to_bytes(8, "little")
    f.write_bytes(bytes(data))
    reader = BagReader(bag)
    assert not any("truncated" in n for n in reader.notes), reader.notes
    note = next(n for n in reader.notes if "is corrupted" in n)
    assert f"the chunk at byte {start} claims {2**62} bytes; the whole file has" in note
    assert f"1 before and {len(chunks) - 2} after the damage" in note
    got = {(m.topic, m.log_time_ns, m.data) for m in reader.messages()}
    assert got < set(survey.messages) and len(got) >= len(survey.messages) // 2


def test_a_garbage_range_keeps_the_chunks_before_and_after(bag: Path, survey) -> None:
    """Issue 25: a garbage byte range discarded every intact chunk after it."""
    f = bag / "survey_0.mcap"
    chunks = _chunks(f)
    assert len(chunks) >= 4
    data = bytearray(f.read_bytes())
    lo, hi = chunks[1].chunk_start_offset, chunks[3].chunk_start_offset - 5
    data[lo:hi] = np.random.default_rng(0).integers(0, 256, hi - lo, dtype=np.uint8).tobytes()
    f.write_bytes(bytes(data))
    reader = BagReader(bag)
    rep = reader.reports[0]
    assert rep.chunks == len(chunks) - 2 and rep.chunks_before_damage == 1, rep
    assert rep.damaged[0][0] == lo and rep.damaged[0][1] == chunks[3].chunk_start_offset
    note = next(n for n in reader.notes if "is corrupted" in n)
    assert f"recovered {len(chunks) - 2} intact chunk(s), 1 before and {len(chunks) - 3} " \
        "after the damage" in note, note
    got = {(m.topic, m.log_time_ns, m.data) for m in reader.messages()}
    assert got < set(survey.messages)
