"""Test helper process: publish COUNT messages on each recorded type as fast as possible, count them.

Usage: python bag_load_publisher.py COUNT [RATE_HZ]  (waits until one subscriber matched on every
topic, then publishes; prints one JSON line {topic: published count, _all_acked: 0|1} once the
subscriber acknowledged every sample, and exits). The counts are taken on the publishing side, so a
test can compare them with the bag's. With RATE_HZ, message i of every topic goes out at i / RATE_HZ
s after the start, and a line {"i": i, "t": time.monotonic()} is printed every 100 messages.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan, PointCloud2, PointField
from std_msgs.msg import String


def messages(i: int):
    sec, nsec = divmod(i * 5_000_000, 1_000_000_000)
    js = JointState(name=[f"j{k}" for k in range(12)], position=[0.01 * i] * 12, velocity=[0.0] * 12, effort=[])
    js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
    w = WrenchStamped()
    w.header.stamp = js.header.stamp
    w.wrench.force.z = float(i % 7)
    od = Odometry()
    od.header.stamp = js.header.stamp
    od.pose.pose.position.x = 0.001 * i
    scan = LaserScan(ranges=[1.0] * 1081, angle_min=-2.35, angle_max=2.35)
    scan.header.stamp = js.header.stamp
    cloud = PointCloud2(height=20, width=20, point_step=16, row_step=320, is_dense=False, data=bytes(6400))
    cloud.fields = [
        PointField(name=n, offset=4 * k, datatype=7, count=1) for k, n in enumerate(("x", "y", "z", "variance"))
    ]
    clk = Clock()
    clk.clock = js.header.stamp
    return {
        "/joint_states": js, "/contact_forces/LF": w, "/odom": od, "/scan": scan,
        "/elevation_map": cloud, "/footstep_plan": PoseArray(), "/gait_status": String(data=f"set {i}"), "/clock": clk,
    }


def main() -> int:
    count = int(sys.argv[1])
    rate_hz = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    rclpy.init()
    node = rclpy.create_node("bag_load_publisher")
    qos = QoSProfile(depth=count + 10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    pubs = {t: node.create_publisher(type(m), t, qos) for t, m in messages(0).items()}
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() == 0 for p in pubs.values()) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # the recorder creates its subscriptions one discovery poll at a time
    counts = {t: 0 for t in pubs}
    t0 = time.monotonic()
    for i in range(count):
        if rate_hz > 0.0:
            wait = t0 + i / rate_hz - time.monotonic()
            if wait > 0.0:
                time.sleep(wait)
            if i % 100 == 0:  # every 0.1 s at 1000 Hz, every 0.5 s at 200 Hz
                print(json.dumps({"i": i, "t": time.monotonic()}), flush=True)
        for topic, msg in messages(i).items():
            pubs[topic].publish(msg)
            counts[topic] += 1
    # Stay until the subscriber acknowledged every reliable sample (a lost one is resent after a
    # heartbeat; a writer that exits first would lose it for good, which is not the recorder's fault).
    from rclpy.duration import Duration

    acked = all(p.wait_for_all_acked(Duration(seconds=20)) for p in pubs.values())
    counts["_all_acked"] = int(acked)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
