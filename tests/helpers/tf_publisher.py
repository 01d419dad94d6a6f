"""Test helper process: publish one tf2_msgs/msg/TFMessage on a topic and exit once it is delivered.

Usage: python tf_publisher.py TOPIC TRANSFORMS_JSON

TRANSFORMS_JSON is a list of {"stamp": [sec, nanosec], "frame_id", "child_frame_id",
"translation": [x, y, z], "rotation": [x, y, z, w]}. The helper waits (up to 20 s) until a
subscription matched, publishes the message reliably, waits until it is acknowledged, prints
{"acked": 0|1} and exits 0; with no subscription in time it prints {"matched": 0} and exits 1.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import TransformStamped
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage


def transform(spec: dict) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp.sec, t.header.stamp.nanosec = spec["stamp"]
    t.header.frame_id = spec["frame_id"]
    t.child_frame_id = spec["child_frame_id"]
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = spec["translation"]
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = spec["rotation"]
    return t


def main() -> int:
    topic, specs = sys.argv[1], json.loads(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("tf_publisher")
    pub = node.create_publisher(TFMessage, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count() == 0:
        print(json.dumps({"matched": 0}), flush=True)
        return 1
    pub.publish(TFMessage(transforms=[transform(s) for s in specs]))
    acked = pub.wait_for_all_acked(Duration(seconds=10))
    print(json.dumps({"acked": int(acked)}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
