"""Every node of the graph, alone, under malformed input on every subscription: it stays alive,
publishes no NaN, and counts each kind of rejection on /diagnostics (sim_bridge.nodes.diagnostics).

Each node is started as a process; a fuzzer publishes, for about 2 s of wall time per round, a
cycle of bad messages of each subscribed type (NaN and inf values, wrong array lengths, unknown
joint names, wrong frame ids, stamps that go backwards, empty and mis-shaped PointCloud2 and
PoseArray messages, malformed /gait_status JSON), then the test reads the node's last
DiagnosticStatus and its outputs.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState, LaserScan, PointCloud2, PointField
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from sim_bridge import topics as T
from sim_bridge.conversions import stamp, tf_message
from sim_bridge.nodes.qos import profile
from sim_bridge.robot.frames import FrameTransform
from sim_bridge.nodes.spinner import Spinner
from sim_bridge.processes import wait_for
from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES

pytestmark = pytest.mark.system

NAN, INF = math.nan, math.inf


def _odom(frame="odom", p=(0.0, 0.0, 0.5), q=(0.0, 0.0, 0.0, 1.0), t=1.0):
    m = Odometry()
    m.header.frame_id, m.header.stamp = frame, stamp(t)
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = p
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    return m


def _joints(names, positions, t=1.0):
    m = JointState(name=list(names), position=[float(v) for v in positions])
    m.header.stamp = stamp(t)
    return m


def _wrench(frame, f, t=1.0):
    m = WrenchStamped()
    m.header.frame_id, m.header.stamp = frame, stamp(t)
    m.wrench.force.z = f
    return m


def _plan(n, frame="odom", value=0.1):
    m = PoseArray()
    m.header.frame_id = frame
    m.poses = [Pose() for _ in range(n)]
    for p in m.poses:
        p.position.x = value
    return m


def _cloud(width, height, fields=("x", "y", "z", "variance"), data_len=None):
    m = PointCloud2(height=height, width=width, point_step=16, row_step=16 * width)
    m.header.frame_id = "odom"
    m.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(fields)]
    m.data = bytes(data_len if data_len is not None else 16 * width * height)
    return m


def _scan(n_ranges, n_angles, frame="laser", value=1.0, t=1.0):
    m = LaserScan(angle_min=-1.0, angle_max=1.0, range_min=0.1, range_max=10.0)
    m.header.frame_id, m.header.stamp = frame, stamp(t)
    m.angle_increment = 2.0 / max(n_angles - 1, 1)
    m.ranges = [value] * n_ranges
    return m


def _tf(parent="base", child="laser", p=(0.3, 0.0, 0.1), q=(0.0, 0.0, 0.0, 1.0)):
    return tf_message([FrameTransform(parent, child, p, q)], 1.0)


BAD = {
    T.JOINT_STATES.name: (JointState, [
        _joints(JOINT_NAMES, [NAN] * 12),
        _joints(JOINT_NAMES, [INF] * 12),
        _joints(JOINT_NAMES[:5], [0.0] * 12),
        _joints(["no_such_joint"] * 12, [0.0] * 12),
        _joints([], []),
    ]),
    T.JOINT_COMMANDS.name: (JointState, [
        _joints(JOINT_NAMES, [NAN] * 12),
        _joints(["LF_HAA"], [INF]),
        _joints(JOINT_NAMES, [0.0] * 3),
        _joints(["no_such_joint"], [0.0]),
        _joints([], []),
    ]),
    T.ODOM.name: (Odometry, [
        _odom(p=(NAN, 0.0, 0.5)),
        _odom(q=(0.0, 0.0, 0.0, INF)),
        _odom(q=(0.0, 0.0, 0.0, 0.0)),
        _odom(frame="base"),
    ]),
    **{t.name: (WrenchStamped, [_wrench(f"{leg}_FOOT", NAN), _wrench("odom", 50.0), _wrench(f"{leg}_FOOT", INF)])
       for t, leg in zip(T.CONTACT_FORCES, LEG_NAMES)},
    T.FOOTSTEP_PLAN.name: (PoseArray, [_plan(0), _plan(3), _plan(4, value=NAN), _plan(4, frame="base")]),
    T.GAIT_STATUS.name: (String, [String(data="{not json"), String(data="[1, 2]"), String(data='{"phase": 3}'),
                                  String(data="")]),
    T.ELEVATION_MAP.name: (PointCloud2, [_cloud(0, 0), _cloud(200, 200, fields=("x", "y")),
                                         _cloud(200, 200, data_len=100), _cloud(3, 7)]),
    T.SCAN.name: (LaserScan, [_scan(100, 50), _scan(50, 50, value=NAN), _scan(50, 50, frame="base"),
                              _scan(0, 0)]),
    T.TF_STATIC.name: (TFMessage, [_tf(p=(NAN, 0.0, 0.1)), _tf(q=(0.0, 0.0, 0.0, 0.0)), _tf(q=(0.0, INF, 0.0, 1.0)),
                                   _tf(parent=""), TFMessage()]),
}

NODES = [
    # (package, executable, params, fuzzed topics, outputs checked for NaN)
    ("sim_bridge", "sim_node", {"real_time_factor": 0.0, "laser_enabled": False, "lockstep": False},
     [T.JOINT_COMMANDS.name], [T.JOINT_STATES.name, T.ODOM.name]),
    ("elevation_map", "elevation_mapping_node", {"use_sim_time": False}, [T.ODOM.name, T.SCAN.name, T.TF_STATIC.name],
     []),
    ("gail_footstep", "swing_controller_node", {"use_sim_time": False},
     [T.FOOTSTEP_PLAN.name, T.JOINT_STATES.name, T.ODOM.name, T.ELEVATION_MAP.name,
      *(t.name for t in T.CONTACT_FORCES)],
     [T.JOINT_COMMANDS.name]),
    ("gail_footstep", "expert_planner_node", {"use_sim_time": False, "suite": "smoke"},
     [T.GAIT_STATUS.name, T.ODOM.name, T.JOINT_STATES.name], [T.FOOTSTEP_PLAN.name]),
    ("gail_footstep", "footstep_policy_node", {"use_sim_time": False, "policy": "gail", "safety": "none"},
     [T.ELEVATION_MAP.name, T.GAIT_STATUS.name, T.ODOM.name, T.JOINT_STATES.name], [T.FOOTSTEP_PLAN.name]),
    ("gail_footstep", "teach_node", {"use_sim_time": False, "port": 0},
     [T.ELEVATION_MAP.name, T.GAIT_STATUS.name, T.ODOM.name, T.JOINT_STATES.name], [T.FOOTSTEP_PLAN.name]),
]


def _finite(msg) -> bool:
    if isinstance(msg, JointState):
        return bool(np.all(np.isfinite(msg.position)))
    if isinstance(msg, Odometry):
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        return bool(np.all(np.isfinite([p.x, p.y, p.z, o.x, o.y, o.z, o.w])))
    if isinstance(msg, PoseArray):
        return all(np.all(np.isfinite([p.position.x, p.position.y, p.position.z])) for p in msg.poses)
    return True


class Fuzzer:
    def __init__(self, topics: list[str], outputs: list[str]):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fuzzer", context=self.context)
        self.pubs = {t: self.node.create_publisher(BAD[t][0], t, profile(T.GRAPH[t], 100)) for t in topics}
        self.diag: DiagnosticArray | None = None
        self.lock = threading.Lock()
        self.outputs = {t: [] for t in outputs}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        kinds = {T.JOINT_STATES.name: JointState, T.ODOM.name: Odometry, T.JOINT_COMMANDS.name: JointState,
                 T.FOOTSTEP_PLAN.name: PoseArray}
        for t in outputs:
            self.node.create_subscription(kinds[t], t, lambda m, t=t: self._on_out(t, m), 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = Spinner(self.executor, name="fuzzer").start()

    def _on_diag(self, msg):
        with self.lock:
            self.diag = msg

    def _on_out(self, topic, msg):
        with self.lock:
            self.outputs[topic].append(msg)

    def counts(self) -> dict[str, int]:
        with self.lock:
            if self.diag is None or not self.diag.status:
                return {}
            return {kv.key: int(kv.value) for kv in self.diag.status[0].values}

    def blast(self, seconds: float) -> int:
        """Publish every bad message of every topic in turn for `seconds` of wall time; stamps of
        the stamped ones go backwards from round to round."""
        sent, t_end, k = 0, time.monotonic() + seconds, 0
        while time.monotonic() < t_end:
            for topic, pub in self.pubs.items():
                for msg in BAD[topic][1]:
                    if hasattr(msg, "header"):
                        msg.header.stamp = stamp(100.0 - 0.01 * k)
                    pub.publish(msg)
                    sent += 1
            k += 1
            time.sleep(0.002)
        return sent

    def close(self):
        self.spinner.stop()
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.mark.parametrize("package, executable, params, topics, outputs", NODES, ids=[n[1] for n in NODES])
def test_a_node_survives_malformed_input_and_counts_it(start_node, package, executable, params, topics, outputs):
    node = start_node(package, executable, params=params)
    fuzz = Fuzzer(topics, outputs)
    try:
        assert wait_for(lambda: all(p.get_subscription_count() > 0 for p in fuzz.pubs.values()) or not node.alive(),
                        60.0), node.output()[-3000:]
        assert node.alive(), node.output()[-3000:]
        if T.TF_STATIC.name in fuzz.pubs:  # the laser's good mount first, so that bad scans get past the frame check
            fuzz.pubs[T.TF_STATIC.name].publish(_tf())
            time.sleep(0.3)
        sent = fuzz.blast(2.0)
        assert sent > 100
        assert wait_for(lambda: sum(fuzz.counts().values()) > 0, 10.0), node.output()[-3000:]  # none counted
        time.sleep(1.5)  # the next /diagnostics (1 Hz) after the last message
        counts = fuzz.counts()
        assert node.alive(), node.output()[-3000:]
        if executable != "elevation_mapping_node":  # the mapper counts by kind of problem, not by topic
            missing = [t for t in topics if not any(k.startswith(f"{t}:") for k in counts)]
            assert not missing, f"no rejections counted for {missing}: {counts}"
        else:
            assert {"odom_frame", "scan_frame", "scan_length", "tf_static"} <= set(counts), counts
        with fuzz.lock:
            bad = {t: sum(not _finite(m) for m in msgs) for t, msgs in fuzz.outputs.items()}
        assert not any(bad.values()), f"NaN published: {bad}"
        if executable == "sim_node":  # it keeps serving: its state streams on
            n = len(fuzz.outputs[T.JOINT_STATES.name])
            assert wait_for(lambda: len(fuzz.outputs[T.JOINT_STATES.name]) > n + 10, 10.0)
    finally:
        fuzz.close()
