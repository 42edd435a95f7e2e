"""Every package.xml is well-formed format 3 and declares what its build type needs."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_XMLS = sorted((ROOT / "src").glob("*/package.xml"))


#: Other projects' interface packages kept as fallbacks (tools/setup.sh FALLBACK_INTERFACES).
FALLBACK_INTERFACES = {"geographic_msgs", "nav2_msgs"}


def test_all_three_packages_present() -> None:
    names = {p.parent.name for p in PACKAGE_XMLS} - FALLBACK_INTERFACES
    assert names == {"stipp_msgs", "stipp_field_sim", "stipp_planner"}


def test_fallback_interfaces_are_the_ones_setup_builds() -> None:
    setup = (ROOT / "tools" / "setup.sh").read_text()
    line = next(ln for ln in setup.splitlines() if ln.startswith("FALLBACK_INTERFACES="))
    assert set(line.split("=", 1)[1].strip('"').split()) == FALLBACK_INTERFACES


@pytest.mark.parametrize("path", PACKAGE_XMLS, ids=lambda p: p.parent.name)
def test_package_xml(path: Path) -> None:
    root = ET.parse(path).getroot()  # raises ParseError if not well-formed
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == path.parent.name
    for tag in ("version", "description", "maintainer", "license"):
        assert (root.findtext(tag) or "").strip(), f"{path}: <{tag}> is empty"
    build_type = root.findtext("export/build_type")
    if path.parent.name == "stipp_msgs" or path.parent.name in FALLBACK_INTERFACES:
        assert build_type == "ament_cmake"
        assert root.findtext("member_of_group") == "rosidl_interface_packages"
        assert "rosidl_default_generators" in [e.text for e in root.iter("buildtool_depend")]
    else:
        assert build_type == "ament_python"
        exec_deps = {e.text for e in root.iter("exec_depend")}
        assert {"rclpy", "stipp_msgs"} <= exec_deps
        assert (path.parent / "resource" / path.parent.name).is_file()
        setup_cfg = (path.parent / "setup.cfg").read_text()
        assert f"script_dir=$base/lib/{path.parent.name}" in setup_cfg
        assert f"install_scripts=$base/lib/{path.parent.name}" in setup_cfg
