"""``recorder`` as a real process recording a publisher over DDS; SIGINT, SIGKILL, restart."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.node import Node

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))

from bagdata import TOPICS, survey_messages  # noqa: E402
from rosbags.rosbag2 import Reader as RosbagsReader  # noqa: E402
from stipp_testing import Process, installed_executable, wait_for  # noqa: E402

from stipp_planner.bag import BagReader, load_survey, stipp_typestore  # noqa: E402
from stipp_planner.errors import DataError  # noqa: E402
from stipp_planner.nodes.evaluate_cli import main as evaluate_main  # noqa: E402
from stipp_planner.nodes.recorder_node import DEFAULT_STREAMS, STREAMS  # noqa: E402

pytestmark = pytest.mark.ros
TS = stipp_typestore()


def _recorder(tmp_path: Path, ns: str, name: str, *extra: str, tag: str = "") -> Process:
    argv = [installed_executable("stipp_planner", "recorder"), "--ros-args", "-r",
            f"__ns:=/{ns}", "-p", f"bag_dir:={tmp_path / 'bags'}", "-p", f"bag_name:={name}",
            *extra]
    return Process(argv, tmp_path / f"recorder{tag}.log")


class Publisher:
    """Test-side node publishing raw CDR on the survey topics with the graph's QoS."""

    def __init__(self, ns: str) -> None:
        rclpy.init()
        self.node: Node = rclpy.create_node("recorder_test_pub", namespace=ns)
        self.pubs = {}
        for topic in TOPICS:
            stream = topic if topic == "/clock" else topic[1:]
            cls, _, qos = STREAMS[stream]
            self.pubs[topic] = self.node.create_publisher(cls, stream, qos)

    def matched(self, topics: list[str]) -> bool:
        rclpy.spin_once(self.node, timeout_sec=0.02)
        return all(self.pubs[t].get_subscription_count() > 0 for t in topics)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()


def _ns(tag: str) -> str:
    return f"rec_{tag}_{os.getpid()}"


def _split_messages(split: Path) -> list:
    """Messages of a split being written (no metadata yet); [] while nothing is flushed."""
    try:
        return BagReader(split).messages()
    except DataError:
        return []


def test_records_every_topic_raw_and_closes_on_sigint(tmp_path: Path) -> None:
    ns = _ns("all")
    sv = survey_messages(TS, namespace=ns)
    pub = Publisher(ns)
    try:
        with _recorder(tmp_path, ns, "s1", "-p", "record_clock:=true") as rec:
            wait_for(lambda: pub.matched(list(TOPICS)), 30, "the recorder's subscriptions")
            for topic, _, data in sv.messages:
                pub.pubs[topic if topic == "/clock" else "/" + topic.split("/", 2)[2]
                         ].publish(data)
            split = tmp_path / "bags" / "s1" / "s1_0"
            n_samples = sv.count(f"/{ns}/samples")
            last = {t: d + b"\0" * (-len(d) % 4) for t, _, d in sv.messages}

            def all_in() -> bool:
                got = _split_messages(split)
                return (sum(m.topic.endswith("/samples") for m in got) == n_samples
                        and {m.data for m in got} >= set(last.values()))
            wait_for(all_in, 30, "every sample and each topic's last message in the bag")
            assert rec.interrupt() == 0, rec.output()
        assert "closed" in rec.log_path.read_text()
    finally:
        pub.close()
    published: dict[str, list[bytes]] = {}
    for topic, _, data in sv.messages:
        # DDS pads a payload with zeros to a multiple of 4 bytes (rosbags' CDR does not)
        published.setdefault(topic, []).append(data + b"\0" * (-len(data) % 4))
    with RosbagsReader(split) as rd:  # metadata.yaml and summary were written
        recorded: dict[str, list[bytes]] = {}
        for c, _, data in rd.messages():
            recorded.setdefault(c.topic, []).append(bytes(data))
        meta_topics = {c.topic for c in rd.connections}
    # Default streams the fixture does not publish (planner/tree, map_view/*): declared, empty.
    silent = {f"/{ns}/{s}" for s in DEFAULT_STREAMS if f"/{s}" not in TOPICS}
    assert silent and meta_topics == set(published) | silent
    for topic, sent in published.items():
        got = recorded[topic]
        # raw: the bytes as published; deep-history streams lose nothing, a latched
        # (depth 1) stream keeps at least its newest message
        assert set(got) <= set(sent) and got[-1] == sent[-1], topic
        if topic.endswith(("/samples", "/ground_truth", "/planner/status")):
            assert got == sent, topic
    rec_survey = load_survey(BagReader(split))
    assert rec_survey.samples.tolist() == sv.samples.tolist()


