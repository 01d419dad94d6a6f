"""The live graph relayed to Foxglove over its WebSocket protocol (foxglove-sdk), where no RViz exists.

A ROS node subscribes raw (the CDR bytes as they went over the wire, as demo_recorder does) to the
RELAYED topics and logs each message on a foxglove Channel of the same name with message encoding
"cdr" and a "ros2msg" schema: the message definition text, as rosbag2's MCAP files carry it (from
rosbags' Jazzy type store, so no message package has to be parsed here). Foxglove decodes these as
it decodes a ROS 2 bag. Latched topics (/tf_static, /robot_description) are sent again to each
client that subscribes after they arrived, as a transient-local subscriber would receive them.

The channels are the map, the scan, TF, the URDF, the footstep markers, /gait_status, the joint
states and the odometry (`docs/foxglove_layout.json` is a Foxglove layout of them).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from sim_bridge import topics as T

RELAYED: tuple[T.Topic, ...] = (
    T.ELEVATION_MAP,
    T.SCAN,
    T.TF,
    T.TF_STATIC,
    T.ROBOT_DESCRIPTION,
    T.FOOTSTEP_MARKERS,
    T.GAIT_STATUS,
    T.JOINT_STATES,
    T.ODOM,
)
"""What `gail-footstep viz` relays (names relative to the relay node's namespace)."""


@dataclass(frozen=True)
class RelayConfig:
    """Where the Foxglove server listens."""

    host: str = "127.0.0.1"
    """Interface to bind (0.0.0.0: every interface, for a Foxglove app on another machine)."""
    port: int = 8765
    """TCP port of the WebSocket server (Foxglove's default) [-]; 0 = any free port."""

    def __post_init__(self) -> None:
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"port: must be 0-65535, got {self.port}")


def ros2msg_schema(type_name: str) -> bytes:
    """The ros2msg schema text of a message type ('pkg/msg/Name'), as rosbag2 MCAP files hold it."""
    from rosbags.typesys import Stores, get_typestore

    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(type_name, ros_version=2)
    return text.encode()


class FoxgloveRelay:
    """The relay: a foxglove WebSocket server and an rclpy node feeding it (see the module doc)."""

    def __init__(self, node, config: RelayConfig = RelayConfig(), topics: tuple[T.Topic, ...] = RELAYED):
        import foxglove
        from sim_bridge.nodes.qos import subscription_profile

        from gail_footstep.nodes.demo_recorder import message_class

        self.node = node
        self.lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self._latched_last: dict[int, tuple[bytes, int]] = {}  # channel id -> (last message, log time)
        self.channels = {}
        for topic in topics:
            name = node.resolve_topic_name(topic.rel)
            channel = foxglove.Channel(
                name, message_encoding="cdr",
                schema=foxglove.Schema(name=topic.type, encoding="ros2msg", data=ros2msg_schema(topic.type)),
            )
            self.channels[name] = channel
            self.counts[name] = 0
            node.create_subscription(message_class(topic.type), topic.rel,
                                     lambda data, n=name, t=topic: self._relay(n, t, data),
                                     subscription_profile(topic, 100), raw=True)
        relay = self

        class Listener(foxglove.websocket.ServerListener):
            def on_subscribe(self, client, channel) -> None:
                relay._resend_latched(channel.id)

        self.server = foxglove.start_server(name="gail-footstep", host=config.host, port=config.port,
                                            server_listener=Listener())

    @property
    def port(self) -> int:
        return self.server.port

    def _relay(self, name: str, topic: T.Topic, data: bytes) -> None:
        channel = self.channels[name]
        log_time = self.node.get_clock().now().nanoseconds
        channel.log(data, log_time=log_time)
        with self.lock:
            self.counts[name] += 1
            if topic.latched:
                self._latched_last[channel.id()] = (data, log_time)

    def _resend_latched(self, channel_id: int) -> None:
        with self.lock:
            last = self._latched_last.get(channel_id)
        if last is None:
            return
        for channel in self.channels.values():
            if channel.id() == channel_id:
                channel.log(last[0], log_time=last[1])

    def close(self) -> None:
        self.server.stop()
