"""Write requirements.lock from the current venv (``make lock``).

The ROS wheels carry extra ``*.dist-info`` folders under their import names (``rclpy``,
``action_msgs`` ...) that are not installable from any index; only their ``ros-*`` wheels
are. This keeps every installable distribution at its exact version and drops those.
"""

from __future__ import annotations

import importlib.metadata as md
import sys


def normalise(name: str) -> str:
    """PEP 503 normalisation of a distribution name."""
    return name.lower().replace("_", "-").replace(".", "-")


def main() -> int:
    """Print the lock on stdout."""
    dists = {normalise(d.metadata["Name"]): d for d in md.distributions()}
    lines = []
    for name, dist in sorted(dists.items()):
        if name == "pip" or f"ros-{name}" in dists:
            continue
        if (dist.read_text("INSTALLER") or "").strip() != "pip":
            continue  # shipped inside another wheel, not installable on its own
        version = dist.version.split("+")[0]  # torch 2.13.0+cpu is pinned as 2.13.0
        lines.append(f"{dist.metadata['Name']}=={version}")
    print("# Full pip lock of the stipp venv: `make lock` writes it from requirements.in.")
    print("# CPython 3.11, x86_64. torch 2.13.0 resolves to the CPU wheel on this machine kind.")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
