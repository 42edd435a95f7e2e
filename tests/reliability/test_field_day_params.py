"""Layered params files (issue 25): every file and ``-p`` validated the same way, in any order.

``--params-file mapper.yaml --params-file mine.yaml`` with a mistyped value in ``mine.yaml``
started the node with the default (rcl keeps the earlier value of another type), while the same
file alone gave exit 2. Now each layer is checked on its own (``stipp_contract.layered_params``):
exit 2 in both orders, naming the parameter, the file and the reason. The pure checks are tested
without ROS below the process tests.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml
from stipp_testing import INSTALL, installed_executable

from stipp_contract.errors import ConfigError
from stipp_contract.layered_params import (
    Declared,
    check_layers,
    command_line_layers,
    section_matches,
)

CONFIG = INSTALL / "stipp_planner" / "share" / "stipp_planner" / "config"
CASES = {
    "mapper": ({"spatial_lengthscale": "thirty"}, "parameter 'spatial_lengthscale' is 'thirty' "
               "(string), the node declares a double"),
    "planner": ({"max_speed": "fast"}, "parameter 'max_speed' is 'fast' (string), the node "
                "declares a double"),
}


def _mine(tmp: Path, node: str, values: dict) -> Path:
    path = tmp / "mine.yaml"
    path.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": values}}))
    return path


@pytest.mark.ros
@pytest.mark.parametrize("node", sorted(CASES))
@pytest.mark.parametrize("mine_last", [True, False], ids=["mine-last", "mine-first"])
def test_a_mistyped_value_in_a_layered_file_exits_2(tmp_path: Path, node: str,
                                                    mine_last: bool) -> None:
    values, want = CASES[node]
    mine, shipped = _mine(tmp_path, node, values), CONFIG / f"{node}.yaml"
    files = [shipped, mine] if mine_last else [mine, shipped]
    argv = [str(installed_executable("stipp_planner", node)), "--ros-args", "-r",
            "__ns:=/field_day_params"]
    for f in files:
        argv += ["--params-file", str(f)]
    out = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    text = out.stdout + out.stderr
    assert f"cannot start: params file {mine}: {want}" in text, text
    assert "Traceback" not in text


def test_an_integer_for_a_double_names_the_fix() -> None:
    declared = {"grid_nx": Declared("integer", 1, 10_000), "l_s": Declared("double", 1e-9, 1e12)}
    with pytest.raises(ConfigError, match=r"params file b.yaml: parameter 'grid_nx' is 30.0 "
                                          r"\(double\), the node declares a integer"):
        check_layers([("params file a.yaml", {"grid_nx": 25}),
                      ("params file b.yaml", {"grid_nx": 30.0})], declared)
    with pytest.raises(ConfigError, match="write doubles with a decimal point"):
        check_layers([("-p override", {"l_s": 30})], declared)


def test_out_of_range_in_any_layer() -> None:
    declared = {"grid_nx": Declared("integer", 1, 10_000)}
    with pytest.raises(ConfigError, match=r"params file a.yaml: parameter 'grid_nx' is 0, "
                                          r"outside its range \[1, 10000\]"):
        check_layers([("params file a.yaml", {"grid_nx": 0}),
                      ("params file b.yaml", {"grid_nx": 25})], declared)
    check_layers([("params file a.yaml", {"grid_nx": 25, "unknown": "x"})], declared)


def test_an_empty_list_fits_any_array() -> None:
    # planner.yaml's ``datum: []`` (no datum) is a double array to rcl, not a mistyped value.
    declared = {"datum": Declared("double array"), "stop_rules": Declared("string array")}
    check_layers([("params file planner.yaml", {"datum": [], "stop_rules": []})], declared)
    with pytest.raises(ConfigError, match=r"parameter 'datum' is \['north'\]"):
        check_layers([("params file mine.yaml", {"datum": ["north"]})], declared)


@pytest.mark.parametrize("section,fqn,want", [
    ("/**/mapper", "/mapper", True), ("/**/mapper", "/a/b/mapper", True),
    ("/**", "/a/planner", True), ("/a/*", "/a/mapper", True), ("/a/*", "/b/mapper", False),
    ("/mapper", "/a/mapper", False), ("/**/planner", "/a/mapper", False),
    ("/a/mapper", "/a/mapper", True),
])
def test_section_matches_like_rcl(section: str, fqn: str, want: bool) -> None:
    assert section_matches(section, fqn) is want


def test_command_line_layers_in_rcl_order(tmp_path: Path) -> None:
    a = tmp_path / "a.yaml"
    a.write_text(yaml.safe_dump({"/**/mapper": {"ros__parameters": {"grid_nx": 5}},
                                 "/**/planner": {"ros__parameters": {"seed": 1}},
                                 "robot": {"mapper": {"ros__parameters": {"qos": {"x": 1}}}}}))
    argv = ["mapper", "--ros-args", "-p", "grid_ny:=7", "--params-file", str(a), "-p",
            "planner:seed:=3", "-p", "mapper:frame_id:=odom"]
    layers = command_line_layers(argv, "/robot/mapper")
    assert layers == [(f"params file {a}", {"grid_nx": 5, "qos.x": 1}),
                      ("-p override", {"grid_ny": 7, "frame_id": "odom"})]
