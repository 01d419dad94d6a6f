"""sim_bridge.topics' QoS as rclpy profiles (the adapter side of the one topic table)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sim_bridge.topics import Topic


def profile(topic: Topic, depth: int | None = None) -> QoSProfile:
    """Reliable keep-last(depth or topic.depth); transient-local with depth 1 when topic.latched."""
    if topic.latched:
        return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(
        depth=int(depth or topic.depth), history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
    )


LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, transient local, depth 1: a late subscriber still gets the last message."""
