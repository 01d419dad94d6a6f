"""What every planner node reads of the robot: the base pose (/odom) and the joints (/joint_states),
each checked (a malformed message is counted and logged by the node's Rejections, and dropped),
and the feet by forward kinematics under that pose. A mixin of the planner nodes (rclpy Node
subclasses with a `rejections` attribute). take_map checks /elevation_map the same way for them
and for the swing controller."""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState, PointCloud2

from elevation_map.conversions import MapArrays, pointcloud2_to_map

from gail_footstep import conversions as cv
from gail_footstep.closed_loop import feet_in_odom
from sim_bridge import topics as T
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import quat_to_matrix


class RobotStateInputs:
    q: np.ndarray | None = None
    """Joint positions (12,) in JOINT_NAMES order [rad]."""
    p_base: np.ndarray | None = None
    """Base position in odom [m]."""
    q_base: np.ndarray | None = None
    """Base orientation in odom, quaternion xyzw."""

    def _on_odom(self, msg: Odometry) -> None:
        pose, problem = cv.checked_odom_pose(msg)
        if pose is None:
            self.rejections.reject(T.ODOM.name, "malformed", problem)
            return
        self.p_base, self.q_base = pose

    def _take_joints(self, msg: JointState) -> bool:
        """Keeps the message's joint positions; False (counted, logged) for a malformed one."""
        q, problem = cv.joint_positions(msg)
        if q is None:
            self.rejections.reject(T.JOINT_STATES.name, "malformed", problem)
            return False
        self.q = q
        return True

    def feet_now(self) -> np.ndarray | None:
        """(4, 3) foot centres in odom, or None before the first pose and joints."""
        if self.q is None or self.p_base is None:
            return None
        return feet_in_odom(self.p_base, quat_to_matrix(self.q_base), fk_all(self.q, ANYMAL_B))


def take_map(rejections, msg: PointCloud2, frame_id: str | None = None) -> MapArrays | None:
    """/elevation_map's grid (elevation_map.conversions.pointcloud2_to_map), or None for a malformed
    message or, when frame_id is given, one in another frame: counted and logged by `rejections`
    (sim_bridge.nodes.diagnostics.Rejections), and dropped."""
    try:
        m = pointcloud2_to_map(msg)
    except ValueError as exc:
        rejections.reject(T.ELEVATION_MAP.name, "malformed", str(exc))
        return None
    if frame_id is not None and m.frame_id != frame_id:
        rejections.reject(T.ELEVATION_MAP.name, "frame_id", f"frame_id '{m.frame_id}', expected '{frame_id}'")
        return None
    return m
