"""footstep_policy_node: the learned footstep policy over ROS (thin adapter over
gail_footstep.learning.policy.FootstepPolicy), a drop-in for expert_planner_node.

Subscribes  /elevation_map (sensor_msgs/PointCloud2, organised 200 x 200), /joint_states, /odom,
            /gait_status (std_msgs/String JSON of swing_controller_node).
Publishes   /footstep_plan (geometry_msgs/PoseArray, four foot-centre targets in `odom`, LF RF LH
            RH) when closed_loop.PlanTrigger says a plan is due (a /gait_status received before
            the last plan was published never triggers: while act() computes, idle statuses
            queue up), and /planner_status (done once the
            base is past goal_x_m; the evaluation passes the expert's rule, used only to stop).
Joint mode  (the policy file says action = "joint", issue 7): instead of /footstep_plan it publishes
            /joint_commands (sensor_msgs/JointState, 12 position targets) on every /joint_states
            tick, stamped with it: a new Delta q decision at 10 Hz, linearly interpolated between
            (learning.joint_policy.JointCommander; FK -> workspace clamp -> IK -> limits). It then
            replaces swing_controller_node, which must not run. Once its /joint_states and /odom
            subscriptions are matched (DDS) it says "ready" on POLICY_READY_TOPIC (latched), the
            start gate of sim_node in `evaluate --via ros` (else the simulator free-runs, in real
            time 0, until the first command starts its lockstep). /planner_status (sets_sent = the
            decisions) at the first decision (the episode clock of `--via ros`) and at done.
Rules       no map yet, or one older than map_timeout_s against the status time -> wait (logged,
            counted); the policy's proposals go through FootstepPolicy.act and its safety layer
            (`safety`: the veto-only verifier or none) and the set is checked finite once more
            before it is published.
Trace       trace_dir (footstep mode): one set_NNNNN.npz per published set (PolicyNodeConfig.trace_dir),
            written after the plan is published; a failed write is logged once and tracing stops.
Parameters  policy, map_timeout_s, safety, goal_x_m, trace_dir (PolicyNodeConfig); frame_id, retry_s
            (PlannerNodeConfig). No world: the terrain is the map, the goal a parameter. Run with
            use_sim_time.
"""

from __future__ import annotations

import os
import time

import numpy as np
import torch
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String

from gail_footstep import conversions as cv
from gail_footstep.closed_loop import PlannerNodeConfig, PlanTrigger
from gail_footstep.learning.joint_policy import JointCommander, JointPolicy, policy_mode
from gail_footstep.learning.policy import FootstepPolicy, PolicyNodeConfig, resolve_policy_path
from gail_footstep.learning.runners.checkpoint import load_policy
from gail_footstep.nodes.qos import STATUS_QOS
from gail_footstep.nodes.robot_state import RobotStateInputs, take_map
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge.robot.model import LEG_NAMES
from sim_bridge import topics as T
from sim_bridge.nodes.start_gate import LATCHED, announce_when_matched
from sim_bridge.params import declare_config, spin_node
from sim_bridge.robot.transforms import yaw_from_quat


POLICY_READY_TOPIC = T.POLICY_READY.rel
"""Joint mode: std_msgs/String "ready ..." (latched) once the state subscriptions are matched."""


