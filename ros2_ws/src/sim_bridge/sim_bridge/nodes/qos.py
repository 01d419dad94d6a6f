"""sim_bridge.topics' QoS as rclpy profiles (the adapter side of the one topic table)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sim_bridge.topics import Topic


STATIC_LISTENER_DEPTH = 100
"""History [messages] of a /tf_static subscription, as tf2_ros's TransformListener keeps it: each
static broadcaster latches its own message, and a reader of depth 1 keeps only the newest of the
messages that arrive together (a late joiner's from several broadcasters, or a burst)."""


def profile(topic: Topic, depth: int | None = None) -> QoSProfile:
    """Reliable keep-last(depth or topic.depth); transient-local with depth (default 1) when
    topic.latched."""
    if topic.latched:
        return QoSProfile(depth=int(depth or 1), durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(
        depth=int(depth or topic.depth), history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
    )


def subscription_profile(topic: Topic, depth: int | None = None) -> QoSProfile:
    """profile(), but best-effort for sensor topics (topic.sensor), as rclpy's qos_profile_sensor_data:
    a best-effort subscription matches a best-effort lidar driver and a reliable publisher alike."""
    qos = profile(topic, depth)
    if topic.sensor:
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    return qos


LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, transient local, depth 1: a late subscriber still gets the last message."""
