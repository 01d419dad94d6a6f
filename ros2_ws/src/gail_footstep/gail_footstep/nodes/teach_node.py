"""teach_node: a person plans the footsteps on a web page (thin adapter over
gail_footstep.teach.session.TeachSession and gail_footstep.teach.web.TeachServer), a drop-in for
the planners of demo.launch.yaml.

Subscribes  /elevation_map (sensor_msgs/PointCloud2), /odom, /joint_states (the feet by forward
            kinematics under the base pose), /gait_status (std_msgs/String JSON of
            swing_controller_node: ready, busy, completed sets, touchdowns).
Publishes   /footstep_plan (geometry_msgs/PoseArray, four foot-centre targets in `odom`, LF RF LH
            RH, stamped with the controller's latest sim time) when the person presses Step and
            the safety verifier passes the set (a refused set is never sent);
            /planner_status (std_msgs/String JSON {"done", "sets_sent", "t"}, latched): done when
            the person ends the episode, with "abandoned": true when they reset the world (the
            `gail-footstep teach` runner then restarts the graph for a new episode);
            /teach_events (std_msgs/String JSON, latched, recorded): {"event": "undo_set", "set": k,
            "t"} when the person takes set k back (the dataset then leaves its pair out).
Serves      the teaching page at http://host:port/ (TeachServer; the URL is logged at start).
Parameters  host, port, token, period_s (WebConfig: a host off loopback needs a token), frame_id
            (TeachNodeConfig); the checks are the safety verifier's defaults (TeachConfig). No
            world: the terrain is the map. Run with use_sim_time.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String

from gail_footstep import conversions as cv
from gail_footstep.nodes.qos import STATUS_QOS
from gail_footstep.nodes.robot_state import RobotStateInputs, take_map
from gail_footstep.teach.session import TeachSession
from gail_footstep.teach.web import TeachServer, WebConfig
from sim_bridge import topics as T
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge.nodes.qos import profile
from sim_bridge.nodes.start_gate import LATCHED
from sim_bridge.params import declare_config, spin_node
from sim_bridge.robot.transforms import yaw_from_quat


@dataclass(frozen=True)
class TeachNodeConfig:
    """What teach_node adds to the page's WebConfig."""

    frame_id: str = "odom"
    """Frame of the published /footstep_plan [-]."""

    def __post_init__(self) -> None:
        if not self.frame_id:
            raise ValueError("frame_id: must not be empty")


class TeachNode(RobotStateInputs, Node):
    def __init__(self):
        super().__init__("teach_node")
        self.rejections = Rejections(self)
        self.node_config = declare_config(self, TeachNodeConfig)
        web_config = declare_config(self, WebConfig)
        self.session = TeachSession()
        self.lock = threading.Lock()
        self.done = False
        self.pub_plan = self.create_publisher(PoseArray, T.FOOTSTEP_PLAN.rel, T.FOOTSTEP_PLAN.depth)
        self.pub_status = self.create_publisher(String, T.PLANNER_STATUS.rel, LATCHED)
        self.pub_events = self.create_publisher(String, T.TEACH_EVENTS.rel, profile(T.TEACH_EVENTS))
        self.create_subscription(String, T.GAIT_STATUS.rel, self._on_status, STATUS_QOS)
        self.create_subscription(Odometry, T.ODOM.rel, self._on_odom, 10)
        self.create_subscription(JointState, T.JOINT_STATES.rel, self._on_joints, 10)
        self.create_subscription(PointCloud2, T.ELEVATION_MAP.rel, self._on_map, T.ELEVATION_MAP.depth)
        self.pub_status.publish(cv.planner_status_msg(False, 0, 0.0))
        self.server = TeachServer(self.session, self.lock, web_config, self._send, self._command,
                                  log=lambda m: self.get_logger().info(m))
        url = self.server.start()  # OSError (port taken): spin_node's one FATAL line
        self.get_logger().info(f"teaching page at {url} (pick each leg's foothold, then Step)")

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()

    # ------------------------------------------------------------------ inputs
    def _on_joints(self, msg: JointState) -> None:
        feet = self.feet_now() if self._take_joints(msg) else None
        if feet is not None:
            with self.lock:
                self.session.update_robot(self.p_base, yaw_from_quat(self.q_base), feet)

    def _on_map(self, msg: PointCloud2) -> None:
        m = take_map(self.rejections, msg)
        if m is None:
            return
        with self.lock:
            self.session.update_map(m.elevation, m.centre_xy, m.stamp_s, m.resolution_m)

    def _on_status(self, msg: String) -> None:
        status, problem = cv.parse_gait_status(msg)
        if status is None:
            self.rejections.reject(T.GAIT_STATUS.name, "malformed", problem)
            return
        try:
            with self.lock:
                self.session.update_status(status, self.feet_now())
        except (TypeError, ValueError, KeyError, IndexError, AttributeError) as exc:  # e.g. "t": "soon"
            self.rejections.reject(T.GAIT_STATUS.name, "malformed", f"{type(exc).__name__}: {exc}")

    # ------------------------------------------------------------------ the page's actions (server thread)
    def _send(self, targets: np.ndarray) -> None:
        with self.lock:
            t, sent = self.session.t, len(self.session.sent)
        self.pub_plan.publish(cv.plan_msg(targets, t, self.node_config.frame_id))
        self.pub_status.publish(cv.planner_status_msg(self.done, sent, t))

    def _command(self, name: str, **fields) -> None:
        with self.lock:
            t, sent = self.session.t, len(self.session.sent)
        if name == "undo_set":
            self.pub_events.publish(String(data=json.dumps({"event": "undo_set", "set": int(fields["set"]),
                                                            "t": round(t, 6)})))
            self.get_logger().info(f"set {fields['set']} taken back by the person at t = {t:.2f} s")
            return
        self.done = True
        body = json.loads(cv.planner_status_msg(True, sent, t).data)
        if name == "reset":
            body["abandoned"] = True
        self.pub_status.publish(String(data=json.dumps(body)))
        self.get_logger().info(f"episode {'abandoned (reset world)' if name == 'reset' else 'ended'} by the person "
                               f"at t = {t:.2f} s after {sent} sets")


def main(args=None):
    return spin_node(TeachNode, "teach_node", args)


if __name__ == "__main__":
    main()
