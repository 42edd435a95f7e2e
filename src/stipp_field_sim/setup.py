"""ament_python build of stipp_field_sim (laid out for ``ros2 run`` / ``ros2 launch``)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "stipp_field_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="stipp developers",
    maintainer_email="stipp@example.org",
    description="Simulated spatiotemporal scalar fields, point sensor and vehicle for stipp.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "field_sim = stipp_field_sim.field_sim_node:main",
            "quicklook = stipp_field_sim.quicklook:main",
        ],
    },
)
