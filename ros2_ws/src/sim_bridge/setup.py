from glob import glob

from setuptools import find_packages, setup

package_name = "sim_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/worlds", glob("worlds/*.yaml")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="GAIL footstep developers",
    maintainer_email="dev@gail-footstep.example",
    description="PyBullet ANYmal-like quadruped on staircases, published over ROS 2.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "sim_node = sim_bridge.nodes.sim_node:main",
        ],
    },
)
