"""System test: the robot climbs a 3-step staircase through the ROS graph (sim_node,
elevation_mapping_node, swing_controller_node, expert_planner_node as processes, on sim time), with
malformed plans injected on /footstep_plan; `--via ros` and `--via inproc` agree on the outcome.

One world, one run of each (the machine is small): an up-only world of 3 steps (0.15 / 0.30 m), the
robot starting 0.15 m before the first riser; about 80 s of sim time.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from geometry_msgs.msg import PoseArray

from gail_footstep import conversions as cv
from gail_footstep.evaluation.inproc import EpisodeConfig, run_episode_inproc
from gail_footstep.nodes.ros_runner import RosEpisodeConfig, run_episode_ros
from sim_bridge.worlds.spec import load_suite
from sim_bridge.nodes.spinner import Spinner

pytestmark = pytest.mark.system

SUITE = """\
suite: up3
description: one 3-step up-only world for the gait-graph system test
worlds:
  - name: up3
    width: 1.5
    seed: 0
    segments:
      - flat: 1.6
      - stairs: {steps: 3, rise: 0.15, tread: 0.3}
      - flat: 1.1
    start: {x: 1.0, y: 0.0, yaw: 0.0}
"""


class Saboteur:
    """Publishes malformed plans (wrong count, NaN, wrong frame) and counts /joint_commands."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("plan_saboteur", context=self.context)
        self.pub = self.node.create_publisher(PoseArray, "/footstep_plan", 10)
        self.commands = 0
        self.node.create_subscription(JointState, "/joint_commands", self._on_cmd, 50)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.sent = 0
        self.spinner = Spinner(self.executor, name="plan_saboteur").start()
        self.worker = threading.Thread(target=self._run, daemon=True)
        self.worker.start()

    def _on_cmd(self, _msg):
        self.commands += 1

    def _run(self):
        bad = [lambda m: m.poses.pop(), lambda m: setattr(m.poses[0].position, "z", math.nan),
               lambda m: setattr(m.header, "frame_id", "base")]
        k = 0
        while not self.stop.wait(1.5):
            if self.commands == 0:
                continue  # the graph is not up yet
            msg = cv.plan_msg([[1.5, 0.25, 0.03], [1.5, -0.25, 0.03], [0.6, 0.25, 0.03], [0.6, -0.25, 0.03]], 0.0)
            bad[k % 3](msg)
            self.pub.publish(msg)
            self.sent += 1
            k += 1
            if k >= 6:
                break

    def close(self):
        self.stop.set()
        self.worker.join(5.0)
        assert self.spinner.stop(), "the spin thread did not stop"
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def test_climbs_three_steps_through_the_graph_like_inproc(tmp_path):
    suite = tmp_path / "up3.yaml"
    suite.write_text(SUITE)
    world = load_suite(suite).world("up3")
    logs = tmp_path / "logs"
    logs.mkdir()
    saboteur = Saboteur()
    wall0 = time.perf_counter()
    try:
        rec, mon = run_episode_ros(str(suite), "up3", RosEpisodeConfig(max_sim_time_s=150.0, log_dir=str(logs)))
    finally:
        saboteur.close()
    wall_ros = time.perf_counter() - wall0
    print(f"ros: {rec}\nwall {wall_ros:.1f} s, {saboteur.commands} commands seen, {saboteur.sent} bad plans sent")
    controller_log = "".join(p.read_text() for p in logs.glob("swing_controller_node_*.log"))
    assert rec["ascended"] and not rec["fell"], (rec, controller_log[-3000:])
    assert rec["touchdowns"] >= 12 and rec["min_edge_distance_m"] >= 0.03
    # The malformed plans were refused by name and the commands kept flowing (~100 per sim second).
    assert saboteur.sent >= 3
    assert "/footstep_plan: refused" in controller_log
    assert saboteur.commands >= 0.8 * 100.0 * rec["sim_time_s"]

    inproc, _ = run_episode_inproc(world, EpisodeConfig(max_sim_time_s=150.0))
    print(f"inproc: {inproc}")
    for key in ("traversed", "ascended", "descended", "fell"):
        assert rec[key] == inproc[key], key


@pytest.mark.system
def test_graph_benchmark_profiles_every_stage_of_a_lockstep_tick():
    """gail-footstep bench --only graph: the graph's sim-time rate beside the physics alone and the
    in-process ceiling, and each node's per-tick stage times from its /diagnostics profile (a stage
    missing means a node stopped reporting it)."""
    from gail_footstep.commands.bench_graph import bench_graph
    from gail_footstep.evaluation.inproc import TICK_STAGES as INPROC_STAGES
    from gail_footstep.nodes.swing_controller_node import TICK_STAGES as CONTROLLER_STAGES
    from sim_bridge.nodes.sim_node import TICK_STAGES as SIM_STAGES

    figures = bench_graph(sim_seconds=8.0)
    expected = {f"tick_sim_node_{s}_ms" for s in SIM_STAGES} | {
        f"tick_swing_controller_node_{s}_ms" for s in CONTROLLER_STAGES}
    assert expected <= set(figures), sorted(expected - set(figures))
    assert 0.0 < figures["graph_rtf"] and 0.0 < figures["graph_physics_rtf"]
    assert figures["graph_rtf_ratio"] == pytest.approx(figures["graph_rtf"] / figures["graph_physics_rtf"])
    assert figures["tick_wall_ms"] == pytest.approx(10.0 / figures["graph_rtf"])
    # the in-process ceiling: every stage timed; it leaves out the planner, the laser and the monitor,
    # so it is above the whole in-process episode's rate
    assert {f"inproc_{s}_ms" for s in INPROC_STAGES} <= set(figures)
    assert all(figures[f"inproc_{s}_ms"] > 0.0 for s in INPROC_STAGES)
    assert figures["graph_ceiling_rtf"] > figures["graph_inproc_rtf"] > 0.0
    # the physics steps of a tick and the controller's compute take time; the DDS hops are timed
    assert figures["tick_sim_node_physics_ms"] > 0.0 and figures["tick_swing_controller_node_compute_ms"] > 0.0
    assert figures["tick_sim_node_command_dds_ms"] > 0.0 and figures["tick_swing_controller_node_state_dds_ms"] > 0.0
