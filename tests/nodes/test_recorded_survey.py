"""The whole survey loop: field_sim + mapper + planner + recorder as processes, then evaluate.

A reduced lockstep survey (t_max 20, small field and grids) is recorded to an MCAP bag. The bag
must read back with rosbags and with mcap (embedded schemas) and hold every survey topic; its
samples must equal the headless runner's for the same seed, and ``evaluate`` on it must give the
metrics computed directly from the headless survey and the field.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from node_harness import start_node, write_params
from stipp_testing import installed_executable, wait_for
from test_survey_graph import FIELD, PLANNER, headless
from view_checks import check_configs_against_bag, check_mean_image

from stipp_field_sim.worlds import WorldSpec, make_world
from stipp_planner.evaluation.metrics import evaluate_samples
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters

pytestmark = pytest.mark.ros

SEED = 3
START = (250.0, 250.0)
KERNEL = dict(spatial_lengthscale=30.0, temporal_lengthscale=20.0, outputscale=1.0,
              noise_variance=0.01)
RECORDED = ("samples", "vehicle/pose", "ground_truth", "waypoints", "goal_pose", "posterior",
            "gp/hyperparameters", "planner/status", "survey/config", "planner/tree",
            "map_view/mean", "map_view/std", "map_view/mean_image", "map_view/std_image",
            "map_view/samples", "map_view/mean_variance")
FIELD_SIM_STREAMS = ("samples", "vehicle/pose", "ground_truth", "survey/config")


def test_recorded_survey_evaluates_to_the_headless_metrics(tmp_path: Path) -> None:
    ns = "recorded"
    sim = ["-p", "use_sim_time:=true"]
    field_params = write_params(tmp_path / "field_sim.yaml", "field_sim", **FIELD, seed=SEED,
                                start_x=START[0], start_y=START[1])
    planner_params = write_params(tmp_path / "planner.yaml", "planner", **PLANNER, seed=SEED,
                                  **KERNEL)
    mapper_params = write_params(tmp_path / "mapper.yaml", "mapper", use_sim_time=True,
                                 **KERNEL)
    recorder = start_node("stipp_planner", "recorder", tmp_path, ns,
                          extra=[*sim, "-p", f"bag_dir:={tmp_path}", "-p", "bag_name:=survey"])
    # field_sim first: it publishes t = 0 and waits for a planner. Its publishers must have
    # matched the recorder before it exits with the survey, so the test waits for that; the
    # planner's and mapper's only need to before they are stopped (all streams are durable).
    field_sim = start_node("stipp_field_sim", "field_sim", tmp_path, ns, field_params)
    procs = [recorder]
    try:
        def recorded(topics: tuple[str, ...]) -> Callable[[], bool]:
            def check() -> bool:
                assert recorder.alive(), recorder.output()
                out = recorder.output()
                return all(f"first message on /{ns}/{t}" in out for t in topics)
            return check

        wait_for(recorded(FIELD_SIM_STREAMS), 60, "the recorder to match field_sim")
        procs += [start_node("stipp_planner", "mapper", tmp_path, ns, mapper_params),
                  start_node("stipp_planner", "planner", tmp_path, ns, planner_params)]

        def done() -> bool:
            for p in procs:
                assert p.alive(), p.output()
            return not field_sim.alive()
        wait_for(done, 150, "the survey to complete")
        assert field_sim.popen.returncode == 0, field_sim.output()
        wait_for(recorded(RECORDED), 60, "the recorder to match the planner and the mapper")
        for p in reversed(procs):
            assert p.interrupt() == 0, p.output()
    finally:
        for p in [*procs, field_sim]:
            p.kill()

    bag = tmp_path / "survey"
    splits = sorted(bag.glob("survey_*"))
    assert len(splits) == 1 and (splits[0] / "metadata.yaml").is_file(), list(bag.iterdir())

    # Every survey topic, through both independent readers.
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    with Reader(splits[0]) as reader:
        rosbags_topics = {c.topic for c in reader.connections}
    (mcap_file,) = splits[0].glob("*.mcap")
    with open(mcap_file, "rb") as f:
        decoded = [(ch.topic, msg) for _, ch, _, msg in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    mcap_topics = {topic for topic, _ in decoded}
    for topic in RECORDED:
        assert f"/{ns}/{topic}" in rosbags_topics, sorted(rosbags_topics)
        assert f"/{ns}/{topic}" in mcap_topics, sorted(mcap_topics)

    # Same samples as the headless runner.
    result = headless(SEED, START)
    recorded = np.array(sorted((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.x, m.y,
                                m.value) for t, m in decoded if t == f"/{ns}/samples"))
    np.testing.assert_allclose(recorded[:, 1:3], result.samples_X[:, :2], atol=1e-9)
    np.testing.assert_allclose(recorded[:, 0], result.samples_X[:, 2], atol=1e-9)
    np.testing.assert_allclose(recorded[:, 3], result.samples_y, atol=1e-12)

    # The views: the shipped Foxglove layout and RViz config find their topics, with their
    # types; map_view/mean_image is the posterior mean of the recorded samples.
    with Reader(splits[0]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections if c.msgcount}
    by_topic: dict[str, list] = {}
    for topic, msg in decoded:
        by_topic.setdefault(topic, []).append(msg)
    check_configs_against_bag(types, by_topic, ns)
    noise = np.array([n for _, n in sorted(
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.noise_variance)
        for t, m in decoded if t == f"/{ns}/samples")])
    check_mean_image(by_topic, ns, GPHyperparameters(**KERNEL),
                     recorded[:, [1, 2, 0, 3]], noise)

    # evaluate on the bag = metrics computed directly.
    out = tmp_path / "metrics.json"
    proc = subprocess.run([installed_executable("stipp_planner", "evaluate"), str(bag),
                           "--json", str(out), "--no-png", "--quiet", "--animate"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    got = doc["metrics"]
    from PIL import Image

    with Image.open(doc["gif"]) as gif:  # one frame per time of the survey's grid
        assert gif.n_frames == FIELD["grid_nt"] == len(got["curves"]["times"])
    field = make_world(WorldSpec.from_parameters(FIELD))
    grid = QueryGrid.regular(field.bounds, (0.0, FIELD["t_max"]), nx=FIELD["grid_nx"],
                             ny=FIELD["grid_ny"], nt=FIELD["grid_nt"])
    truth = field.snapshots(grid.ts, nx=grid.nx, ny=grid.ny)
    samples = np.column_stack([result.samples_X, result.samples_y])
    want = evaluate_samples(samples, result.noise_variance, GPHyperparameters(**KERNEL), truth,
                            grid).to_dict()
    for key in ("rmse_t_max", "rmse_all", "mean_variance_t_max", "mean_variance_all",
                "nlpd_t_max", "nlpd_all"):
        assert got[key] == pytest.approx(want[key], rel=1e-6, abs=1e-9), key
