"""Messages <-> arrays for sim_bridge's node (adapter side: the only module here using *_msgs).

Message objects are built once and refilled per publish (cheaper than constructing them anew).
"""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState, LaserScan

from sim_bridge.robot.model import JOINT_NAMES

_JOINT_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}


LASER_FRAME = "laser"
"""frame_id of /scan: the laser link of the robot model (base -> laser is model.T_base_laser)."""


def stamp(t_s: float) -> Time:
    """Sim time [s] -> builtin_interfaces/Time."""
    sec = int(math.floor(t_s))
    return Time(sec=sec, nanosec=min(int(round((t_s - sec) * 1e9)), 999_999_999))


def merge_joint_command(names, positions, held: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Position targets from a JointState command, over the held targets (12,).

    A command may name any subset of JOINT_NAMES. Returns (new targets, "") or (None, problem) when
    the whole message must be dropped: no names, lengths differ, unknown or repeated names, or a
    non-finite position.
    """
    if len(names) == 0:
        return None, "no joint names"
    if len(positions) != len(names):
        return None, f"{len(names)} names but {len(positions)} positions"
    idx = [_JOINT_INDEX.get(n, -1) for n in names]
    unknown = [n for n, i in zip(names, idx) if i < 0]
    if unknown:
        return None, f"unknown joint names {unknown[:4]}"
    if len(set(idx)) != len(idx):
        return None, "repeated joint names"
    q = np.asarray(positions, dtype=float)
    if not np.all(np.isfinite(q)):
        return None, "non-finite position"
    out = held.copy()
    out[idx] = q
    return out, ""


def joint_state_msg() -> JointState:
    msg = JointState()
    msg.name = list(JOINT_NAMES)
    return msg


def fill_joint_state(msg: JointState, t, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> JointState:
    msg.header.stamp = t
    msg.position = q.tolist()
    msg.velocity = qd.tolist()
    msg.effort = tau.tolist()
    return msg


def contact_msg(leg: str) -> WrenchStamped:
    """force.z carries the foot's normal contact force [N]; frame <LEG>_FOOT (magnitude only)."""
    msg = WrenchStamped()
    msg.header.frame_id = f"{leg}_FOOT"
    return msg


def odometry_msg() -> Odometry:
    msg = Odometry()
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base"
    return msg


def fill_odometry(msg: Odometry, t, p, q, v_world, w_world, R_world_base: np.ndarray) -> Odometry:
    """Pose in `odom`; twist in the child frame `base` (REP-105): v_base = R_world_base^T v_world."""
    msg.header.stamp = t
    pos, ori = msg.pose.pose.position, msg.pose.pose.orientation
    pos.x, pos.y, pos.z = float(p[0]), float(p[1]), float(p[2])
    ori.x, ori.y, ori.z, ori.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    v, w = R_world_base.T @ v_world, R_world_base.T @ w_world
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = float(v[0]), float(v[1]), float(v[2])
    ang.x, ang.y, ang.z = float(w[0]), float(w[1]), float(w[2])
    return msg


def laser_scan_msg(laser_config, scan_rate_hz: float) -> LaserScan:
    """LaserScan (REP-117: no return = +inf) in frame `laser`; all rays at the stamp."""
    msg = LaserScan()
    msg.header.frame_id = LASER_FRAME
    msg.angle_min = float(laser_config.angle_min)
    msg.angle_max = float(laser_config.angle_max)
    msg.angle_increment = float(laser_config.angle_increment)
    msg.time_increment = 0.0
    msg.scan_time = 1.0 / scan_rate_hz
    msg.range_min = float(laser_config.range_min_m)
    msg.range_max = float(laser_config.range_max_m)
    return msg


def fill_laser_scan(msg: LaserScan, t, ranges: np.ndarray) -> LaserScan:
    msg.header.stamp = t
    # array('f') is what the generated setter stores; building it from bytes skips a Python loop.
    msg.ranges = array.array("f", np.ascontiguousarray(ranges, dtype=np.float32).tobytes())
    return msg
