"""Messages <-> arrays for gail_footstep's nodes (adapter side: the only core-facing module here that
imports *_msgs; the gait/expert/evaluation cores never do).

/footstep_plan  geometry_msgs/PoseArray: four foot-sphere-centre targets in `odom`, order LF RF LH RH
                (positions only; orientations are ignored and published as identity).
/gait_status    std_msgs/String carrying one compact JSON object (see `gait_status_msg`).
/planner_status std_msgs/String carrying JSON {"done": bool, "sets_sent": int, "t": float}.

Every parser returns (value, "") or (None, problem) where the problem names the field, so a node
can log it, count it and keep running.
"""

from __future__ import annotations

import json

import numpy as np
from geometry_msgs.msg import Pose, PoseArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gail_footstep.gait.status import gait_status_json
from sim_bridge.conversions import merge_joint_command, stamp
from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES, NUM_LEGS

__all__ = [
    "stamp",
    "stamp_to_s",
    "plan_to_array",
    "plan_msg",
    "joint_positions",
    "odom_pose",
    "joint_command_msg",
    "gait_status_msg",
    "parse_gait_status",
    "planner_status_msg",
    "parse_planner_status",
]


def stamp_to_s(t) -> float:
    """builtin_interfaces/Time -> seconds."""
    return float(t.sec) + 1e-9 * float(t.nanosec)


def plan_to_array(msg: PoseArray, frame_id: str = "odom") -> tuple[np.ndarray | None, str]:
    """A /footstep_plan -> p_odom_targets (4, 3), or (None, problem naming the field).

    Refused: header.frame_id other than `frame_id`, a count other than 4, any non-finite coordinate.
    """
    if msg.header.frame_id != frame_id:
        return None, f"header.frame_id is '{msg.header.frame_id}', expected '{frame_id}'"
    if len(msg.poses) != NUM_LEGS:
        return None, f"poses has {len(msg.poses)} entries, expected {NUM_LEGS} (LF RF LH RH)"
    p = np.array([[pose.position.x, pose.position.y, pose.position.z] for pose in msg.poses], dtype=float)
    bad = np.argwhere(~np.isfinite(p))
    if bad.size:
        i, k = int(bad[0][0]), int(bad[0][1])
        return None, f"poses[{i}].position.{'xyz'[k]} ({LEG_NAMES[i]}) is {p[i, k]}"
    return p, ""


def plan_msg(p_odom_targets: np.ndarray, t_s: float, frame_id: str = "odom") -> PoseArray:
    """p_odom_targets (4, 3) -> PoseArray stamped t_s (sim time) in `frame_id`."""
    msg = PoseArray()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp(t_s)
    for p in np.asarray(p_odom_targets, dtype=float).reshape(-1, 3):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = float(p[0]), float(p[1]), float(p[2])
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def joint_positions(msg) -> tuple[np.ndarray | None, str]:
    """sensor_msgs/JointState -> q (12,) in JOINT_NAMES order, or (None, problem). All 12 joints must
    be named (any order); sim_bridge.conversions.merge_joint_command does the name checks."""
    if len(msg.name) != len(JOINT_NAMES):
        return None, f"name has {len(msg.name)} entries, expected {len(JOINT_NAMES)}"
    return merge_joint_command(msg.name, msg.position, np.zeros(len(JOINT_NAMES)))


def odom_pose(msg) -> tuple[np.ndarray, np.ndarray]:
    """nav_msgs/Odometry -> (p_odom_base (3,), q_odom_base xyzw (4,))."""
    pos, ori = msg.pose.pose.position, msg.pose.pose.orientation
    return np.array([pos.x, pos.y, pos.z]), np.array([ori.x, ori.y, ori.z, ori.w])


