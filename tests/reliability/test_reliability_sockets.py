"""Which addresses a stipp process's DDS sockets are bound to (issue 8, item 4), measured.

Reads the kernel's socket tables (``ss -uanp`` / ``ss -tanp``) for the process. Measured on this
host (loopback + one other interface), Fast DDS from the Jazzy wheels:

* the default stipp setup (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` + the loopback profile):
  every *listening* locator (metatraffic and user unicast, 7400 + 250 d + ...) is on 127.0.0.1;
  rmw_fastrtps' LOCALHOST mode adds two UDP sockets on ephemeral ports, one on 0.0.0.0 and one
  on each other interface's address, which the profile cannot remove (they appear with the
  range set whatever the profile says, and not without it). No TCP socket at all.
* the loopback profile with explicit 127.0.0.1 locators and initial peer
  (``tests/reliability/data/fastdds_loopback_locators.xml``) and no LOCALHOST range: every
  socket on 127.0.0.1.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from node_harness import start_node
from stipp_testing import wait_for

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent


def sockets(pid: int, proto: str) -> list[str]:
    """Local addresses ``ip:port`` of the process's sockets (``proto`` ``u`` or ``t``)."""
    out = subprocess.run(["ss", f"-{proto}anp"], capture_output=True, text=True,
                         check=True).stdout
    return sorted(line.split()[3] for line in out.splitlines() if f"pid={pid}," in line)


def other_interface_addresses() -> set[str]:
    out = subprocess.run(["ip", "-4", "-o", "addr"], capture_output=True, text=True).stdout
    return {f.split()[3].split("/")[0] for f in out.splitlines()} - {"127.0.0.1"}


def test_installed_node_listens_on_loopback_only(tmp_path: Path) -> None:
    proc = start_node("stipp_planner", "mapper", tmp_path, "rel_sockets")
    try:
        wait_for(lambda: "mapper ready" in proc.output(), 60, "the mapper")
        wait_for(lambda: len(sockets(proc.popen.pid, "u")) >= 4, 20, "its DDS sockets")
        udp = sockets(proc.popen.pid, "u")
        tcp = sockets(proc.popen.pid, "t")
    finally:
        proc.interrupt()
    assert tcp == []
    domain = int(os.environ["ROS_DOMAIN_ID"])
    base = 7400 + 250 * domain
    loop = [a for a in udp if a.startswith("127.0.0.1:")]
    rest = [a for a in udp if not a.startswith("127.0.0.1:")]
    # The DDS locators (well-known ports of this domain) are all on loopback.
    assert [a for a in udp if base <= int(a.rsplit(":", 1)[1]) < base + 250] == \
        [a for a in loop if base <= int(a.rsplit(":", 1)[1]) < base + 250] != []
    # What remains off loopback: rmw_fastrtps' LOCALHOST-range sockets on ephemeral ports.
    hosts = sorted(a.rsplit(":", 1)[0] for a in rest)
    assert all(int(a.rsplit(":", 1)[1]) >= 32768 for a in rest), rest
    assert set(hosts) <= {"0.0.0.0"} | other_interface_addresses(), rest
    assert hosts.count("0.0.0.0") <= 1
    print(f"\nmapper sockets: {len(loop)} UDP on 127.0.0.1, off loopback {rest}, TCP {tcp}")


BARE = """
import os, subprocess, time, rclpy
rclpy.init()
node = rclpy.create_node("socket_probe")
time.sleep(1.0)
out = subprocess.run(["ss", "-uanp"], capture_output=True, text=True).stdout
print(sorted(l.split()[3] for l in out.splitlines() if f"pid={os.getpid()}," in l))
"""


def test_profile_with_loopback_locators_binds_every_socket_to_loopback() -> None:
    env = {**os.environ, "STIPP_ALLOW_NETWORK": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
           "FASTRTPS_DEFAULT_PROFILES_FILE": str(HERE / "data" / "fastdds_loopback_locators.xml")}
    out = subprocess.run([sys.executable, "-c", BARE], env=env, capture_output=True, text=True,
                         timeout=60)
    addresses = eval(out.stdout.strip().splitlines()[-1])  # noqa: S307 - a list literal we print
    assert addresses and all(a.startswith("127.0.0.1:") for a in addresses), addresses
