"""ament_python build of stipp_planner (laid out for ``ros2 run`` / ``ros2 launch``)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "stipp_planner"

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
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="stipp developers",
    maintainer_email="stipp@example.org",
    description="Spatiotemporal informative path planning (IIG-ST) for robots.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "mapper = stipp_planner.nodes.mapper_node:main",
            "planner = stipp_planner.nodes.planner_node:main",
            "coverage = stipp_planner.nodes.coverage_node:main",
            "recorder = stipp_planner.nodes.recorder_node:main",
            "replay = stipp_planner.nodes.replay_node:main",
            "evaluate = stipp_planner.nodes.evaluate_cli:main",
            "survey = stipp_planner.planning.survey_cli:main",
            "experiments = stipp_planner.experiments.cli:main",
        ],
    },
)
