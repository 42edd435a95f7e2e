"""Rewrite the build-machine paths baked into the ROS wheels' exported CMake files.

The ROS 2 Jazzy wheels were built with Python at ``/opt/python/cp311-cp311``; about 15
``share/*/cmake/*__rosidl_generator_pyExport.cmake`` files hard-code that Python's include
directory and numpy's, and CMake refuses to configure a custom interface package
("includes non-existent path"). This points them at this venv's real directories.
Idempotent: run it after every install of message wheels (``tools/setup.sh`` does).
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_PYTHON_INCLUDE = re.compile(r"/opt/python/cp311-cp311/include/python3\.11")
BUILD_NUMPY_INCLUDE = re.compile(
    r"/opt/python/cp311-cp311/lib/python3\.11/site-packages/numpy/_core/include"
)


def main() -> int:
    """Patch every exported CMake file under the venv prefix; print how many changed."""
    prefix = Path(sys.prefix)
    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    changed = 0
    for path in sorted(prefix.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = BUILD_NUMPY_INCLUDE.sub(numpy_include, text)
        new = BUILD_PYTHON_INCLUDE.sub(python_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_cmake_paths: {changed} CMake file(s) rewritten "
          f"(python include {python_include}, numpy include {numpy_include})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
