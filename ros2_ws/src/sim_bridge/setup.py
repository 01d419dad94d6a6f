import os
import sys
from glob import glob

from setuptools import find_packages, setup

package_name = "sim_bridge"

# The URDF is generated from the one robot model (sim_bridge.robot.model) at every build and
# installed at share/sim_bridge/urdf/, where robot_description users (RViz, Foxglove) find it.
_here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, _here)
from sim_bridge.robot.urdf import write_urdf  # noqa: E402

URDF = write_urdf(os.path.join(_here, "urdf", "anymal_b_like.urdf"))
sys.path.remove(_here)

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/worlds", glob("worlds/*.yaml")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/urdf", ["urdf/anymal_b_like.urdf"]),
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
