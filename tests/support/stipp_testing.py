"""Helpers for tests that run real processes over real DDS: start, wait on conditions, stop."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "install"


#: Real data sets of the repository (with their source and licence in its README).
DATA = ROOT / "data"


def data_file(name: str) -> Path:
    """``<repo>/data/<name>``: a real data set the repository carries (never a path outside it).

    Raises:
        FileNotFoundError: If the file is not in ``data/`` (the clone is incomplete).
    """
    path = DATA / name
    if not path.is_file():
        raise FileNotFoundError(f"real data {name} not found in {DATA} (it is part of the "
                                "repository; is the clone complete?)")
    return path


def installed_executable(package: str, name: str) -> Path:
    """Where ``ros2 run <package> <name>`` finds the executable."""
    return INSTALL / package / "lib" / package / name


def readme_blocks(section: str, containing: str = "") -> list[str]:
    """The ``bash`` blocks of the README's ``## <section>`` that contain ``containing``.

    Line continuations (backslash-newline) are joined, so a block reads as its commands.
    """
    text = (ROOT / "README.md").read_text()
    part = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return [b.replace("\\\n", " ") for b in re.findall(r"```bash\n(.*?)```", part, re.S)
            if containing in b]


def installed_command(argv: Sequence[str]) -> list[str]:
    """``ros2 run <package> <exe> ARGS`` as the installed executable (``install/`` in ROOT)."""
    assert list(argv[:2]) == ["ros2", "run"], argv  # noqa: S101 - a test helper
    rest = [str(ROOT / a) if a.startswith("install/") else a for a in argv[4:]]
    return [str(installed_executable(argv[2], argv[3])), *rest]


def wait_for(condition: Callable[[], bool], timeout: float, what: str,
             spin: Callable[[], None] | None = None) -> None:
    """Poll ``condition`` (calling ``spin`` between polls); fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)
    raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")


class Process:
    """A child process with its output captured to a log file, stopped on exit."""

    def __init__(self, argv: Sequence[str | os.PathLike[str]], log_path: Path,
                 env: dict[str, str] | None = None) -> None:
        self.argv = [str(a) for a in argv]
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(
            self.argv, stdout=self._log, stderr=subprocess.STDOUT,
            env=env if env is not None else os.environ.copy(), start_new_session=True,
        )

    def output(self) -> str:
        """Everything the process printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def interrupt(self, timeout: float = 15.0) -> int:
        """SIGINT (as Ctrl-C), wait for a clean exit; SIGKILL the group if it hangs."""
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        self._log.close()
        return self.popen.returncode

    def kill(self) -> None:
        """SIGKILL the whole process group (kill -9)."""
        if self.alive():
            os.killpg(self.popen.pid, signal.SIGKILL)
            self.popen.wait(10)

    def __enter__(self) -> Process:
        return self

    def __exit__(self, *exc: object) -> None:
        self.interrupt()


class LogLines:
    """A logger for objects that log through one (``info``, ``warn``, ``error``): the lines.

    Attributes:
        lines: ``(level, text)`` in order; rclpy's ``throttle_duration_sec`` is accepted and
            not applied (every line is kept).
    """

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str, **_kw: object) -> None:
        self.lines.append(("info", text))

    def warn(self, text: str, **_kw: object) -> None:
        self.lines.append(("warn", text))

    def error(self, text: str, **_kw: object) -> None:
        self.lines.append(("error", text))