def test_kill_9_loses_under_a_second_and_a_restart_continues_in_a_new_split(
        tmp_path: Path, capsys) -> None:
    ns = _ns("kill")
    sv = survey_messages(TS, namespace=ns, n_samples=400)
    samples = [m for m in sv.messages if m[0].endswith("/samples")]
    pub = Publisher(ns)
    folder = tmp_path / "bags" / "s2"
    try:
        rec = _recorder(tmp_path, ns, "s2", "-p", "flush_interval:=1.0")
        try:
            wait_for(lambda: pub.matched(["/samples"]), 30, "the recorder's subscription")
            sent_at: list[float] = []
            for _, _, data in samples[:60]:  # 20 Hz for 3 s
                pub.pubs["/samples"].publish(data)
                sent_at.append(time.monotonic())
                deadline = sent_at[-1] + 0.05
                while time.monotonic() < deadline:
                    rclpy.spin_once(pub.node, timeout_sec=deadline - time.monotonic())
            t_kill = time.monotonic()
            rec.kill()
        finally:
            rec.interrupt()
        split0 = folder / "s2_0"
        assert not (split0 / "metadata.yaml").exists()
        reader = BagReader(folder)
        got = [m.data for m in reader.messages()]
        n_kept = len(got)
        sent = [d + b"\0" * (-len(d) % 4) for _, _, d in samples]  # DDS pads to 4 bytes
        assert got == sent[:n_kept]  # a prefix, nothing garbled
        lost_window = t_kill - sent_at[n_kept] if n_kept < 60 else 0.0
        with capsys.disabled():  # the measured figure, for the reliability document
            print(f"\nkill -9: kept {n_kept}/60 samples, lost the last {60 - n_kept} "
                  f"(sent in the last {lost_window:.2f} s), {reader.bytes_lost} bytes of "
                  f"{reader.reports[0].size_bytes} unreadable")
        assert lost_window <= 1.5  # flush_interval 1 s plus scheduling slack on a busy host

        # evaluate reads the killed bag (every complete chunk) without a ground truth
        code = evaluate_main([str(folder), "--json", str(tmp_path / "e.json"), "--no-png",
                              "--bounds", "0", "500", "0", "500", "--t-max", "100",
                              "--spatial-lengthscale", "100", "--temporal-lengthscale", "100"])
        err = capsys.readouterr().err
        assert code == 0, err
        assert "has no metadata.yaml" in err

        # a restarted recorder continues into split 1 and receives the samples' history
        with _recorder(tmp_path, ns, "s2", tag="_restart") as rec2:
            wait_for(lambda: pub.matched(["/samples"]), 30, "the restarted recorder")
            for _, _, data in samples[60:80]:
                pub.pubs["/samples"].publish(data)
            wait_for(lambda: len(_split_messages(folder / "s2_1")) >= 80, 30,
                     "history and new samples in split 1")
            assert rec2.interrupt() == 0, rec2.output()
    finally:
        pub.close()
    merged = BagReader(folder)
    assert [f.parent.name for f in merged.files] == ["s2_0", "s2_1"]
    survey = load_survey(merged)
    # merged and de-duplicated (stamps carry whole nanoseconds)
    np.testing.assert_allclose(survey.samples, sv.samples[:80], rtol=0, atol=1e-9)
    assert any("duplicate sample" in n for n in survey.notes)


@pytest.mark.parametrize(("extra", "want"), [
    (["-p", "bag_name:=../escape"], "bag_name '../escape': expected letters, digits"),
    (["-p", "streams:=[samples,bogus]"], "streams: unknown ['bogus']"),
])
def test_bad_configuration_exits_2_with_one_line(tmp_path: Path, extra: list[str],
                                                 want: str) -> None:
    argv = [installed_executable("stipp_planner", "recorder"), "--ros-args", "-p",
            f"bag_dir:={tmp_path}", *extra]
    proc = Process(argv, tmp_path / "bad.log")
    wait_for(lambda: not proc.alive(), 60, "the recorder to exit")
    out = proc.output()
    assert proc.interrupt() == 2
    assert want in out and "Traceback" not in out, out


def test_sigterm_closes_the_bag_and_an_empty_one_is_removed(tmp_path: Path) -> None:
    import signal

    ns = _ns("term")
    sv = survey_messages(TS, namespace=ns)
    pub = Publisher(ns)
    try:
        rec = _recorder(tmp_path, ns, "s3")
        try:
            wait_for(lambda: pub.matched(["/samples"]), 60, "the recorder's subscription")
            pub.pubs["/samples"].publish(next(d for t, _, d in sv.messages
                                              if t.endswith("/samples")))
            split = tmp_path / "bags" / "s3" / "s3_0"
            wait_for(lambda: len(_split_messages(split)) == 1, 30, "the sample in the bag")
            rec.popen.send_signal(signal.SIGTERM)
            assert rec.popen.wait(30) == 0, rec.output()
        finally:
            rec.interrupt()
    finally:
        pub.close()
    with RosbagsReader(split) as rd:  # closed: summary and metadata.yaml written
        assert rd.message_count == 1 and len(rd.connections) == len(DEFAULT_STREAMS)

    empty = _recorder(tmp_path, _ns("empty"), "s4", tag="_empty")
    with empty:
        wait_for(lambda: "recording" in empty.output(), 60, "the recorder to start")
        assert empty.interrupt() == 0
    assert "nothing was recorded; removed the empty bag" in empty.log_path.read_text()
    assert not (tmp_path / "bags" / "s4").exists()
