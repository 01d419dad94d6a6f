"""Hand-built bags for the dataset tests, written with an independent writer (mcap-ros2-support).

Everything is at 100 Hz of header-stamp time unless said otherwise; the values are chosen so that
the extracted pairs can be computed by hand (see test_data.py).
"""

from __future__ import annotations

import json

import numpy as np
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.typesys import Stores, get_typestore

from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES

TS = get_typestore(Stores.ROS2_JAZZY)
H = W = 200
RES_M = 0.02


def stamp(t_s: float) -> dict:
    ns = int(round(t_s * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def cloud(t_s: float, centre_xy, z_value: float, var_value: float, nan_rows: int = 10) -> dict:
    """Organised 200 x 200 x/y/z/variance float32 cloud; z = z_value except the first nan_rows rows (NaN)."""
    r = np.arange(H)[:, None]
    c = np.arange(W)[None, :]
    pts = np.zeros((H, W, 4), np.float32)
    pts[..., 0] = centre_xy[0] - H * RES_M / 2 + (r + 0.5) * RES_M
    pts[..., 1] = centre_xy[1] - W * RES_M / 2 + (c + 0.5) * RES_M
    pts[..., 2] = z_value
    pts[..., 3] = var_value
    pts[:nan_rows, :, 2] = np.nan
    pts[:nan_rows, :, 3] = np.nan
    fields = [
        {"name": n, "offset": 4 * i, "datatype": 7, "count": 1} for i, n in enumerate(("x", "y", "z", "variance"))
    ]
    return {
        "header": {"stamp": stamp(t_s), "frame_id": "odom"},
        "height": H,
        "width": W,
        "fields": fields,
        "is_bigendian": False,
        "point_step": 16,
        "row_step": 16 * W,
        "data": pts.tobytes(),
        "is_dense": False,
    }


class SyntheticBag:
    """Collects messages, then writes one bare .mcap file with mcap-ros2-support's writer."""

    def __init__(self):
        self.msgs: list[tuple[float, str, str, dict]] = []

    def add(self, t_s: float, topic: str, msgtype: str, msg: dict) -> None:
        self.msgs.append((t_s, topic, msgtype, msg))

    def joint_state(self, t_s: float, q) -> None:
        self.add(t_s, "/joint_states", "sensor_msgs/msg/JointState", {
            "header": {"stamp": stamp(t_s), "frame_id": ""}, "name": list(JOINT_NAMES),
            "position": [float(v) for v in q], "velocity": [0.0] * 12, "effort": [0.0] * 12,
        })

    def odom(self, t_s: float, p, q_xyzw=(0.0, 0.0, 0.0, 1.0)) -> None:
        self.add(
            t_s,
            "/odom",
            "nav_msgs/msg/Odometry",
            {
                "header": {"stamp": stamp(t_s), "frame_id": "odom"},
                "child_frame_id": "base",
                "pose": {
                    "pose": {
                        "position": dict(zip("xyz", map(float, p))),
                        "orientation": dict(zip("xyzw", map(float, q_xyzw))),
                    },
                    "covariance": [0.0] * 36,
                },
                "twist": {
                    "twist": {"linear": {"x": 0.0, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                    "covariance": [0.0] * 36,
                },
            },
        )

    def contact(self, t_s: float, leg: str, fz: float) -> None:
        self.add(t_s, f"/contact_forces/{leg}", "geometry_msgs/msg/WrenchStamped", {
            "header": {"stamp": stamp(t_s), "frame_id": f"{leg}_FOOT"},
            "wrench": {"force": {"x": 0.0, "y": 0.0, "z": float(fz)}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}},
        })

    def map(self, t_s: float, centre_xy, z_value: float, var_value: float) -> None:
        self.add(t_s, "/elevation_map", "sensor_msgs/msg/PointCloud2", cloud(t_s, centre_xy, z_value, var_value))

    def gait_status(self, t_s: float, events: list[dict], data: str | None = None) -> None:
        """A /gait_status String: the controller's JSON body with these events (or raw `data`)."""
        body = {"t": t_s, "ready": True, "phase": "idle", "swing_leg": "", "set_index": 0, "busy": False,
                "set_complete": any(e["event"] == "set_complete" for e in events), "completed_sets": 0,
                "last_completed_set": -1, "touchdowns": 0, "plans_refused": 0, "events": events}
        self.add(t_s, "/gait_status", "std_msgs/msg/String", {"data": json.dumps(body) if data is None else data})

    def write(self, path) -> None:
        with open(path, "wb") as f:
            writer = McapRos2Writer(f)
            schemas = {}
            for t_s, topic, msgtype, msg in sorted(self.msgs, key=lambda m: m[0]):
                if msgtype not in schemas:
                    schemas[msgtype] = writer.register_msgdef(msgtype, TS.generate_msgdef(msgtype, ros_version=2)[0])
                ns = int(round(t_s * 1e9))
                writer.write_message(topic, schemas[msgtype], msg, log_time=ns, publish_time=ns)
            writer.finish()


# ------------------------------------------------------------------------------------------------
# The footstep scenario: base translating at constant velocity, constant joints, known touchdowns.
V_BASE = np.array([0.1, 0.0, 0.01])  # m/s: p_odom_base(t) = P0_BASE + V_BASE t
P0_BASE = np.array([0.0, 0.0, 0.5])
# Touchdown stamps [s] per leg. Set 0: LH 0.7 LF 1.2 RH 1.7 RF 2.2 -> complete at 2.2.
# Set 1: LH 2.7 and again 3.1 (latest counts), LF 3.3, RH 3.7, RF 4.5 -> complete at 4.5.
# Set 2: LH 5.0 LF 5.4 RH 5.8 RF 6.2 -> complete at 6.2. Swings last 0.3 s (>= min_swing_s 0.25).
TOUCHDOWNS = {
    "LF": [1.2, 3.3, 5.4],
    "RF": [2.2, 4.5, 6.2],
    "LH": [0.7, 2.7, 3.1, 5.0],
    "RH": [1.7, 3.7, 5.8],
}
SWING_S = 0.3
# Off-contact runs shorter than min_swing_s (0.25 s) are not steps: LF one 10 ms sample, RF 0.1 s.
CHATTER = {"LF": [(1.5, 1.51)], "RF": [(3.0, 3.1)]}
MAP_TIMES = [0.25 + k for k in range(7)]  # 1 Hz; map k has z = k, variance = 0.001 (k + 1)
T_END = 6.5
STANCE_N = 80.0


# The controller's own sets for the same bag (/gait_status, when footstep_bag is given status=True):
# the survey ends at 0.3 s, sets complete at 2.3, 3.4, 4.6 and 6.3 s (each also sent twice, as a
# node's periodic status may repeat an event; the first counts).
SURVEY_DONE_S = 0.3
SET_COMPLETE_S = [2.3, 3.4, 4.6, 6.3]


def footstep_bag(path, q_joints, yaw_rad: float = 0.0, skip_topics=(), first_map_s: float = 0.0,
                 status: bool = False, status_data: str | None = None) -> None:
    bag = SyntheticBag()
    if status:
        bag.gait_status(SURVEY_DONE_S, [{"event": "survey_done", "t": SURVEY_DONE_S}])
        for k, t in enumerate(SET_COMPLETE_S):
            for _ in range(2):
                bag.gait_status(t, [{"event": "set_complete", "set": k, "t": t}])
    if status_data is not None:
        bag.gait_status(1.0, [], data=status_data)
    qz = (0.0, 0.0, np.sin(yaw_rad / 2), np.cos(yaw_rad / 2))
    for i in range(int(round(T_END * 100)) + 1):
        t = i / 100.0
        bag.joint_state(t, q_joints)
        bag.odom(t, P0_BASE + V_BASE * t, qz)
        for leg in LEG_NAMES:
            swinging = any(td - SWING_S - 1e-9 <= t < td - 1e-9 for td in TOUCHDOWNS[leg])
            chatter = any(a - 1e-9 <= t < b - 1e-9 for a, b in CHATTER.get(leg, []))
            bag.contact(t, leg, 0.0 if (swinging or chatter) else STANCE_N)
    for k, t in enumerate(MAP_TIMES):
        if t >= first_map_s:
            bag.map(t, (P0_BASE + V_BASE * t)[:2], float(k), 0.001 * (k + 1))
    bag.msgs = [m for m in bag.msgs if m[1] not in skip_topics]
    bag.write(path)


# The joint scenario: q(t) = Q0 + A t, 100 Hz for 1 s, maps at 0.05 s and 0.55 s.
A_JOINTS = 0.1 * np.arange(1, 13)  # rad/s per joint


def joint_bag(path, q0) -> None:
    bag = SyntheticBag()
    for i in range(101):
        t = i / 100.0
        bag.joint_state(t, q0 + A_JOINTS * t)
    bag.map(0.05, (0.0, 0.0), 0.0, 0.001)
    bag.map(0.55, (0.0, 0.0), 1.0, 0.002)
    bag.write(path)
