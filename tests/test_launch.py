"""The packages' launch files: read as the stand-in reads them, and the demo file run with the
workspace's `ros2 launch` stand-in, whose graph (nodes, their publishers, the parameters they took)
must be the one the file describes."""

from __future__ import annotations

import json
import os
import subprocess

import pytest
import rclpy
from ament_index_python.packages import get_package_share_directory
from rclpy.context import Context
from std_msgs.msg import String

from sim_bridge.launch_files import load
from sim_bridge.processes import stop_group, wait_for

LAUNCH = os.path.join(get_package_share_directory("gail_footstep"), "launch")
PARAMS = os.path.join(get_package_share_directory("gail_footstep"), "config", "graph.yaml")


def test_the_shipped_launch_files_describe_the_graphs():
    demo = load(os.path.join(LAUNCH, "demo.launch.yaml"), {"world": "w", "suite": "s"})
    assert [n.executable for n in demo] == ["sim_node", "elevation_mapping_node", "swing_controller_node",
                                            "footstep_policy_node"]
    sim, mapper, controller, policy = demo
    assert "use_sim_time" not in sim.params  # sim_node is the clock
    assert all(n.params["use_sim_time"] is True for n in (mapper, controller, policy))  # set once, in robot.launch
    assert sim.params == {"suite": "s", "world": "w", "start_gate_topic": "controller_ready,mapper_ready"}
    assert policy.params["policy"] == "gail" and policy.params["goal_x_m"] == float("inf")
    # only sim_node reads the world here: the mapper, the controller and the policy see the map
    assert not any({"suite", "world"} & set(n.params) for n in (mapper, controller, policy))
    assert all(n.param_files == (PARAMS,) for n in demo)
    expert = load(os.path.join(LAUNCH, "demo.launch.yaml"), {"world": "w", "suite": "s", "expert": "true"})
    assert [n.executable for n in expert][-1] == "expert_planner_node"  # the demonstrator reads the world
    assert expert[-1].params == {"use_sim_time": True, "suite": "s", "world": "w"}
    joint = load(os.path.join(LAUNCH, "demo.launch.yaml"), {"joint_mode": "true", "start_gate": "policy_ready"})
    assert [n.executable for n in joint] == ["sim_node", "elevation_mapping_node", "footstep_policy_node"]
    record = load(os.path.join(LAUNCH, "record.launch.yaml"), {"out": "/tmp/x"})
    assert [n.executable for n in record] == ["sim_node", "elevation_mapping_node", "swing_controller_node",
                                              "expert_planner_node", "demo_recorder"]
    assert record[0].params["start_gate_topic"] == "controller_ready,mapper_ready,recorder_ready"
    teach = load(os.path.join(LAUNCH, "teach.launch.yaml"), {"world": "w", "suite": "s", "port": "9000"})
    assert [n.executable for n in teach] == ["sim_node", "elevation_mapping_node", "swing_controller_node",
                                             "teach_node"]
    assert [n for n in teach if "suite" in n.params or "world" in n.params] == teach[:1]  # only the simulator
    assert teach[3].params["port"] == 9000 and teach[3].params["host"] == "127.0.0.1"
    robot = load(os.path.join(LAUNCH, "robot.launch.yaml"))
    assert [n.executable for n in robot] == ["elevation_mapping_node", "swing_controller_node", "footstep_policy_node"]


EXPECTED_PUBLISHERS = {
    "sim_node": ["/clock", "/joint_states", "/odom", "/scan", "/tf", "/tf_static", "/robot_description"],
    "elevation_mapping_node": ["/elevation_map", "/mapper_ready"],
    "swing_controller_node": ["/joint_commands", "/gait_status", "/footstep_markers", "/controller_ready"],
    "footstep_policy_node": ["/footstep_plan", "/planner_status"],
}


@pytest.mark.system
def test_the_standin_launches_the_demo_file_and_its_graph_is_the_files(tmp_path):
    log = open(tmp_path / "launch.log", "w")
    launcher = subprocess.Popen(
        ["ros2", "launch", "gail_footstep", "demo.launch.yaml", "suite:=smoke", "world:=smoke_updown"],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("launch_test_observer", context=context)
    statuses: list[str] = []
    node.create_subscription(String, "/gait_status", lambda m: statuses.append(m.data), 100)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def whole_log() -> str:
        with open(tmp_path / "launch.log", errors="replace") as f:
            return f.read()

    def output() -> str:
        return whole_log()[-4000:]

    try:
        def graph_up() -> bool:
            executor.spin_once(timeout_sec=0.05)
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            return set(EXPECTED_PUBLISHERS) <= names or launcher.poll() is not None

        assert wait_for(graph_up, 90.0), output()
        assert launcher.poll() is None, output()
        for executable, topics in EXPECTED_PUBLISHERS.items():
            for topic in topics:
                assert wait_for(lambda t=topic, e=executable: e in {i.node_name for i in
                                                                    node.get_publishers_info_by_topic(t)}, 30.0), (
                    executable, topic, output())
        # the graph runs: the policy's first set is accepted by the controller
        assert wait_for(lambda: (executor.spin_once(timeout_sec=0.05) or True) and any(
            json.loads(s).get("completed_sets", 0) >= 1 for s in statuses), 120.0), output()
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        rc = stop_group(launcher, grace_s=20.0)
        log.close()
    assert rc == 0, output()
    text = whole_log()
    assert text.count("process started") == 4, output()
    assert "Traceback" not in text, output()
    # every node the launcher started is gone with it
    pids = [int(line.split("pid [")[1].split("]")[0]) for line in text.splitlines() if "process started" in line]
    alive = []
    for pid in pids:
        try:
            os.kill(pid, 0)
            alive.append(pid)
        except ProcessLookupError:
            pass
    assert not alive, (alive, text)
