"""demo_recorder: record topics to a rosbag2 (MCAP) bag, byte for byte as they went over the wire.

Subscriptions are raw (rclpy `raw=True`): the recorded bytes are exactly the CDR that was published
(shared/reference/ros2_wheels.md: re-serialising with rclpy can add padding that rosbags rejects).
Topics of known type (KNOWN_TYPES: the default list) are subscribed when the node starts, before
any publisher exists; other topics as they appear in the graph (polled every 0.2 s; their first
messages can be missed). A topic whose publishers use another type than its known one is logged as
an error (no match, nothing recorded). Subscribing early is not enough on its own: a publisher
created later can take seconds to match under load (bags started 1.4-5.5 s late here), so once
every recorded topic has a matched publisher the recorder says so on ready_topic (latched), and
sim_node with start_gate_topic:=/recorder_ready does not step before that (`gail-footstep record`
runs it so): the bag then starts at the first physics step. Reliable QoS and a deep queue: with
the simulator as fast as it goes every message published on a recorded topic lands in the bag.
SIGINT and SIGTERM close the bag cleanly after writing what was already received (drain()); a
SIGKILL loses at most one flush period (bags/recorder.py), and `gail-footstep bag repair DIR`
makes such a bag readable.

Parameters: out (bag directory, must not exist), topics (list), suite, world, seed, demonstrator
("expert" | "human") (stored in the bag's metadata and sidecar), ready_topic, storage ('mcap' |
'sqlite3'), flush_period_s, compression ('zstd' | 'none').
"""

from __future__ import annotations

import importlib
import signal
import threading
import time
from dataclasses import dataclass

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from gail_footstep.bags.recorder import BagRecorder, RecorderConfig
from sim_bridge import topics as T
from sim_bridge.nodes.qos import LATCHED
from sim_bridge.params import declare_config

DEFAULT_TOPICS = T.RECORDED
"""What a bag of a root-namespace graph holds by default (the names bag readers look for)."""


DEMONSTRATORS = ("expert", "human")
"""Who planned a recorded episode's footsteps (RecorderNodeConfig.demonstrator)."""


KNOWN_TYPES = {topic.rel: topic.type for topic in T.GRAPH.values()}
"""The graph's topic types (sim_bridge.topics) by relative name: subscribed at start, before they
appear, in the recorder's namespace."""