class FootstepPolicyNode(RobotStateInputs, Node):
    def __init__(self):
        super().__init__("footstep_policy_node")
        self.rejections = Rejections(self)
        # One intra-op thread: the nets are small, and the graph's other nodes share the cores
        # (torch's default of one thread per core only adds contention here).
        torch.set_num_threads(1)
        self.node_config = declare_config(self, PlannerNodeConfig)
        self.config = declare_config(self, PolicyNodeConfig)
        try:
            from ament_index_python.packages import get_package_share_directory

            share = get_package_share_directory("gail_footstep")
        except Exception:  # not installed through colcon: only paths work
            share = None
        path = resolve_policy_path(self.config.policy, share)
        payload = load_policy(path)
        self.joint = JointCommander(JointPolicy(payload)) if policy_mode(payload) == "joint" else None
        self.policy = self.joint.policy if self.joint else FootstepPolicy(payload, safety=self.config.safety)
        self.forces = np.zeros(4)
        if self.joint:
            self.pub_cmd = self.create_publisher(JointState, T.JOINT_COMMANDS.rel, T.JOINT_COMMANDS.depth)
            for i, topic in enumerate(T.CONTACT_FORCES):  # the better stack's contact flags
                self.create_subscription(WrenchStamped, topic.rel, lambda m, i=i: self._on_force(i, m), 10)
        self.goal_x = self.config.goal_x_m
        self.trigger = PlanTrigger(self.node_config.retry_s)
        self.map = None
        self.counts = {"stale_map": 0, "bad_map": 0, "non_finite": 0, "policy_error": 0}
        self.pub_plan = self.create_publisher(PoseArray, T.FOOTSTEP_PLAN.rel, T.FOOTSTEP_PLAN.depth)
        self.pub_status = self.create_publisher(String, T.PLANNER_STATUS.rel, LATCHED)
        self.create_subscription(String, T.GAIT_STATUS.rel, self._on_status, STATUS_QOS)
        subs = [self.create_subscription(Odometry, T.ODOM.rel, self._on_odom, 10),
                self.create_subscription(JointState, T.JOINT_STATES.rel, self._on_joints, 10)]
        self.create_subscription(PointCloud2, T.ELEVATION_MAP.rel, self._on_map, T.ELEVATION_MAP.depth)
        self.pub_status.publish(cv.planner_status_msg(False, 0, 0.0))
        if self.joint:  # sim_node's start gate (sim_bridge/nodes/start_gate.py)
            announce_when_matched(self, POLICY_READY_TOPIC, subs, "ready: /joint_states and /odom matched")
        self.trace_dir = self.config.trace_dir if self.joint is None else ""
        if self.trace_dir:
            os.makedirs(self.trace_dir, exist_ok=True)
        self.get_logger().info(f"footstep policy {path} ({self.policy.algo}), goal x {self.goal_x:g} m in odom"
                               + (f"; tracing every set to {self.trace_dir}" if self.trace_dir else ""))

    def _on_joints(self, msg: JointState) -> None:
        if self._take_joints(msg):
            q = self.q
            if self.joint is not None and self.p_base is not None:
                t = 1e-9 * (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                fresh = self.map is not None and t - self.map[2] <= self.config.map_timeout_s
                if not fresh:  # no decision without a map: the command is held
                    self.counts["stale_map"] += 1
                    self.get_logger().warning(f"/elevation_map: missing or stale at t = {t:.2f} s, holding "
                                              f"[{self.counts['stale_map']} ticks]", throttle_duration_sec=2.0)
                first = self.joint.decisions == 0
                q_cmd = self.joint.update(
                    t,
                    q,
                    self.map[0] if fresh else None,
                    self.map[1] if fresh else None,
                    self.p_base,
                    self.forces,
                    self.q_base,
                )
                self.pub_cmd.publish(cv.joint_command_msg(q_cmd, t))
                done = float(self.p_base[0]) >= self.goal_x
                if (first and self.joint.decisions) or (done and not self.trigger.done):  # sets_sent = decisions
                    self.trigger.done = done
                    self.pub_status.publish(cv.planner_status_msg(done, self.joint.decisions, t))

    def _on_force(self, leg: int, msg: WrenchStamped) -> None:
        force, problem = cv.contact_force(msg, LEG_NAMES[leg])
        if force is None:
            self.rejections.reject(T.CONTACT_FORCES[leg].name, "malformed", problem)
            return
        self.forces[leg] = force

    def _on_map(self, msg: PointCloud2) -> None:
        m = take_map(self.rejections, msg)
        if m is None:
            self.counts["bad_map"] += 1
            return
        self.map = (m.elevation, m.centre_xy, m.stamp_s)

    def _on_status(self, msg: String, info: dict) -> None:
        """info: the subscription's MessageInfo (rclpy passes it to a callback that needs two arguments);
        its received_timestamp tells PlanTrigger which statuses predate the last plan."""
        status, problem = cv.parse_gait_status(msg)
        if status is None:
            self.rejections.reject(T.GAIT_STATUS.name, "malformed", problem)
            return
        if self.joint is not None or self.q is None or self.p_base is None:
            return
        if not self.trigger.due(status, info.get("received_timestamp")):
            return
        t = float(status["t"])
        if self.map is None or t - self.map[2] > self.config.map_timeout_s:
            self.counts["stale_map"] += 1
            self.get_logger().warning("/elevation_map: missing or stale, waiting", throttle_duration_sec=2.0)
            return
        if float(self.p_base[0]) >= self.goal_x:
            self.trigger.done = True
        else:
            p_feet = self.feet_now()
            t0 = time.perf_counter()
            sets_before = dict(self.policy.safety.stats.sets)
            try:
                targets = self.policy.act(self.map[0], self.map[1], self.p_base, yaw_from_quat(self.q_base), p_feet)
            except Exception as exc:  # a fault in the policy or its safety layer must not end the node: hold
                self.counts["policy_error"] += 1
                self.get_logger().error(f"set {self.trigger.sent + 1}: the policy failed ({exc!r}); holding the feet "
                                        f"[{self.counts['policy_error']} sets]", throttle_duration_sec=1.0)
                targets = p_feet
            if not np.isfinite(targets).all():  # FootstepPolicy already guarantees this
                self.counts["non_finite"] += 1
                targets = p_feet
            act_s = time.perf_counter() - t0
            self.pub_plan.publish(cv.plan_msg(targets, t, self.node_config.frame_id))
            self.trigger.mark_sent(status, time.time_ns())
            if self.trace_dir:
                self._trace(t, p_feet, targets, sets_before, act_s)
            if self.trigger.sent == 1:  # the node's first plan: it is planning (later sets log at debug)
                self.get_logger().info(f"first plan sent at t = {t:.2f} s ({1e3 * act_s:.2f} ms to plan)")
            self.get_logger().debug(f"set {self.trigger.sent}: {1e3 * act_s:.2f} ms")
        self.pub_status.publish(cv.planner_status_msg(self.trigger.done, self.trigger.sent, t))

    def _trace(self, t: float, p_feet: np.ndarray, targets: np.ndarray, sets_before: dict, act_s: float) -> None:
        """One set's inputs and output to trace_dir/set_NNNNN.npz (PolicyNodeConfig.trace_dir);
        act_s: FootstepPolicy.act's wall time [s]."""
        outcome = [k for k, v in self.policy.safety.stats.sets.items() if v > sets_before.get(k, 0)]
        path = os.path.join(self.trace_dir, f"set_{self.trigger.sent:05d}.npz")
        try:
            np.savez_compressed(
                path, t=t, map_elevation=self.map[0], map_centre_xy=np.asarray(self.map[1]), map_stamp_s=self.map[2],
                p_base=self.p_base, q_base=self.q_base, q=self.q, p_feet=p_feet, targets=targets, act_s=act_s,
                safety=np.array(outcome),
            )
        except OSError as exc:
            self.get_logger().error(f"trace_dir: cannot write {path} ({exc}); tracing stops")
            self.trace_dir = ""


def main(args=None):
    return spin_node(FootstepPolicyNode, "footstep_policy_node", args)


if __name__ == "__main__":
    main()
