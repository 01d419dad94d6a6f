"""demo_recorder: record topics to a rosbag2 (MCAP) bag, byte for byte as they went over the wire.

Subscriptions are raw (rclpy `raw=True`): the recorded bytes are exactly the CDR that was published
(shared/reference/ros2_wheels.md: re-serialising with rclpy can add padding that rosbags rejects).
Topics are subscribed as they appear in the graph (polled every 0.2 s), with reliable QoS and a deep
queue, so with the simulator as fast as it goes every message published on a recorded topic lands
in the bag. The bag is closed cleanly on SIGINT and SIGTERM; a SIGKILL loses at most one flush
period (bags/recorder.py), and `gail-footstep bag repair DIR` makes such a bag readable.

Parameters: out (bag directory, must not exist), topics (list), suite, world, seed (stored in the
bag's metadata and sidecar), storage ('mcap' | 'sqlite3'), flush_period_s, compression ('zstd' | 'none').
"""

from __future__ import annotations

import importlib
import signal
from dataclasses import dataclass

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from gail_footstep.bags.recorder import BagRecorder, RecorderConfig
from sim_bridge.params import declare_config

DEFAULT_TOPICS = (
    "/joint_states",
    "/contact_forces/LF",
    "/contact_forces/RF",
    "/contact_forces/LH",
    "/contact_forces/RH",
    "/scan",
    "/odom",
    "/elevation_map",
    "/footstep_plan",
    "/gait_status",
    "/clock",
)


def message_class(type_name: str):
    """'sensor_msgs/msg/LaserScan' -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


@dataclass(frozen=True)
class RecorderNodeConfig:
    """What demo_recorder records and the metadata it stores with the bag."""

    out: str = "bags/demo"
    """Bag directory to create (must not exist yet)."""
    topics: tuple[str, ...] = DEFAULT_TOPICS
    """Topics to record, subscribed as they appear in the graph."""
    suite: str = ""
    """Suite file of the episode (stored in the bag's metadata and sidecar)."""
    world: str = ""
    """World name of the episode (stored likewise)."""
    seed: int = 0
    """Seed of the episode (stored likewise)."""

    def __post_init__(self) -> None:
        if not self.out:
            raise ValueError("out: a bag directory is required")
        if not self.topics or not all(t.startswith("/") for t in self.topics):
            raise ValueError(f"topics: expected absolute topic names, got {list(self.topics)}")


class DemoRecorder(Node):
    def __init__(self) -> None:
        super().__init__("demo_recorder")
        node_config = declare_config(self, RecorderNodeConfig)
        self._config = declare_config(self, RecorderConfig)
        self._wanted = list(node_config.topics)
        self._out = node_config.out
        self._metadata = {"suite": node_config.suite, "world": node_config.world, "seed": node_config.seed}
        self._recorder: BagRecorder | None = None
        self._subs = {}
        self._qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.create_timer(0.2, self._discover)
        # Flush also when no message arrives (write() flushes only when one does): wall-time timer.
        self.create_timer(self._config.flush_period_s, self._flush)
        self.get_logger().info(f"recording {len(self._wanted)} topics to {self._out} ({self._config.storage})")

    def _discover(self) -> None:
        available = dict(self.get_topic_names_and_types())
        for topic in self._wanted:
            if topic in self._subs or topic not in available:
                continue
            type_name = available[topic][0]
            try:
                cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().error(f"{topic}: cannot record type {type_name!r}: {exc}")
                self._subs[topic] = None
                continue
            if self._recorder is None:
                self._recorder = BagRecorder(self._out, {topic: type_name}, self._metadata, self._config)
            else:
                self._recorder.add_topic(topic, type_name)
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda data, t=topic: self._on_message(t, data), self._qos, raw=True
            )
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def _flush(self) -> None:
        if self._recorder is not None:
            self._recorder.flush()

    def _on_message(self, topic: str, data: bytes) -> None:
        self._recorder.write(topic, self.get_clock().now().nanoseconds, data)

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            total = sum(self._recorder.counts.values())
            self.get_logger().info(f"closed {self._out}: {total} messages {self._recorder.counts}")


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(args=None) -> None:
    rclpy.init(args=args)
    node = DemoRecorder()
    # SIGTERM closes the bag like SIGINT does (rclpy handles SIGINT itself).
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
