#!/usr/bin/env python3
"""Print what an independent subscriber sees of a running graph: every topic with its type, its
publishers and their QoS, and every transform on /tf_static and /tf (one message of each), as
Markdown tables.

    source ros2_ws/install/setup.bash
    ros2 launch gail_footstep demo.launch.yaml suite:=smoke world:=smoke_updown &
    .venv/bin/python tools/graph_inventory.py --wait 10
"""

from __future__ import annotations

import argparse
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage


def _qos(info) -> str:
    q = info.qos_profile
    return (f"{'best effort' if q.reliability == ReliabilityPolicy.BEST_EFFORT else 'reliable'}, "
            f"{'transient local' if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else 'volatile'}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wait", type=float, default=5.0, help="seconds to listen before printing")
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("graph_inventory")
    tf: dict[str, TFMessage] = {}
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(TFMessage, "/tf_static", lambda m: tf.setdefault("/tf_static", m), latched)
    node.create_subscription(TFMessage, "/tf", lambda m: tf.setdefault("/tf", m), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + args.wait
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    print("| topic | type | publishers (QoS) |\n|---|---|---|")
    for name, types in sorted(node.get_topic_names_and_types()):
        pubs = [i for i in node.get_publishers_info_by_topic(name) if i.node_name != "graph_inventory"]
        if not pubs or name in ("/parameter_events", "/rosout"):
            continue
        who = ", ".join(sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name} ({_qos(i)})" for i in pubs}))
        print(f"| {name} | {', '.join(types)} | {who} |")
    for topic in ("/tf_static", "/tf"):
        msg = tf.get(topic)
        print(f"\n{topic}: " + ("nothing received" if msg is None else f"{len(msg.transforms)} transforms"))
        if msg is None:
            continue
        print("\n| parent -> child | translation [m] | rotation (x, y, z, w) |\n|---|---|---|")
        for ts in msg.transforms:
            t, r = ts.transform.translation, ts.transform.rotation
            print(f"| {ts.header.frame_id} -> {ts.child_frame_id} | ({t.x:.4f}, {t.y:.4f}, {t.z:.4f}) | "
                  f"({r.x:.4f}, {r.y:.4f}, {r.z:.4f}, {r.w:.4f}) |")
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
