"""Faults in a running graph: the policy node or the mapper SIGKILLed mid-episode.

The graph of the demo (sim_node in lockstep, elevation_mapping_node, swing_controller_node,
footstep_policy_node with the shipped GAIL policy alone) on the smoke world, started node by node.
Once sets of steps flow:
1. the policy node is killed: no new set starts, the controller keeps commanding the joints
   (lockstep: the simulation goes on) and the robot stands without a fall; a new policy node
   takes over and sets flow again;
2. the mapper is killed: the policy node stops planning once its map is older than
   map_timeout_s (it says so in its log), the robot stands without a fall; a new mapper is started
   and sets flow again.

The nodes use Fast DDS's UDP transport only (FASTDDS_BUILTIN_TRANSPORTS=UDPv4). Over its
shared-memory transport a process restarted after a SIGKILL can get no samples from writers that
outlived the killed one (eProsima/Fast-DDS#5469, open for 2.14): the restarted policy node once sat
silent for 300 s in CI while the controller published /gait_status. What the test checks is the
graph's behaviour around a dead node, not that transport bug.
"""

from __future__ import annotations

import json
import os
import signal
import threading

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from rosgraph_msgs.msg import Clock

from sim_bridge import topics as T
from sim_bridge.nodes.qos import profile
from sim_bridge.nodes.spinner import Spinner
from sim_bridge.processes import wait_for

pytestmark = pytest.mark.system

SUITE, WORLD = "smoke", "smoke_updown"


class Watch:
    """Counts /joint_commands, reads the controller's completed_sets and sim_node's fall status."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fault_watch", context=self.context)
        self.lock = threading.Lock()
        self.commands, self.completed_sets, self.sim_t = 0, 0, 0.0
        self.fell: list[str] = []
        self.node.create_subscription(JointState, T.JOINT_COMMANDS.name, self._on_cmd, 100)
        self.node.create_subscription(String, T.GAIT_STATUS.name, self._on_status, profile(T.GAIT_STATUS))
        self.node.create_subscription(String, T.SIM_STATUS.name, self._on_sim, profile(T.SIM_STATUS))
        self.node.create_subscription(Clock, T.CLOCK.name, self._on_clock, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = Spinner(self.executor, name="fault_watch").start()

    def _on_cmd(self, _msg):
        with self.lock:
            self.commands += 1

    def _on_status(self, msg):
        body = json.loads(msg.data)
        with self.lock:
            self.completed_sets = max(self.completed_sets, int(body.get("completed_sets", 0)))

    def _on_sim(self, msg):
        if msg.data.startswith("fell"):
            with self.lock:
                self.fell.append(msg.data)

    def _on_clock(self, msg):
        with self.lock:
            self.sim_t = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def get(self):
        with self.lock:
            return self.commands, self.completed_sets, self.sim_t, list(self.fell)

    def wait_sim(self, dt_s: float, timeout_s: float = 240.0) -> bool:
        t_end = self.get()[2] + dt_s
        return wait_for(lambda: self.get()[2] >= t_end, timeout_s)

    def close(self):
        self.spinner.stop()
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _sigkill(node) -> None:
    os.killpg(node.proc.pid, signal.SIGKILL)  # the node's whole process group (ros2 run + python)
    node.proc.wait(30)


def test_killed_policy_or_mapper_leaves_the_robot_standing_and_a_restart_resumes(start_node, monkeypatch):
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # the nodes' environment (module docstring)
    sim_time = {"use_sim_time": True}
    mapper = lambda: start_node("elevation_map", "elevation_mapping_node", params=sim_time)  # noqa: E731
    policy = lambda: start_node(  # noqa: E731
        "gail_footstep", "footstep_policy_node", params={**sim_time, "policy": "gail", "safety": "none"}
    )
    watch = Watch()
    try:
        nodes = {"mapper": mapper(), "policy": policy()}
        controller = start_node("gail_footstep", "swing_controller_node",
                                params={**sim_time, "suite": SUITE, "world": WORLD})
        start_node("sim_bridge", "sim_node", params={
            "suite": SUITE, "world": WORLD, "lockstep": True, "real_time_factor": 0.0,
            "start_gate_topic": f"{T.CONTROLLER_READY.name}, {T.MAPPER_READY.name}"})

        def sets_flow(n_more: int, after: int, timeout_s: float = 300.0) -> bool:
            return wait_for(lambda: watch.get()[1] >= after + n_more or watch.get()[3], timeout_s)

        assert sets_flow(2, 0), f"no sets: {watch.get()}\n{nodes['policy'].output()[-2000:]}"
        for name, restart in (("policy", policy), ("mapper", mapper)):
            _sigkill(nodes[name])
            # A set running when the node died may finish (a set of four steps on stairs takes up
            # to ~10 s of sim time); after that none starts.
            assert watch.wait_sim(15.0), f"the simulation stopped after the {name} was killed: {watch.get()}"
            cmds0, sets0, _, fell = watch.get()
            assert watch.wait_sim(8.0), watch.get()
            cmds1, sets1, _, fell = watch.get()
            assert not fell, f"fell with the {name} killed: {fell}"
            assert sets1 == sets0, f"sets went on without the {name}: {sets0} -> {sets1}"
            assert cmds1 > cmds0 + 500, "the controller stopped commanding the joints"  # 100 Hz, 8 s
            if name == "mapper":
                assert "missing or stale" in nodes["policy"].output()
            nodes[name] = restart()
            assert sets_flow(1, sets1), (f"no set after the {name} was restarted: {watch.get()}\n--- the new "
                                         f"{name}:\n{nodes[name].output()[-3000:]}\n--- the controller:\n"
                                         f"{controller.output()[-3000:]}")
            assert not watch.get()[3], watch.get()
    finally:
        watch.close()
