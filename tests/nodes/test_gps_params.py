"""GPS parameters of planner, mapper and sample_adapter: a clear error and exit code 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from stipp_testing import Process, installed_executable

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("exe, args, text", [
    ("planner", ["-p", "pose_source:=navsat"], "datum is required"),
    ("mapper", ["-p", "pose_source:=navsat"], "datum is required"),
    ("planner", ["-p", "pose_source:=gps"], "pose_source must be one of"),
    ("planner", ["-p", "datum:=[91.0, 0.0]"], "latitude must be finite in (-90, 90)"),
    ("mapper", ["-p", "datum:=[21.28]"], "datum must be [latitude, longitude]"),
    ("mapper", ["-p", "area:=box:21.27,21.29,-157.86,-157.84"], "needs a datum"),
    ("planner", ["-p", "datum:=[21.28, -157.85]", "-p", "area:=geojson:/nonexistent.geojson"],
     "cannot read /nonexistent.geojson"),
    ("planner", ["-p", "geo_waypoints_file:=plan.geojson"], "needs a datum"),
    ("sample_adapter", ["-p", "sensor_type:=std_msgs/String"], "sensor_type must be one of"),
])
def test_bad_gps_parameters_exit_2(tmp_path: Path, exe: str, args: list[str],
                                   text: str) -> None:
    proc = Process([installed_executable("stipp_planner", exe), "--ros-args", "-r",
                    "__ns:=/gps_params", *args], tmp_path / f"{exe}.log")
    assert proc.popen.wait(timeout=90) == 2, proc.output()
    assert text in proc.output()


def test_installed_sample_adapter_params_file_matches_the_node() -> None:
    import rclpy
    import yaml
    from rclpy.parameter import Parameter
    from stipp_testing import INSTALL

    from stipp_planner.nodes.sample_adapter import SampleAdapterNode

    path = INSTALL / "stipp_planner" / "share" / "stipp_planner" / "config" / \
        "sample_adapter.yaml"
    values = yaml.safe_load(path.read_text())["/**/sample_adapter"]["ros__parameters"]
    rclpy.init()
    try:
        node = SampleAdapterNode()
        declared = dict(node._parameters)  # noqa: SLF001 - the declared set itself
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    for key, value in values.items():
        assert key in declared, f"{key!r} is not a parameter of sample_adapter"
        assert Parameter.Type.from_parameter_value(value) == declared[key].type_, key
    missing = set(declared) - set(values) - {"use_sim_time", "start_type_description_service"}
    assert not {p for p in missing if not p.startswith("qos_overrides.")}, missing
