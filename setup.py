"""ament_python package `f2c_ros`: the F2C model (f2c_core), simulator bridges and ROS 2 nodes."""
from glob import glob

from setuptools import find_packages, setup

package_name = "f2c_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["f2c_core", "f2c_core.*", "f2c_ros", "f2c_ros.*",
                                    "sim_bridges", "sim_bridges.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    package_data={"f2c_ros.dashboard": ["page.html"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="F2C-ROS team",
    description="Fuse2Control multi-view sensor fusion as a ROS 2 service",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "f2c = f2c_ros.cli:main",
            "f2c-record = f2c_ros.bags.recorder:main",
            "f2c-play = f2c_ros.bags.player:main",
            "f2c-sim = sim_bridges.bipedal.node:main",
            "f2c-sim-sumo = sim_bridges.sumo.node:main",
            "f2c-sim-metaworld = sim_bridges.metaworld.node:main",
            "f2c-sensor = f2c_ros.nodes.sensor:main",
            "f2c-belief = f2c_ros.nodes.belief_node:main",
            "f2c-policy = f2c_ros.nodes.policy_node:main",
            "f2c-dashboard = f2c_ros.dashboard.node:main",
            "f2c-foxglove = f2c_ros.dashboard.foxglove_server:main",
        ],
    },
)
