"""ament_python package para_sim_ros (the repo root is the package)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "para_sim_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml") + glob("config/*.json"))),  # the layout too
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="para_sim_ros developers",
    maintainer_email="dev@para-sim.local",
    description="Airdrop stick simulator with parachute interaction warnings (ROS 2 Jazzy).",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "para-sim = para_sim_ros.cli:entry",
            "simulator = para_sim_ros.ros.simulator:entry",
            "monitor = para_sim_ros.ros.monitor:entry",
            "recorder = para_sim_ros.ros.recorder:entry",
            "viewer = para_sim_ros.ros.viewer:entry",
        ],
    },
)
