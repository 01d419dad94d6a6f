"""swing_controller_node: footstep plans in, joint position targets out (thin adapter over
gail_footstep.gait.controller.StepController).

Subscribes  /footstep_plan (geometry_msgs/PoseArray: four foot-centre targets in `odom`, order
            LF RF LH RH), /joint_states (sensor_msgs/JointState), /odom (nav_msgs/Odometry),
            /contact_forces/<LEG> (geometry_msgs/WrenchStamped, force.z = normal force [N]),
            /elevation_map (sensor_msgs/PointCloud2: the terrain for riser checks and swing apexes,
            a staircase fitted to it at each accepted set, closed_loop.MapTerrainSource).
Publishes   /joint_commands (sensor_msgs/JointState, 12 position targets, stamped with the tick's
            sim time), /gait_status (std_msgs/String, compact JSON, reliable, depth 100; the keys in
            gail_footstep.conversions.gait_status_msg: t, ready, phase, swing_leg, set_index, busy,
            set_complete, completed_sets, last_completed_set, touchdowns, plans_refused, events),
            /controller_ready (std_msgs/String, latched, once the state subscriptions matched),
            /footstep_markers (visualization_msgs/MarkerArray: the accepted plan's targets and
            every touchdown, for RViz and Foxglove).
Rate        one control tick per state stamp of sim_node (100 Hz of sim time, at least
            control_period_s apart), driven by message arrivals, not by a timer: the tick runs when
            /joint_states, /odom and the four contacts of one stamp are in (closed_loop.InputSync),
            so it keeps up with real_time_factor 0 and uses the state of one physics instant.
            /gait_status at every tick with events and at least every status_period_s.
Parameters  one per field of ControllerConfig, SwingConfig, CrawlConfig and SwingControllerNodeConfig
            (same names and defaults). No world: the terrain is the robot's own map. Run with
            use_sim_time.
Bad input   a malformed plan (wrong count, NaN/inf, wrong frame_id) or one arriving while a set
            runs is refused: logged (throttled, naming the field), counted in plans_refused, reported
            as a "plan_refused" event; the robot holds its stance and commands keep flowing.
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from visualization_msgs.msg import MarkerArray

from gail_footstep import conversions as cv
from gail_footstep.closed_loop import InputSync, MapTerrainSource, SwingControllerNodeConfig
from gail_footstep.gait.controller import ControllerConfig, StepController
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.gait.swing import SwingConfig
from sim_bridge.nodes.start_gate import announce_when_matched
from gail_footstep.nodes.qos import STATUS_QOS
from gail_footstep.nodes.robot_state import take_map
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge import topics as T
from sim_bridge.params import declare_config, spin_node
from sim_bridge.profiling import StageTimes
from sim_bridge.robot.model import LEG_NAMES

CONTROLLER_READY_TOPIC = T.CONTROLLER_READY.rel
"""std_msgs/String, latched: the controller's state subscriptions have matched sim_node's
publishers (nodes.ros_runner makes it sim_node's start gate in footstep mode)."""


TICK_STAGES = ("state_dds", "inputs", "compute", "command_publish")
"""swing_controller_node's stages of one tick (its profile on /diagnostics): the DDS hop of the
state message that completes the tick (sim_node's publish -> here), decoding the six state
inputs, StepController.update, and building and publishing the command (the status and markers,
which follow it, are not timed)."""


class SwingControllerNode(Node):
    def __init__(self):
        super().__init__("swing_controller_node")
        self.node_config = declare_config(self, SwingControllerNodeConfig)
        controller, swing, crawl = (declare_config(self, c) for c in (ControllerConfig, SwingConfig, CrawlConfig))
        nc = self.node_config
        self.ctrl = StepController(controller, swing, crawl)
        self.terrain = MapTerrainSource(nc.map_timeout_s)
        self.t_tick = 0.0
        self.sync = InputSync(nc.control_period_s, nc.max_input_skew_s)
        self.q = None
        self.p_base = self.q_base = None
        self.forces = np.zeros(len(LEG_NAMES))
        self.pending_events: list[dict] = []
        self.plans_refused = 0
        self.bad_joint_states = 0
        self.t_last_status = -np.inf
        self.rejections = Rejections(self, log_throttle_s=nc.log_throttle_s)
        self.profile = StageTimes(TICK_STAGES)  # the lockstep tick profile (docs/BENCHMARKS.md), on /diagnostics
        self.rejections.profile = self.profile

        self.pub_cmd = self.create_publisher(JointState, T.JOINT_COMMANDS.rel, T.JOINT_COMMANDS.depth)
        self.pub_status = self.create_publisher(cv.String, T.GAIT_STATUS.rel, STATUS_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, T.FOOTSTEP_MARKERS.rel, T.FOOTSTEP_MARKERS.depth)
        self.touchdowns_drawn = 0
        self.create_subscription(PoseArray, T.FOOTSTEP_PLAN.rel, self._on_plan, T.FOOTSTEP_PLAN.depth)
        self.create_subscription(PointCloud2, T.ELEVATION_MAP.rel, self._on_map, T.ELEVATION_MAP.depth)
        # Two-argument callbacks: rclpy then passes each message's MessageInfo (its DDS timestamps).
        state_subs = [
            self.create_subscription(JointState, T.JOINT_STATES.rel, lambda m, info: self._on_joints(m, info), 10),
            self.create_subscription(Odometry, T.ODOM.rel, lambda m, info: self._on_odom(m, info), 10),
        ]
        for i, topic in enumerate(T.CONTACT_FORCES):
            state_subs.append(self.create_subscription(
                WrenchStamped, topic.rel, lambda m, info, i=i: self._on_contact(i, m, info), 10))
        # sim_node's start gate (sim_bridge/nodes/start_gate.py): once every state subscription has matched.
        announce_when_matched(self, CONTROLLER_READY_TOPIC, state_subs,
                              "ready: /joint_states, /odom and /contact_forces/* matched")
        self.get_logger().info(
            f"swing controller: a tick per state stamp (>= {nc.control_period_s} s of sim time), plans in "
            f"'{nc.frame_id}', terrain: /elevation_map fitted at each set; /gait_status JSON at events and every "
            f"{nc.status_period_s} s"
        )

    # ------------------------------------------------------------------ inputs
    def _on_plan(self, msg: PoseArray) -> None:
        targets, problem = cv.plan_to_array(msg, self.node_config.frame_id)
        if targets is None:
            self.rejections.counts[f"{T.FOOTSTEP_PLAN.name}: malformed"] += 1
        if targets is not None:
            if not self.ctrl.busy and self.ctrl.p_world_stance is not None:
                self.ctrl.height_fn, miss = self.terrain.height_fn(self.ctrl.p_world_stance, self.t_tick)
                if miss:
                    self.get_logger().warning(
                        f"/elevation_map: {miss.replace('_', ' ')} at t = {self.t_tick:.2f} s: this set runs without "
                        f"terrain (swing apexes over start and target only) [{self.terrain.misses[miss]} sets]",
                        throttle_duration_sec=self.node_config.log_throttle_s)
            ok, problem = self.ctrl.set_plan(targets)
            if ok:
                self.get_logger().info(f"/footstep_plan: set {self.ctrl.plan_index} accepted")
                t = cv.stamp_to_s(msg.header.stamp)
                self.pub_markers.publish(cv.footstep_markers(targets, list(range(len(LEG_NAMES))), t, "plan", 0,
                                                             self.node_config.frame_id, hollow=True))
                return
        self.plans_refused += 1
        self.pending_events.append({"event": "plan_refused", "reason": problem})
        self.get_logger().warning(
            f"/footstep_plan: refused ({problem}); holding the stance [{self.plans_refused} refused so far]",
            throttle_duration_sec=self.node_config.log_throttle_s,
        )

    def _on_map(self, msg: PointCloud2) -> None:
        m = take_map(self.rejections, msg, self.node_config.frame_id)
        if m is None:
            return
        self.terrain.update(m.elevation, m.centre_xy, m.resolution_m, m.stamp_s)

    def _on_joints(self, msg: JointState, info: dict | None = None) -> None:
        t0 = time.perf_counter()
        q, problem = cv.joint_positions(msg)
        if q is None:
            self.bad_joint_states += 1
            self.rejections.reject(T.JOINT_STATES.name, "malformed", problem)
            return
        self.q = q
        self._input_done("joints", msg, info, t0)

    def _on_odom(self, msg: Odometry, info: dict | None = None) -> None:
        t0 = time.perf_counter()
        pose, problem = cv.checked_odom_pose(msg, self.node_config.frame_id)
        if pose is None:
            self.rejections.reject(T.ODOM.name, "malformed", problem)
            return
        self.p_base, self.q_base = pose
        self._input_done("odom", msg, info, t0)

    def _on_contact(self, leg: int, msg: WrenchStamped, info: dict | None = None) -> None:
        t0 = time.perf_counter()
        force, problem = cv.contact_force(msg, LEG_NAMES[leg])
        if force is None:
            self.rejections.reject(T.CONTACT_FORCES[leg].name, "malformed", problem)
            return
        self.forces[leg] = force
        self._input_done(leg, msg, info, t0)

    def _input_done(self, key, msg, info: dict | None, t0: float) -> None:
        """One state input decoded (since t0, perf_counter): the tick when it completes a stamp;
        the input that completes it gives the state's DDS hop (sim_node's publish -> here)."""
        self.profile.add("inputs", time.perf_counter() - t0)
        t_ns = self.sync.update(key, _ns(msg.header.stamp))
        if t_ns is not None and info:
            sent, received = info.get("source_timestamp") or 0, info.get("received_timestamp") or 0
            if 0 < sent <= received:
                self.profile.add("state_dds", 1e-9 * (received - sent))
        self._maybe_tick(t_ns)

    # ------------------------------------------------------------------ the tick
    def _maybe_tick(self, t_ns: int | None) -> None:
        if t_ns is None:
            return
        t = self.t_tick = 1e-9 * t_ns
        t0 = time.perf_counter()
        q_cmd, events = self.ctrl.update(t, self.q, self.p_base, self.q_base, self.forces.copy())
        t1 = time.perf_counter()
        self.pub_cmd.publish(cv.joint_command_msg(q_cmd, t))
        self.profile.add("compute", t1 - t0)
        self.profile.add("command_publish", time.perf_counter() - t1)
        events = self.pending_events + list(events)
        self.pending_events = []
        for ev in events:
            if ev["event"] == "touchdown":
                self.pub_markers.publish(cv.footstep_markers(
                    [ev["p_world_foot"]], [LEG_NAMES.index(ev["leg"])], t, "touchdowns", self.touchdowns_drawn,
                    self.node_config.frame_id))
                self.touchdowns_drawn += 1
            elif ev["event"] == "set_complete":
                self.get_logger().info(f"set {ev['set']} complete at t = {ev['t']:.2f} s")
            elif ev["event"] == "survey":
                self.get_logger().info(
                    f"start-up survey: trunk {ev['pitch_rad']:.2f} rad nose-down and back over "
                    f"{self.ctrl.config.survey_duration_s:.1f} s; plans wait until it ends")
            elif ev["event"] == "survey_done":
                self.get_logger().info(f"start-up survey done at t = {ev['t']:.2f} s: ready for plans")
        if events or t - self.t_last_status >= self.node_config.status_period_s:
            self.t_last_status = t
            status = cv.gait_status_msg(
                self.ctrl.status(), t, self.ctrl.p_world_stance is not None, events, self.plans_refused
            )
            self.pub_status.publish(status)
        self.profile.tick()


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def main(args=None):
    return spin_node(SwingControllerNode, "swing_controller_node", args)


if __name__ == "__main__":
    main()
