"""System tests of the graph as ROS tools see it: /tf, /tf_static and /robot_description received by
an independent subscriber and checked against hand-computed transforms; two graphs in two
namespaces of one domain without crosstalk; /scan from a best-effort (sensor-data) publisher."""

from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, LaserScan, PointCloud2
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from elevation_map.conversions import pointcloud2_to_map
from sim_bridge import conversions as cv
from sim_bridge.nodes.qos import LATCHED
from sim_bridge.nodes.spinner import Spinner
from sim_bridge.processes import wait_for
from sim_bridge.robot.frames import FrameTransform, chain, static_transforms
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES

pytestmark = pytest.mark.system


def _t(msg) -> int:
    s = msg.header.stamp if hasattr(msg, "header") else msg.transforms[0].header.stamp
    return s.sec * 1_000_000_000 + s.nanosec


class Listener:
    """An independent node in its own context: every message of the given topics, by topic."""

    def __init__(self, topics: dict[str, tuple[type, object]]):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("ros_citizen_listener", context=self.context)
        self.lock = threading.Lock()
        self.msgs: dict[str, list] = {name: [] for name in topics}
        for name, (kind, qos) in topics.items():
            self.node.create_subscription(kind, name, lambda m, n=name: self._add(n, m), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = Spinner(self.executor, name="ros_citizen_listener").start()

    def _add(self, name, msg):
        with self.lock:
            self.msgs[name].append(msg)

    def got(self, name: str) -> list:
        with self.lock:
            return list(self.msgs[name])

    def close(self):
        assert self.spinner.stop(), "the listener's spin thread did not stop"
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _edges(msg: TFMessage) -> list[FrameTransform]:
    edges, problems = cv.transforms_from_msg(msg)
    assert not problems, problems
    return edges


def test_tf_tf_static_and_robot_description_as_a_subscriber_sees_them(start_node):
    sim = start_node("sim_bridge", "sim_node", params={"real_time_factor": 1.0, "laser_enabled": False,
                                                       "suite": "smoke"})
    # Subscribed after sim_node published its latched topics (its "ready" comes after): a late
    # joiner still gets them.
    assert wait_for(lambda: "ready: world" in sim.output() or not sim.alive(), 30.0), sim.output()[-3000:]
    listener = Listener({
        "/tf_static": (TFMessage, LATCHED),
        "/robot_description": (String, LATCHED),
        "/tf": (TFMessage, 500),
        "/joint_states": (JointState, 500),
        "/odom": (Odometry, 500),
    })
    try:
        assert wait_for(lambda: (all(listener.got(n) for n in listener.msgs) and len(listener.got("/tf")) >= 30)
                        or not sim.alive(), 30.0), (
            {n: len(listener.got(n)) for n in listener.msgs}, sim.output()[-3000:])
        (static_msg,) = listener.got("/tf_static")[:1]
        static = {e.child: e for e in _edges(static_msg)}
        assert set(static) == {"laser", *(f"{leg}_FOOT" for leg in LEG_NAMES)}
        # The laser mount (0.3, 0, 0.1), pitched down 0.8 rad about +y: (0, sin 0.4, 0, cos 0.4).
        assert static["laser"].parent == "base"
        np.testing.assert_allclose(static["laser"].translation_m, (0.3, 0.0, 0.1), atol=1e-9)
        np.testing.assert_allclose(static["laser"].rotation_xyzw, (0.0, math.sin(0.4), 0.0, math.cos(0.4)), atol=1e-9)
        # The foot-sphere centre below each knee: LF (0.1, -0.02, -0.298), mirrored in x and y.
        assert static["LF_FOOT"].parent == "LF_SHANK"
        np.testing.assert_allclose(static["LF_FOOT"].translation_m, (0.1, -0.02, -0.298), atol=1e-9)
        np.testing.assert_allclose(static["RH_FOOT"].translation_m, (-0.1, 0.02, -0.298), atol=1e-9)

        # /tf at one stamp against /joint_states and /odom of the same stamp.
        joints = {_t(m): m for m in listener.got("/joint_states")}
        odoms = {_t(m): m for m in listener.got("/odom")}
        tfs = [m for m in listener.got("/tf") if _t(m) in joints and _t(m) in odoms]
        assert len(tfs) >= 10, (len(listener.got("/tf")), len(joints))
        tf = tfs[-1]
        assert len({_t_ts(ts) for ts in tf.transforms}) == 1  # one stamp for the whole tree
        edges = _edges(tf) + list(static.values())
        js, od = joints[_t(tf)], odoms[_t(tf)]
        assert list(js.name) == list(JOINT_NAMES)
        feet = fk_all(np.array(js.position))
        for leg, name in enumerate(LEG_NAMES):
            np.testing.assert_allclose(chain(edges, "base", f"{name}_FOOT")[:3, 3], feet[leg], atol=1e-6)
        p = od.pose.pose.position
        np.testing.assert_allclose(chain(edges, "odom", "base")[:3, 3], (p.x, p.y, p.z), atol=1e-9)
        # the laser in odom: the base pose times the mount
        T_odom_laser = chain(edges, "odom", "laser")
        np.testing.assert_allclose(T_odom_laser, chain(edges, "odom", "base") @ static["laser"].matrix(), atol=1e-12)

        # /robot_description: the installed URDF, whose movable joints are /joint_states' names.
        from ament_index_python.packages import get_package_share_directory

        urdf = listener.got("/robot_description")[0].data
        installed = f"{get_package_share_directory('sim_bridge')}/urdf/anymal_b_like.urdf"
        with open(installed, encoding="utf-8") as f:
            assert f.read() == urdf
        root = ET.fromstring(urdf)
        assert root.tag == "robot"
        revolute = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
        assert revolute == list(JOINT_NAMES)
        assert {e.get("link") for e in root.iter("child")} >= set(static) | {"LF_SHANK"}
    finally:
        listener.close()


def _t_ts(ts) -> int:
    return ts.header.stamp.sec * 1_000_000_000 + ts.header.stamp.nanosec


SUITE = """suite: ns_test
worlds:
  - name: start_{name}
    width: 1.5
    segments:
      - flat: 3.0
      - stairs: {{steps: 1, rise: 0.12, tread: 1.0}}
      - flat: 1.5
    start: {{x: {x}, y: 0.0, yaw: 0.0}}
"""


def test_two_graphs_in_two_namespaces_share_a_domain_without_crosstalk(start_node, tmp_path):
    starts = {"/a": 0.6, "/b": 2.2}  # two robots 1.6 m apart on the first flat
    for ns, x in starts.items():
        suite = tmp_path / f"{ns.strip('/')}.yaml"
        suite.write_text(SUITE.format(name=ns.strip("/"), x=x))
        start_node("elevation_map", "elevation_mapping_node", params={"use_sim_time": True, "publish_rate_hz": 5.0},
                   namespace=ns)
        start_node("sim_bridge", "sim_node", params={"suite": str(suite), "real_time_factor": 1.0,
                                                     "start_gate_topic": "mapper_ready"}, namespace=ns)
    listener = Listener({
        **{f"{ns}/odom": (Odometry, 500) for ns in starts},
        **{f"{ns}/elevation_map": (PointCloud2, 5) for ns in starts},
        "/odom": (Odometry, 10),
        "/elevation_map": (PointCloud2, 5),
    })
    try:
        assert wait_for(lambda: all(len(listener.got(f"{ns}/elevation_map")) >= 2 for ns in starts), 45.0), {
            n: len(listener.got(n)) for n in listener.msgs}
        node = listener.node
        topics = [f"{ns}/{topic}" for ns in starts
                  for topic in ("odom", "clock", "scan", "tf", "tf_static", "elevation_map", "robot_description")]
        # Discovery of each writer, and then of its node's name, reaches this node on its own time
        # (its graph cache can lag the maps): wait until every writer is known with a namespace.
        def namespaces(t: str) -> list[str]:
            return [i.node_namespace for i in node.get_publishers_info_by_topic(t)]

        wait_for(lambda: all(namespaces(t) and "_NODE_NAMESPACE_UNKNOWN_" not in namespaces(t) for t in topics), 30.0)
        for t in topics:
            infos = node.get_publishers_info_by_topic(t)
            assert [i.node_namespace for i in infos] == [t[:2]], (t, infos)
        for topic in ("/odom", "/clock", "/scan", "/tf", "/elevation_map"):
            assert node.count_publishers(topic) == 0, topic  # nothing in the root namespace
        assert not listener.got("/odom") and not listener.got("/elevation_map")
        for ns, x in starts.items():
            xs = [m.pose.pose.position.x for m in listener.got(f"{ns}/odom")]
            assert max(abs(v - x) for v in xs) < 0.15, (ns, min(xs), max(xs))  # only its own robot
            m = pointcloud2_to_map(listener.got(f"{ns}/elevation_map")[-1])
            centre_x = m.x_min + 0.5 * m.elevation.shape[0] * m.resolution_m
            assert abs(centre_x - x) < 0.2, (ns, centre_x)  # its own robot-centric map
            known = np.isfinite(m.elevation)
            assert known.sum() > 100, (ns, known.sum())
    finally:
        listener.close()


def test_the_mapper_takes_scans_from_a_best_effort_sensor_publisher(start_node):
    from elevation_map.bench import _walk_scans
    from sim_bridge.sensors.laser import LaserConfig

    mapper = start_node("elevation_map", "elevation_mapping_node", params={"use_sim_time": False,
                                                                          "publish_rate_hz": 0.0})
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("lidar_driver", context=context)
    try:
        pub_scan = node.create_publisher(LaserScan, "/scan", qos_profile_sensor_data)  # best effort, as a driver
        pub_odom = node.create_publisher(Odometry, "/odom", 50)
        pub_tf = node.create_publisher(TFMessage, "/tf_static", LATCHED)
        pub_tf.publish(cv.tf_message(static_transforms(), 0.0))
        maps: list = []
        node.create_subscription(PointCloud2, "/elevation_map", maps.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        assert wait_for(lambda: (executor.spin_once(timeout_sec=0.01) or True) and pub_scan.get_subscription_count() > 0
                        or not mapper.alive(), 30.0), mapper.output()[-2000:]
        assert pub_scan.get_subscription_count() == 1  # matched although the publisher is best-effort
        _, _, scans = _walk_scans(40)
        msg_odom, msg_scan = cv.odometry_msg(), cv.laser_scan_msg(LaserConfig(), 40.0)
        zero = np.zeros(3)
        for t, T_base, _, ranges in scans:
            stamp = cv.stamp(100.0 + t)
            pub_odom.publish(cv.fill_odometry(msg_odom, stamp, T_base[:3, 3], np.array([0.0, 0.0, 0.0, 1.0]),
                                              zero, zero, np.eye(3)))
            pub_scan.publish(cv.fill_laser_scan(msg_scan, stamp, ranges))
            executor.spin_once(timeout_sec=0.02)
        assert wait_for(lambda: (executor.spin_once(timeout_sec=0.01) or True) and len(maps) > 0, 15.0), (
            mapper.output()[-2000:])
        m = pointcloud2_to_map(maps[-1])
        assert np.isfinite(m.elevation).sum() > 100  # the scans were fused
        executor.shutdown()
    finally:
        node.destroy_node()
        context.try_shutdown()