def message_class(type_name: str):
    """'sensor_msgs/msg/LaserScan' -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


@dataclass(frozen=True)
class RecorderNodeConfig:
    """What demo_recorder records and the metadata it stores with the bag."""

    out: str = "bags/demo"
    """Bag directory to create (must not exist yet)."""
    topics: tuple[str, ...] = tuple(name.lstrip("/") for name in DEFAULT_TOPICS)
    """Topics to record, relative (resolved in the node's namespace) or absolute: those in KNOWN_TYPES
    subscribed at start, the others as they appear. The bag stores the resolved names (/joint_states
    in the root namespace)."""
    suite: str = ""
    """Suite file of the episode (stored in the bag's metadata and sidecar)."""
    world: str = ""
    """World name of the episode (stored likewise)."""
    seed: int = 0
    """Seed of the episode (stored likewise)."""
    demonstrator: str = "expert"
    """Who planned the footsteps: "expert" (the scripted expert) or "human" (a person on the
    teaching page); stored likewise, and carried into datasets as bag_demonstrator."""
    ready_topic: str = T.RECORDER_READY.rel
    """Latched std_msgs/String published once every recorded topic has a matched publisher; sim_node
    with start_gate_topic set to it starts stepping only then ("" = do not announce)."""

    def __post_init__(self) -> None:
        if not self.out:
            raise ValueError("out: a bag directory is required")
        if self.demonstrator not in DEMONSTRATORS:
            raise ValueError(f"demonstrator: must be one of {DEMONSTRATORS}, got {self.demonstrator!r}")
        if not self.topics or not all(t and t.strip("/") for t in self.topics):
            raise ValueError(f"topics: expected topic names, got {list(self.topics)}")


class DemoRecorder(Node):
    def __init__(self) -> None:
        super().__init__("demo_recorder")
        node_config = declare_config(self, RecorderNodeConfig)
        self._config = declare_config(self, RecorderConfig)
        known = {self.resolve_topic_name(rel): type_name for rel, type_name in KNOWN_TYPES.items()}
        self._wanted = [self.resolve_topic_name(t) for t in node_config.topics]  # fully qualified
        self._out = node_config.out
        self._metadata = {"suite": node_config.suite, "world": node_config.world, "seed": node_config.seed,
                          "demonstrator": node_config.demonstrator}
        self._recorder: BagRecorder | None = None
        self._subs = {}
        self._qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self._type_errors: set[str] = set()
        self._ready_pub = None
        if node_config.ready_topic:
            self._ready_pub = self.create_publisher(String, node_config.ready_topic, LATCHED)
        self._ready_sent = False
        for topic in self._wanted:
            if topic in known:
                self._subscribe(topic, known[topic])
        # Both timers on steady (wall) time: with use_sim_time a timer on the node's clock does not
        # fire before the first /clock, and sim_node's start gate waits for this node's "ready"
        # before it publishes one (the gate then timed out after 30 s).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self._discover, clock=steady)
        # Flush also when no message arrives (write() flushes only when one does).
        self.create_timer(self._config.flush_period_s, self._flush, clock=steady)
        self.get_logger().info(f"recording {len(self._wanted)} topics to {self._out} ({self._config.storage})")

    def _discover(self) -> None:
        available = dict(self.get_topic_names_and_types())
        for topic in self._wanted:
            if topic not in available:
                continue
            types = available[topic]
            if topic in self._subs:
                known = self._recorder.topics.get(topic) if self._subs[topic] is not None else None
                if known is not None and known not in types and topic not in self._type_errors:
                    self._type_errors.add(topic)
                    self.get_logger().error(f"{topic}: published as {types}, recorded as {known!r}: not recorded")
                continue
            self._subscribe(topic, types[0])
        self._announce_ready()

    def _announce_ready(self) -> None:
        """Once every topic has a matched publisher (a DDS match, not just discovery), say so."""
        if self._ready_pub is None or self._ready_sent:
            return
        subs = [self._subs.get(t) for t in self._wanted]
        if all(sub is not None and sub.get_publisher_count() >= 1 for sub in subs):
            self._ready_sent = True
            self._ready_pub.publish(String(data=f"ready: {len(subs)} topics matched"))
            self.get_logger().info(f"every recorded topic has a publisher: announced on {self._ready_pub.topic_name}")

    def _subscribe(self, topic: str, type_name: str) -> None:
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self.get_logger().error(f"{topic}: cannot record type {type_name!r}: {exc}")
            self._subs[topic] = None
            return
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

    def messages_written(self) -> int:
        return sum(self._recorder.counts.values()) if self._recorder is not None else 0

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            total = sum(self._recorder.counts.values())
            self.get_logger().info(f"closed {self._out}: {total} messages {self._recorder.counts}")


DRAIN_S = 3.0
"""After SIGINT/SIGTERM, keep writing what is already queued for at most this long [s wall] (until
0.3 s pass without a message): under load the reader queue holds samples DDS has acknowledged but
the callbacks have not written yet. NodeProcess.stop() waits 5 s before SIGKILL."""


def drain(node: DemoRecorder, executor, max_s: float = DRAIN_S) -> None:
    """Run the callbacks of messages already received, then return."""
    t_end = time.monotonic() + max_s
    idle_since = time.monotonic()
    while time.monotonic() < t_end:
        before = node.messages_written()
        executor.spin_once(timeout_sec=0.05)
        if node.messages_written() > before:
            idle_since = time.monotonic()
        elif time.monotonic() - idle_since > 0.3:
            return


def main(args=None) -> None:
    # Our own SIGINT/SIGTERM handling: rclpy's would shut the context down at once, dropping the
    # messages still queued; here the signal only ends the spin loop, then drain() writes the queue.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    node = DemoRecorder()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        drain(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
