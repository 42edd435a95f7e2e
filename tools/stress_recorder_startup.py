"""Stress: SIGINT the installed recorder at random moments of its start-up; count leftovers.

A Ctrl-C may land anywhere while the recorder starts, also inside the bag writer while it
creates the split. Each trial starts ``recorder`` with its own namespace and bag folder, sends
SIGINT after a random delay, and checks that it exits 0 and leaves no file behind. A SIGINT that
lands while Python is still importing kills the process with the signal (exit -2) before any
file exists; those are counted apart.

Usage: ``tools/run.sh python tools/stress_recorder_startup.py [--trials 60] [--delay 0.3 1.6]``
"""

from __future__ import annotations

import argparse
import random
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDER = ROOT / "install" / "stipp_planner" / "lib" / "stipp_planner" / "recorder"


def main() -> int:
    """Run the trials; exit 1 if any left a file behind or exited with an error."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=60)
    p.add_argument("--delay", type=float, nargs=2, default=(0.3, 1.6), metavar=("MIN", "MAX"),
                   help="range of the delay before SIGINT [s]")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = random.Random(args.seed)
    bad = during_import = 0
    with tempfile.TemporaryDirectory(prefix="stipp_rec_stress_") as tmp:
        for i in range(args.trials):
            bag_dir = Path(tmp) / f"trial{i}"
            proc = subprocess.Popen(
                [str(RECORDER), "--ros-args", "-r", f"__ns:=/rec_stress{i}", "-p",
                 f"bag_dir:={bag_dir}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                text=True)
            try:
                proc.wait(rng.uniform(*args.delay))
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=60)
            left = sorted(str(f) for f in bag_dir.rglob("*")) if bag_dir.exists() else []
            if proc.returncode == -signal.SIGINT and not left:
                during_import += 1
            elif proc.returncode != 0 or left:
                bad += 1
                print(f"trial {i}: exit {proc.returncode}, left {left}\n{out[-800:]}")
            shutil.rmtree(bag_dir, ignore_errors=True)
    print(f"{args.trials} trials: {bad} left a file or failed, {during_import} interrupted "
          "while importing (nothing created)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
