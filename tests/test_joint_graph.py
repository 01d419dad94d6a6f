"""System test (issue 7): a joint-mode policy through the ROS graph, `gail-footstep evaluate --via ros`.

The policy file says action = "joint", so the graph is sim_node (lockstep), elevation_mapping_node
and footstep_policy_node only (no swing_controller_node): the policy node alone publishes
/joint_commands, one per /joint_states tick, with a new Delta q decision every 100 ms. A tiny BC
joint policy is trained here on a hand-made set (the nominal stance, Delta q ~ 0): it should hold
the robot up. Checks, from an observer node in this process and the JSON: the only publisher of
/joint_commands is footstep_policy_node and no controller is in the graph; a command for (nearly)
every state tick; the command changes at the decisions (~10 Hz), not in between; the robot did
not fall over the episode; the record carries the jerk and drift figures.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from gail_footstep.cli import main as cli_main
from gail_footstep.learning.observation import ViewConfig
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.nodes.spinner import Spinner

pytestmark = pytest.mark.system
SUITE = """\
suite: flat_step
description: a flat start and one low step for the joint-mode graph test
worlds:
  - name: flat_step
    width: 1.5
    seed: 0
    segments:
      - flat: 2.0
      - stairs: {steps: 1, rise: 0.1, tread: 0.3}
      - flat: 1.0
    start: {x: 1.0, y: 0.0, yaw: 0.0}
"""
SIM_S = 4.0


class Observer:
    """Keeps the /joint_commands (stamp, positions) and who publishes them (graph queries)."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("joint_graph_observer", context=self.context)
        self.commands: list[tuple[float, np.ndarray]] = []
        self.publishers: set[str] = set()
        self.nodes: set[str] = set()
        # 20 s of commands: an observer starved by a loaded machine takes them late instead of
        # losing them (depth 100 lost 3 of 454 with three test suites on 2 cores).
        self.node.create_subscription(JointState, "/joint_commands", self._on_cmd, 2000)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.spinner = Spinner(self.executor, name="joint_graph_observer").start()
        self.worker = threading.Thread(target=self._poll, daemon=True)
        self.worker.start()

    def _on_cmd(self, msg):
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.commands.append((t, np.array(msg.position)))

    def _poll(self):
        while not self.stop.wait(0.5):
            self.nodes |= set(self.node.get_node_names())
            found = {i.node_name for i in self.node.get_publishers_info_by_topic("/joint_commands")}
            self.publishers |= found - {"_NODE_NAME_UNKNOWN_"}  # an endpoint seen before its node's name

    def close(self):
        self.stop.set()
        self.worker.join(5.0)
        assert self.spinner.stop(), "the spin thread did not stop"
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _standing_demos(path, n=48, seed=0):
    """Joint pairs of a robot standing in the nominal stance: stack = 4 x q_nominal (+ 5 mrad
    noise), Delta q = N(0, 2 mrad) per joint, flat (zero) maps."""
    rng = np.random.default_rng(seed)
    q = np.tile(ANYMAL_B.nominal_joint_positions(), 4) + 0.005 * rng.standard_normal((n, 48))
    np.savez(path, view_map=np.zeros((n, *ViewConfig().map_shape), np.float32), view_feet=q.astype(np.float32),
             action=(0.002 * rng.standard_normal((n, 12))).astype(np.float32), episode=np.arange(n) // 12)


def test_joint_policy_through_the_graph_without_the_controller(tmp_path):
    wall0 = time.perf_counter()
    _standing_demos(tmp_path / "demos.npz")
    run = tmp_path / "run"
    assert cli_main(["train", "--bags", str(tmp_path / "demos.npz"), "--action", "joint", "--algo", "bc",
                     "--out", str(run), "--bc-epochs", "2", "--no-tensorboard", "--seed", "0"]) == 0
    suite = tmp_path / "flat_step.yaml"
    suite.write_text(SUITE)
    out = tmp_path / "eval.json"
    observer = Observer()
    try:
        assert cli_main(["evaluate", "--suite", str(suite), "--policy", str(run / "policy.pt"), "--via", "ros",
                         "--max-sim-time", str(SIM_S), "--json", str(out)]) == 0
    finally:
        observer.close()
    wall = time.perf_counter() - wall0
    result = json.loads(out.read_text())
    [rec] = result["worlds"]
    t_cmd = np.array([t for t, _ in observer.commands])
    print(f"{rec}\nwall {wall:.1f} s; {len(t_cmd)} commands, "
          f"publishers {observer.publishers}, nodes {sorted(observer.nodes)}")

    # The graph: the policy node is the only commander; the controller never ran.
    assert observer.publishers == {"footstep_policy_node"}
    assert "swing_controller_node" not in observer.nodes and "footstep_policy_node" in observer.nodes
    # One command per state tick (lockstep), stamped with the state it answers: every 10 ms stamp
    # once, no gap, from the first command this observer received (its DDS match can come some
    # tenths of a second into the episode on a loaded machine: CI saw the first at 0.54 s of 4.08)
    # to the end, over most of the SIM_S seconds.
    assert SIM_S <= rec["sim_time_s"] <= SIM_S + 1.0
    assert t_cmd[-1] - t_cmd[0] >= 0.6 * rec["sim_time_s"], (t_cmd[0], t_cmd[-1])
    np.testing.assert_allclose(np.diff(t_cmd), 0.01, atol=1e-6)
    # Decisions at 10 Hz: after the first map + decision the command moves toward each new target
    # over the 10 ticks of 100 ms, at most max_abs_delta_rad per decision; all finite.
    q = np.stack([c for _, c in observer.commands])
    assert np.isfinite(q).all()
    steps = np.abs(np.diff(q, axis=0)).max(axis=1)
    assert (steps > 1e-9).sum() >= 0.5 * (len(t_cmd) - 100)  # moving ticks after the first s
    assert steps.max() < 0.5 / 10 + 1e-6  # at most max_abs_delta_rad per decision, spread over its 10 ticks
    # It stands: no fall, no stall, no traversal in 4 s; the smoothness and drift figures are there.
    assert not rec["fell"] and not rec["stalled"] and not rec["traversed"]
    assert rec["joint_jerk_rms_rad_s3"] is not None and rec["joint_jerk_rms_rad_s3"] > 0.0
    assert rec["lateral_drift_m"] is not None and rec["lateral_drift_m"] < 0.05
    assert abs(rec["forward_progress_m"]) < 0.1 and rec["lateral_drift_m_per_m"] is not None
    assert {"joint_jerk_rms_rad_s3_median", "lateral_drift_m_per_m_median"} <= set(result["summary"])
    assert result["via"] == "ros"
