"""expert_planner_node: the scripted expert over ROS (thin adapter over
gail_footstep.expert.planner.ExpertPlanner, which reads the world's exact geometry: privileged).

Subscribes  /gait_status (std_msgs/String JSON of swing_controller_node), /odom (base pose in
            `odom`), /joint_states (the feet by forward kinematics under that pose).
Publishes   /footstep_plan (geometry_msgs/PoseArray, four foot-centre targets in `odom`, LF RF LH
            RH, stamped with the status's sim time): the first set when the controller first reports
            ready and idle, then the next set each time it reports a set complete
            (closed_loop.PlanTrigger; re-sent after retry_s of sim time when the controller stays
            idle, e.g. a plan lost or refused).
            /planner_status (std_msgs/String JSON {"done", "sets_sent", "t"}, transient local):
            done = the expert has no more sets (the base is past its goal in the final flat).
Parameters  suite, world, frame_id, retry_s (ExpertPlannerNodeConfig), and one per field of
            ExpertConfig, FeasibilityConfig, SteeringConfig and CrawlConfig (same names and defaults; give
            the controller the same
            crawl values). Run with use_sim_time.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gail_footstep import conversions as cv
from gail_footstep.closed_loop import ExpertPlannerNodeConfig, PlanTrigger
from gail_footstep.expert.planner import ExpertConfig, ExpertPlanner
from gail_footstep.feasibility import FeasibilityConfig
from gail_footstep.gait.steering import SteeringConfig
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.nodes.qos import STATUS_QOS
from gail_footstep.nodes.robot_state import RobotStateInputs
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge import topics as T
from sim_bridge.params import declare_config, spin_node
from sim_bridge.physics.runner import resolve_world
from sim_bridge.robot.transforms import yaw_from_quat
from sim_bridge.nodes.start_gate import LATCHED
from sim_bridge.worlds.geometry import TerrainGeometry



class ExpertPlannerNode(RobotStateInputs, Node):
    def __init__(self):
        super().__init__("expert_planner_node")
        self.rejections = Rejections(self)
        self.node_config = declare_config(self, ExpertPlannerNodeConfig)
        expert, crawl = declare_config(self, ExpertConfig), declare_config(self, CrawlConfig)
        rules, steering = declare_config(self, FeasibilityConfig), declare_config(self, SteeringConfig)
        world = resolve_world(self.node_config.suite, self.node_config.world)
        self.planner = ExpertPlanner(
            TerrainGeometry.from_spec(world), expert, crawl=crawl, rules=rules, steering=steering
        )
        self.trigger = PlanTrigger(self.node_config.retry_s)
        self.pub_plan = self.create_publisher(PoseArray, T.FOOTSTEP_PLAN.rel, T.FOOTSTEP_PLAN.depth)
        self.pub_status = self.create_publisher(String, T.PLANNER_STATUS.rel, LATCHED)
        self.create_subscription(String, T.GAIT_STATUS.rel, self._on_status, STATUS_QOS)
        self.create_subscription(Odometry, T.ODOM.rel, self._on_odom, 10)
        self.create_subscription(JointState, T.JOINT_STATES.rel, self._on_joints, 10)
        self.pub_status.publish(cv.planner_status_msg(False, 0, 0.0))
        self.get_logger().info(f"expert planner on world '{world.name}' (goal x = {self.planner.goal_x:.2f} m)")

    def _on_joints(self, msg: JointState) -> None:
        self._take_joints(msg)

    def _on_status(self, msg: String, info: dict) -> None:
        """info: the subscription's MessageInfo (rclpy passes it to a callback that needs two arguments);
        its received_timestamp tells PlanTrigger which statuses predate the last plan."""
        status, problem = cv.parse_gait_status(msg)
        if status is None:
            self.rejections.reject(T.GAIT_STATUS.name, "malformed", problem)
            return
        p_feet = self.feet_now()
        if p_feet is None or not self.trigger.due(status, info.get("received_timestamp")):
            return
        targets = self.planner.plan(p_feet, self.p_base, yaw_from_quat(self.q_base))
        t = float(status["t"])
        if targets is None:
            self.trigger.done = True
            self.get_logger().info(
                f"done at t = {t:.2f} s after {self.trigger.sent} sets (base x = {self.p_base[0]:.2f} m)"
            )
        else:
            self.pub_plan.publish(cv.plan_msg(targets, t, self.node_config.frame_id))
            self.trigger.mark_sent(status, time.time_ns())
        self.pub_status.publish(cv.planner_status_msg(self.trigger.done, self.trigger.sent, t))


def main(args=None):
    return spin_node(ExpertPlannerNode, "expert_planner_node", args)


if __name__ == "__main__":
    main()
