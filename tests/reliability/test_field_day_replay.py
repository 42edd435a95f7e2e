"""Replay into a fresh mapper loses nothing by default (issue 25).

The README's replay command into a fresh mapper (robot QoS, ``use_sim_time``) delivered 15 of
21 samples (t = 0-25 s missing, no warning): the replay started its clock before the mapper
had matched. By default the replay now waits for a subscriber of ``samples`` (and a second for
the subscriber's side of discovery), says how many it found and warns about best-effort ones.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import Probe, diagnostics_values
from stipp_testing import Process, installed_executable

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))

from bagdata import survey_messages, write_survey_bag  # noqa: E402

from stipp_planner.bag import stipp_typestore  # noqa: E402

pytestmark = pytest.mark.ros

NS = "field_day_replay"


def test_readme_replay_into_a_fresh_mapper_delivers_every_sample(tmp_path: Path) -> None:
    sv = survey_messages(stipp_typestore())
    bag = write_survey_bag(tmp_path / "s" / "s_0", sv, stipp_typestore())
    n = sum(1 for t, *_ in sv.messages if t == "/samples")
    probe = Probe("field_day_replay_probe")
    diag = probe.record(DiagnosticArray, "/diagnostics", 50)
    # The README's commands: a mapper on sim time with its robot defaults, then the replay.
    mapper = Process([installed_executable("stipp_planner", "mapper"), "--ros-args", "-r",
                      f"__ns:=/{NS}", "-p", "use_sim_time:=true"], tmp_path / "mapper.log")
    replay = Process([installed_executable("stipp_planner", "replay"), "--ros-args", "-r",
                      f"__ns:=/{NS}", "-p", f"bag:={bag.parent}", "-p", "rate:=10.0",
                      "-p", "exit_when_done:=true"], tmp_path / "replay.log")
    try:
        probe.wait(lambda: not replay.alive(), 120, "the replay to finish", (mapper,))
        assert replay.popen.returncode == 0, replay.output()
        probe.wait(lambda: diagnostics_values(diag, f"/{NS}/mapper: samples")
                   .get("samples_in_gp") == str(n), 60, f"all {n} samples in the mapper",
                   (mapper,))
        log = replay.output()
        assert "1 subscriber(s) on" in log and "starting the replay" in log, log
        assert "subscribe(s)" in log and "best effort" in log, log   # the robot default
    finally:
        for p in (replay, mapper):
            p.interrupt()
        probe.close()
