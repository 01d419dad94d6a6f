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

from sim_bridge.robot.frames import (
    BASE_FRAME,
    LASER_FRAME,
    ODOM_FRAME,
    FrameTransform,
    base_transform,
    joint_edges,
    joint_quaternions,
    joint_transforms,
)
from sim_bridge.robot.model import JOINT_NAMES

_JOINT_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}

__all__ = ["LASER_FRAME"]  # frame_id of /scan: the laser link (base -> laser on /tf_static)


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
    msg.header.frame_id = ODOM_FRAME
    msg.child_frame_id = BASE_FRAME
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


def tf_message(edges: list[FrameTransform], t_s: float):
    """tf2_msgs/TFMessage of `edges`, every transform stamped t_s [s of sim time]."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    msg = TFMessage()
    for e in edges:
        ts = TransformStamped()
        ts.header.stamp = stamp(t_s)
        ts.header.frame_id = e.parent
        ts.child_frame_id = e.child
        ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = e.translation_m
        r = ts.transform.rotation
        r.x, r.y, r.z, r.w = e.rotation_xyzw
        msg.transforms.append(ts)
    return msg


def tf_state_msg(q_nominal: np.ndarray):
    """The /tf message sim_node refills each state tick: odom -> base, then the 12 joints in
    JOINT_NAMES order (their translations are constant; fill_tf_state sets the rest)."""
    return tf_message([base_transform(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])), *joint_transforms(q_nominal)], 0.0)


def fill_tf_state(msg, t, p_base: np.ndarray, q_base_xyzw: np.ndarray, q_joints: np.ndarray):
    """Refill tf_state_msg's message: every stamp t (builtin Time), the base pose in odom, and each
    joint's rotation (frames.joint_quaternions)."""
    base, *joints = msg.transforms
    for ts in msg.transforms:
        ts.header.stamp = t
    tr, r = base.transform.translation, base.transform.rotation
    tr.x, tr.y, tr.z = (float(x) for x in p_base)
    r.x, r.y, r.z, r.w = (float(x) for x in q_base_xyzw)
    for ts, quat in zip(joints, joint_quaternions(q_joints).tolist()):
        r = ts.transform.rotation
        r.x, r.y, r.z, r.w = quat
    return msg


def transforms_from_msg(msg) -> tuple[list[FrameTransform], list[str]]:
    """tf2_msgs/TFMessage -> (the good transforms, one problem line per transform dropped): a
    transform needs both frame names, finite values and a quaternion of norm 1 +- 1e-3 (it is
    then normalised)."""
    good, problems = [], []
    for ts in msg.transforms:
        tr, r = ts.transform.translation, ts.transform.rotation
        p = np.array([tr.x, tr.y, tr.z], dtype=float)
        q = np.array([r.x, r.y, r.z, r.w], dtype=float)
        name = f"{ts.header.frame_id or '?'} -> {ts.child_frame_id or '?'}"
        if not ts.header.frame_id or not ts.child_frame_id:
            problems.append(f"{name}: a frame name is empty")
        elif not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            problems.append(f"{name}: non-finite translation or rotation")
        elif abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            problems.append(f"{name}: rotation quaternion of norm {float(np.linalg.norm(q)):.4g}, expected 1")
        else:
            good.append(FrameTransform(ts.header.frame_id, ts.child_frame_id, tuple(p.tolist()),
                                       tuple((q / np.linalg.norm(q)).tolist())))
    return good, problems


class TfStatePacker:
    """The /tf message of tf_state_msg as serialized CDR bytes, refilled in place.

    rclpy converts a TFMessage of 13 TransformStamped to its C form in about 1 ms, which at the
    state rate of a simulator running several times real time is a large share of a core. The
    frame names and the layout never change, so this serialises one template whose every number
    is a distinct sentinel, finds each number's byte offset, and afterwards writes only the numbers
    (a few tens of microseconds); Publisher.publish sends bytes as they are (publish_raw).
    """

    def __init__(self, q_nominal: np.ndarray):
        from rclpy.serialization import serialize_message

        msg = tf_state_msg(q_nominal)
        n = len(msg.transforms)
        for i, ts in enumerate(msg.transforms):  # sentinels: distinct, and not found elsewhere in the bytes
            ts.header.stamp.sec, ts.header.stamp.nanosec = 1_234_500 + i, 987_600 + i
            tr, r = ts.transform.translation, ts.transform.rotation
            tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w = (1e5 + 7 * i + k + 0.25 for k in range(7))
        raw = serialize_message(msg)
        self._buf = bytearray(raw)
        self._f8 = np.frombuffer(self._buf, dtype="<f8", offset=4, count=(len(raw) - 4) // 8)
        self._i4 = np.frombuffer(self._buf, dtype="<u4", count=len(raw) // 4)
        self._values = np.array([[self._index(raw, "<d", 1e5 + 7 * i + k + 0.25, 4, 8) for k in range(7)]
                                 for i in range(n)])
        self._stamps = np.array([[self._index(raw, "<i", 1_234_500 + i, 0, 4),
                                  self._index(raw, "<I", 987_600 + i, 0, 4)] for i in range(n)])
        self._fields = np.zeros((n, 7))  # per transform: translation x y z, rotation x y z w
        self._fields[1:, :3] = [v for _, _, v in joint_edges()]  # the joints' translations never change

    @staticmethod
    def _index(raw: bytes, fmt: str, value, start: int, size: int) -> int:
        import struct

        pattern = struct.pack(fmt, value)
        at = raw.find(pattern)
        if at < 0 or raw.find(pattern, at + 1) >= 0 or (at - start) % size:
            raise RuntimeError(f"TfStatePacker: sentinel {value} not found once at an aligned offset")
        return (at - start) // size

    def pack(self, t, p_base: np.ndarray, q_base_xyzw: np.ndarray, q_joints: np.ndarray) -> bytes:
        """The serialized /tf message for stamp t (builtin Time), the base pose and the joint angles."""
        f = self._fields
        f[0, :3], f[0, 3:] = p_base, q_base_xyzw
        f[1:, 3:] = joint_quaternions(q_joints)
        self._f8[self._values] = f
        self._i4[self._stamps[:, 0]] = np.uint32(int(t.sec) & 0xFFFFFFFF)
        self._i4[self._stamps[:, 1]] = np.uint32(int(t.nanosec))
        return bytes(self._buf)