def checked_odom_pose(msg, frame_id: str = "odom") -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
    """odom_pose, or (None, problem) when the frame is another than frame_id, a coordinate is not
    finite, or the orientation is not a unit quaternion (| |q| - 1 | > 0.01)."""
    if msg.header.frame_id != frame_id:
        return None, f"header.frame_id '{msg.header.frame_id}', expected '{frame_id}'"
    p, q = odom_pose(msg)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        return None, "non-finite pose.pose"
    if abs(float(np.linalg.norm(q)) - 1.0) > 0.01:
        return None, f"pose.pose.orientation not a unit quaternion (norm {float(np.linalg.norm(q)):.3g})"
    return (p, q), ""


def contact_force(msg, leg_name: str) -> tuple[float | None, str]:
    """geometry_msgs/WrenchStamped of /contact_forces/<leg> -> the normal force [N], or (None,
    problem) when the frame is not <leg>_FOOT or the force is not finite."""
    if msg.header.frame_id != f"{leg_name}_FOOT":
        return None, f"header.frame_id '{msg.header.frame_id}', expected '{leg_name}_FOOT'"
    f = float(msg.wrench.force.z)
    if not np.isfinite(f):
        return None, "non-finite wrench.force.z"
    return f, ""


def joint_command_msg(q: np.ndarray, t_s: float):
    """Joint position targets (12,) -> sensor_msgs/JointState named JOINT_NAMES, stamped t_s."""
    msg = JointState()
    msg.header.stamp = stamp(t_s)
    msg.name = list(JOINT_NAMES)
    msg.position = [float(v) for v in q]
    return msg


def gait_status_msg(status: dict, t_s: float, ready: bool, events: list[dict], plans_refused: int) -> String:
    """The /gait_status message: gail_footstep.gait.status.gait_status_body (its keys are documented
    there) as compact JSON in a std_msgs/String."""
    return String(data=gait_status_json(status, t_s, ready, events, plans_refused))


_STATUS_KEYS = ("t", "ready", "phase", "busy", "completed_sets", "events")


def parse_gait_status(msg: String) -> tuple[dict | None, str]:
    """/gait_status -> the JSON dict, or (None, problem)."""
    try:
        body = json.loads(msg.data)
    except ValueError as exc:
        return None, f"data is not JSON ({exc})"
    if not isinstance(body, dict):
        return None, "data is not a JSON object"
    missing = [k for k in _STATUS_KEYS if k not in body]
    if missing:
        return None, f"data lacks keys {missing}"
    return body, ""


def planner_status_msg(done: bool, sets_sent: int, t_s: float) -> String:
    return String(data=json.dumps({"done": bool(done), "sets_sent": int(sets_sent), "t": round(float(t_s), 6)}))


def parse_planner_status(msg: String) -> dict | None:
    try:
        body = json.loads(msg.data)
    except ValueError:
        return None
    return body if isinstance(body, dict) and "done" in body else None


LEG_COLOURS_RGB = ((0.9, 0.2, 0.2), (0.2, 0.7, 0.2), (0.2, 0.4, 0.9), (0.9, 0.7, 0.1))
"""Marker colour per leg, LF RF LH RH (the RViz and Foxglove layouts' legend)."""
FOOT_MARKER_DIAMETER_M = 0.05
"""Diameter of the footstep spheres (the foot sphere's size) [m]."""


def footstep_markers(p_odom: np.ndarray, legs: list[int], t_s: float, ns: str, first_id: int,
                     frame_id: str = "odom", hollow: bool = False):
    """visualization_msgs/MarkerArray: one sphere per foot position p_odom (N, 3) of leg legs[i],
    coloured by leg; ids first_id, first_id + 1, ... in namespace `ns` (the plan's ns keeps ids 0-3
    and so replaces the previous plan; touchdowns accumulate). hollow: half transparent."""
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    for i, (p, leg) in enumerate(zip(np.asarray(p_odom, dtype=float), legs)):
        m = Marker()
        m.header.stamp = stamp(t_s)
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = ns, first_id + i, Marker.SPHERE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = FOOT_MARKER_DIAMETER_M
        m.color.r, m.color.g, m.color.b = LEG_COLOURS_RGB[leg]
        m.color.a = 0.4 if hollow else 1.0
        out.markers.append(m)
    return out
