"""ament_python build of stipp_planner (laid out for ``ros2 run`` / ``ros2 launch``)."""

import os
from glob import glob

from setuptools import Extension, find_packages, setup

PACKAGE = "stipp_planner"

# The fused kernel of the exact information gain (stipp_planner.gp.native), loaded by ctypes.
# Built for the CPU it is built on unless STIPP_KERNEL_CFLAGS says otherwise; optional: without
# a C++ compiler the package still builds and the gain runs as torch operations.
EXACT_GAIN = Extension(
    f"{PACKAGE}.gp._exact_gain",
    # Absolute: colcon's --symlink-install runs setup.py from the build directory.
    sources=[os.path.join(os.path.dirname(os.path.realpath(__file__)), "csrc", "exact_gain.cpp")],
    language="c++",
    extra_compile_args=["-O3", "-std=c++17", "-fopenmp", "-Wno-psabi",
                        *os.environ.get("STIPP_KERNEL_CFLAGS", "-march=native").split()],
    extra_link_args=["-fopenmp"],
    optional=True,
)

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
    ],
    ext_modules=[EXACT_GAIN],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="stipp developers",
    maintainer_email="stipp@example.org",
    description="Spatiotemporal informative path planning (IIG-ST) for robots.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "mapper = stipp_planner.nodes.mapper_node:main",
            "planner = stipp_planner.nodes.planner_node:main",
            "sample_adapter = stipp_planner.nodes.sample_adapter:main",
            "coverage = stipp_planner.nodes.coverage_node:main",
            "recorder = stipp_planner.nodes.recorder_node:main",
            "live_view = stipp_planner.nodes.live_view_node:main",
            "replay = stipp_planner.nodes.replay_node:main",
            "evaluate = stipp_planner.nodes.evaluate_cli:main",
            "survey = stipp_planner.simulation.survey_cli:main",
            "experiments = stipp_planner.experiments.cli:main",
        ],
    },
)
