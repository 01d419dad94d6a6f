from glob import glob

from setuptools import find_packages, setup

package_name = "gail_footstep"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # the teaching page (teach_node serves it from the package: plain HTML and JS, no build step)
    package_data={"gail_footstep.teach": ["static/*.html", "static/*.js"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.yaml")),
        ("share/" + package_name + "/rviz", glob("rviz/*.rviz")),
        ("share/" + package_name + "/policies", glob("policies/*")),
        # `gail-footstep` and the `ros2` stand-in on PATH after sourcing install/setup.bash:
        # colcon adds <prefix>/bin of every package to PATH.
        ("bin", ["scripts/gail-footstep", "scripts/ros2"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="GAIL footstep developers",
    maintainer_email="dev@gail-footstep.example",
    description="GAIL footstep planning for a simulated quadruped.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "gail-footstep = gail_footstep.cli:main",
            "demo_recorder = gail_footstep.nodes.demo_recorder:main",
            "swing_controller_node = gail_footstep.nodes.swing_controller_node:main",
            "expert_planner_node = gail_footstep.nodes.expert_planner_node:main",
            "footstep_policy_node = gail_footstep.nodes.footstep_policy_node:main",
            "teach_node = gail_footstep.nodes.teach_node:main",
        ],
    },
)
