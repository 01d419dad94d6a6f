"""The announcing side of sim_node's start gate (its start_gate_topic), for the nodes that command
the joints: swing_controller_node in footstep mode, footstep_policy_node in joint mode.

The node says "ready" once, latched, when every given subscription has matched a publisher (a DDS
match, not just discovery), so sim_node's first physics step finds its commander listening. The
check is polled on steady (wall) time: before the simulator steps there is no /clock.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from std_msgs.msg import String

from gail_footstep.nodes.expert_planner_node import LATCHED


def announce_when_matched(node, topic: str, subscriptions: list, text: str, period_s: float = 0.05):
    """Publish String(text) once on `topic` (latched) when every subscription has >= 1 matched
    publisher, checked every period_s of wall time; returns the publisher."""
    pub = node.create_publisher(String, topic, LATCHED)
    timer = None

    def poll() -> None:
        if all(sub.get_publisher_count() >= 1 for sub in subscriptions):
            pub.publish(String(data=text))
            timer.cancel()

    timer = node.create_timer(period_s, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return pub
