"""DDS stays on loopback: one environment script sets it, and every entry point goes through it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENV_SCRIPT = ROOT / "tools" / "stipp_env.sh"


def sourced(env: dict[str, str]) -> dict[str, str]:
    """The environment after sourcing tools/stipp_env.sh from ``env``."""
    out = subprocess.run(["bash", "-c", f"source {ENV_SCRIPT} && env -0"], env=env,
                         capture_output=True, check=True).stdout.decode()
    return dict(line.split("=", 1) for line in out.split("\0") if "=" in line)


def test_env_script_confines_discovery_and_picks_a_domain() -> None:
    env = sourced({"PATH": "/usr/bin:/bin", "HOME": "/tmp",
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "10.0.0.9"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "ROS_STATIC_PEERS" not in env
    assert 1 <= int(env["ROS_DOMAIN_ID"]) <= 100


def test_env_script_keeps_a_given_domain_and_honours_the_opt_out() -> None:
    env = sourced({"PATH": "/usr/bin:/bin", "ROS_DOMAIN_ID": "77", "STIPP_ALLOW_NETWORK": "1",
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert env["ROS_DOMAIN_ID"] == "77"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


def test_this_test_run_went_through_it() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"].isdigit()


def test_every_entry_point_goes_through_it() -> None:
    makefile = (ROOT / "Makefile").read_text()
    recipes = [line.strip() for line in makefile.splitlines() if line.startswith("\t")]
    python_or_pytest = [r for r in recipes if re.search(r"\b(python|pytest)\b", r)
                        and "stipp-lock-venv" not in r]
    assert python_or_pytest and all("$(RUN)" in r for r in python_or_pytest), python_or_pytest
    assert "RUN := tools/run.sh" in makefile
    assert "stipp_env.sh" in (ROOT / "tools" / "run.sh").read_text()
    assert "stipp_env.sh" in (ROOT / "tools" / "setup.sh").read_text()
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_nodes_default_to_loopback_without_the_script() -> None:
    code = ("import os; from stipp_contract.ros_io import ensure_loopback_discovery; "
            "ensure_loopback_discovery(); print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])")
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "LOCALHOST", out.stderr


def test_fastdds_profile_binds_loopback_only() -> None:
    import xml.etree.ElementTree as ET

    env = sourced({"PATH": "/usr/bin:/bin"})
    profile = Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"])
    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(profile).getroot()
    assert root.findtext(".//d:useBuiltinTransports", namespaces=ns) == "false"
    udp = [t for t in root.iterfind(".//d:transport_descriptor", ns)
           if t.findtext("d:type", namespaces=ns) == "UDPv4"]
    assert [a.text for t in udp for a in t.iterfind(".//d:address", ns)] == ["127.0.0.1"]
