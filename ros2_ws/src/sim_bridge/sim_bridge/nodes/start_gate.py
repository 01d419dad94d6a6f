"""sim_node's start gate (SimNodeConfig.start_gate_topic), both sides.

The announcing side is for the nodes that must not miss the simulation's first steps: the node
that commands the joints (swing_controller_node in footstep mode, footstep_policy_node in joint
mode), elevation_mapping_node (the start-up survey's scans make the first map) and the bag
recorder. Each says "ready" once, latched, when every given subscription has matched a publisher
(a DDS match, not just discovery). The check is polled on steady (wall) time: before the
simulator steps there is no /clock.

The waiting side is sim_node: start_gate_topic lists one or more topics (comma-separated,
physics.runner.gate_topics) and the first physics step waits until each has delivered a message.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from std_msgs.msg import String

from sim_bridge.nodes.qos import LATCHED


def announce_when_matched(node, topic: str, subscriptions: list, text: str, period_s: float = 0.05,
                          condition=None):
    """Publish String(text) once on `topic` (latched) when every subscription has >= 1 matched
    publisher and condition() (when given) is true, checked every period_s of wall time; returns
    the publisher."""
    pub = node.create_publisher(String, topic, LATCHED)
    timer = None

    def poll() -> None:
        if all(sub.get_publisher_count() >= 1 for sub in subscriptions) and (condition is None or condition()):
            pub.publish(String(data=text))
            timer.cancel()

    timer = node.create_timer(period_s, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return pub
