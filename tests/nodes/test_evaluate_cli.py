"""``evaluate``: metrics of a bag equal the ones computed directly; every bad input is one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))

from bagdata import HYPER, survey_messages, write_survey_bag  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from stipp_testing import installed_executable  # noqa: E402

from stipp_planner.bag import BagWriter, stipp_typestore  # noqa: E402
from stipp_planner.evaluation import evaluate_samples  # noqa: E402
from stipp_planner.gp.grid import QueryGrid  # noqa: E402
from stipp_planner.nodes.evaluate_cli import main  # noqa: E402

TS = stipp_typestore()


@pytest.fixture(scope="module")
def survey():
    return survey_messages(TS)


@pytest.fixture
def bag(tmp_path: Path, survey) -> Path:
    return write_survey_bag(tmp_path / "demo" / "demo_0", survey, TS)


def _direct(survey, samples: np.ndarray | None = None, hyper=HYPER):
    """The metrics computed from the arrays written into the bag (truth as float32)."""
    truth = survey.truth.astype(np.float32).astype(float)
    s = survey.samples if samples is None else samples
    return evaluate_samples(s, survey.noise[: len(s)], hyper, truth, survey.grid)


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_bag_metrics_equal_the_direct_computation(tmp_path: Path, bag: Path, survey,
                                                  capsys) -> None:
    out = tmp_path / "m.json"
    code, stdout, err = _run(capsys, str(bag.parent), "--json", str(out), "--png",
                             str(tmp_path / "r.png"))
    assert code == 0, err
    assert err == ""
    doc = json.loads(out.read_text())
    want = _direct(survey).to_dict()
    for key in ("rmse_t_max", "rmse_all", "mean_variance_t_max", "mean_variance_all",
                "nlpd_t_max", "nlpd_all"):
        assert doc["metrics"][key] == pytest.approx(want[key], rel=1e-12, abs=1e-14), key
    np.testing.assert_allclose(doc["metrics"]["curves"]["rmse"], want["curves"]["rmse"],
                               rtol=1e-12)
    assert doc["metrics"]["grid_shape"] == [50, 25, 25]
    assert doc["hyperparameters_source"] == "recorded gp/hyperparameters"
    assert doc["metrics"]["hyperparameters"] == HYPER.to_dict()
    config = doc["config"]
    assert (config["scenario"], config["planner"], config["seed"]) == ("synthetic", "IIG-ST", 7)
    assert config["parameters"]["mapper"]["ros__parameters"]["prior_mean"] == 0.0
    assert config["parameters"]["field_sim"]["ros__parameters"]["seed"] == 7
    assert f"RMSE t_max {want['rmse_t_max']:.6g}" in stdout
    png = (tmp_path / "r.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_default_outputs_sit_beside_the_bag(bag: Path, capsys) -> None:
    code, _, err = _run(capsys, str(bag.parent) + "/")
    assert code == 0, err
    assert (bag.parent.parent / "demo.evaluation.json").is_file()
    assert (bag.parent.parent / "demo.evaluation.png").is_file()


def test_kernel_overrides(tmp_path: Path, bag: Path, survey, capsys) -> None:
    out = tmp_path / "m.json"
    code, _, err = _run(capsys, str(bag), "--json", str(out), "--no-png",
                        "--spatial-lengthscale", "30", "--temporal-lengthscale", "20")
    assert code == 0, err
    doc = json.loads(out.read_text())
    hyper = HYPER.replace(spatial_lengthscale=30.0, temporal_lengthscale=20.0)
    assert doc["metrics"]["rmse_all"] == pytest.approx(_direct(survey, hyper=hyper).rmse_all,
                                                       rel=1e-12)
    assert doc["hyperparameters_source"] == ("recorded gp/hyperparameters with command-line "
                                             "overrides of spatial_lengthscale, "
                                             "temporal_lengthscale")


def test_kernel_from_survey_config_when_not_recorded(tmp_path: Path, capsys) -> None:
    sv = survey_messages(TS, with_hyper=False)
    b = write_survey_bag(tmp_path / "b", sv, TS)
    out = tmp_path / "m.json"
    assert _run(capsys, str(b), "--json", str(out), "--no-png")[0] == 0
    doc = json.loads(out.read_text())
    assert doc["hyperparameters_source"] == "survey/config parameters"
    assert doc["metrics"]["rmse_t_max"] == pytest.approx(_direct(sv).rmse_t_max, rel=1e-12)


def test_truncated_bag_uses_every_complete_chunk(tmp_path: Path, survey, capsys) -> None:
    b = write_survey_bag(tmp_path / "b", survey, TS, chunk_bytes=4096, flush_interval=1e9)
    f = b / "b.mcap"
    with f.open("rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    cut = chunks[-3].chunk_start_offset + 100  # mid-chunk, as a kill -9 would leave it
    f.write_bytes(f.read_bytes()[:cut])
    (b / "metadata.yaml").unlink()
    kept_until = chunks[-4].message_end_time  # last log time in a complete chunk
    kept = [m for m in survey.messages if m[0] == "/samples" and m[1] <= kept_until]
    out = tmp_path / "m.json"
    code, _, err = _run(capsys, str(b), "--json", str(out), "--no-png")
    assert code == 0, err
    lines = err.splitlines()
    assert lines[0] == (f"evaluate: note: {b} has no metadata.yaml (its recorder did not "
                        "close it); reading its 1 .mcap file(s) directly")
    assert lines[1].startswith(f"evaluate: note: {f} is truncated")
    assert f"the last 100 of {cut} bytes are lost" in lines[1]
    doc = json.loads(out.read_text())
    assert doc["n_samples"] == len(kept) and doc["bytes_lost"] == 100
    ground_truth = [m for m in survey.messages if m[0] == "/ground_truth" and m[1] <= kept_until]
    # truth snapshots were cut too: the direct computation on the recorded prefix
    g = QueryGrid(xs=survey.grid.xs, ys=survey.grid.ys, ts=survey.grid.ts[: len(ground_truth)])
    truth = survey.truth[: len(ground_truth)].astype(np.float32).astype(float)
    want = evaluate_samples(survey.samples[: len(kept)], survey.noise[: len(kept)], HYPER,
                            truth, g)
    assert doc["metrics"]["rmse_t_max"] == pytest.approx(want.rmse_t_max, rel=1e-12)
    assert doc["metrics"]["t_max"] == g.ts[-1]


def test_no_ground_truth_gives_variance_metrics_only(tmp_path: Path, survey, capsys) -> None:
    sv = survey_messages(TS)
    sv.messages = [m for m in sv.messages if m[0] != "/ground_truth"]
    b = write_survey_bag(tmp_path / "b", sv, TS)
    out = tmp_path / "m.json"
    code, _, err = _run(capsys, str(b), "--json", str(out))
    assert code == 0, err
    assert "only the variance metrics are computed" in err
    m = json.loads(out.read_text())["metrics"]
    assert m["rmse_t_max"] is None and m["nlpd_all"] is None
    # the posterior's grid, 0..last sample time, 50 times: same variance as with truth
    # except at the land cell the truth excluded
    assert m["mean_variance_all"] == pytest.approx(_direct(survey).mean_variance_all, rel=0.01)


def _foreign_bag(path: Path) -> Path:
    with BagWriter(path, typestore=TS) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", 5, bytes(TS.serialize_cdr(TS.types["std_msgs/msg/String"](
            data="hello"), "std_msgs/msg/String")))
    return path


@pytest.mark.parametrize("case", ["missing", "header_only", "garbage", "foreign", "no_survey",
                                  "bad_override", "two_namespaces"])
def test_bad_input_is_one_line_and_exit_1(tmp_path: Path, bag: Path, case: str,
                                          capsys) -> None:
    argv = [str(bag)]
    if case == "missing":
        argv, want = [str(tmp_path / "nope")], f"bag {tmp_path / 'nope'} does not exist"
    elif case == "header_only":
        f = bag / "demo_0.mcap"
        f.write_bytes(f.read_bytes()[:120])
        want = "is truncated before its first complete chunk (120 bytes): nothing can be read"
    elif case == "garbage":
        (bag / "demo_0.mcap").write_bytes(os.urandom(5000))
        want = "is not an MCAP file (it does not start with the MCAP magic bytes)"
    elif case == "foreign":
        argv = [str(_foreign_bag(tmp_path / "f"))]
        want = "holds no stipp survey topics"
    elif case == "no_survey":
        (tmp_path / "empty").mkdir()
        argv = [str(tmp_path / "empty")]
        want = "holds no rosbag2 bag: no metadata.yaml, no .mcap file, no bag sub-folder"
    elif case == "bad_override":
        argv += ["--spatial-lengthscale", "-1"]
        want = ("invalid GP hyperparameters from the recorded gp/hyperparameters with "
                "command-line overrides of spatial_lengthscale: GPHyperparameters."
                "spatial_lengthscale: expected a positive finite number")
    else:
        sv = survey_messages(TS, namespace="a")
        sv.messages += survey_messages(TS, namespace="b").messages
        sv.messages = [m for m in sv.messages if m[0] != "/clock"]
        argv = [str(write_survey_bag(tmp_path / "two", sv, TS))]
        want = "the bag holds 2 surveys, in namespaces /a/, /b/; choose one with --namespace"
    code, stdout, err = _run(capsys, *argv, "--json", str(tmp_path / "o.json"))
    assert code == 1
    assert stdout == ""
    assert err.count("\n") == 1 and err.startswith("evaluate: error: "), err
    assert want in err
    assert not (tmp_path / "o.json").exists()


def test_usage_error_exits_2(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--spatial-lengthscale", "abc", "x"])
    assert exc.value.code == 2
    assert "evaluate: error: argument --spatial-lengthscale: invalid float value: 'abc'" in \
        capsys.readouterr().err


def test_installed_executable(tmp_path: Path, bag: Path) -> None:
    """The console script ``ros2 run stipp_planner evaluate`` runs: a success and a failure."""
    exe = installed_executable("stipp_planner", "evaluate")
    ok = subprocess.run([exe, str(bag.parent), "--json", str(tmp_path / "m.json"), "--quiet"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads((tmp_path / "m.json").read_text())["n_samples"] == 21
    (bag / "demo_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x7f" * 64)
    bad = subprocess.run([exe, str(bag.parent)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1
    assert "Traceback" not in bad.stderr and bad.stderr.count("\n") == 1
    assert "is corrupted: unknown MCAP record opcode 0x7f at byte 8" in bad.stderr


def test_corrupt_ranges_keep_the_chunks_before_and_after(tmp_path: Path, survey,
                                                         capsys) -> None:
    """Issue 25: a chunk length of 2**62 was "truncated", a garbage range lost what followed."""
    b = write_survey_bag(tmp_path / "b", survey, TS, chunk_bytes=4096, flush_interval=1e9)
    f = b / "b.mcap"
    with f.open("rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    data = bytearray(f.read_bytes())
    bad = chunks[len(chunks) // 2].chunk_start_offset
    data[bad + 1: bad + 9] = (2**62).to_bytes(8, "little")
    f.write_bytes(bytes(data))
    out = tmp_path / "m.json"
    code, _, err = _run(capsys, str(b), "--json", str(out), "--no-png")
    assert code == 0, err
    assert "truncated" not in err
    note = next(line for line in err.splitlines() if "is corrupted" in line)
    assert f"the chunk at byte {bad} claims {2**62} bytes" in note
    assert f"{len(chunks) // 2} before and {len(chunks) - len(chunks) // 2 - 1} after" in note
    doc = json.loads(out.read_text())
    n_samples = sum(1 for m in survey.messages if m[0] == "/samples")
    assert 0 < doc["n_samples"] < n_samples
    assert any("after the damage" in n for n in doc["notes"])
