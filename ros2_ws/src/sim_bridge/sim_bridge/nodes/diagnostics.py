"""Rejected input, counted and reported: every node of the graph drops a bad message, keeps its
last good state, logs the drop (throttled per topic and reason) and counts it on /diagnostics.

/diagnostics (diagnostic_msgs/DiagnosticArray, as ROS 2's diagnostic_updater publishes it): once per
period_s of wall time, one DiagnosticStatus named after the node, level OK while nothing was
rejected in the last period and WARN otherwise, with one KeyValue per "<topic>: <reason>" holding
the count since the node started. A node that times its loop (sim_bridge.profiling.StageTimes,
`profile`) adds a second status, "<node>/tick_profile", level OK, with its ticks and each stage's
mean and p95 [ms per tick].
"""

from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

DIAGNOSTICS_TOPIC = "/diagnostics"


class Rejections:
    """Counts, logs and publishes a node's rejected messages (module doc)."""

    def __init__(self, node, period_s: float = 1.0, log_throttle_s: float = 2.0):
        self.node, self.log_throttle_s = node, float(log_throttle_s)
        self.counts: Counter[str] = Counter()
        self._last_published: Counter[str] = Counter()
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.profile = None
        """A sim_bridge.profiling.StageTimes to report beside the counts (None: none)."""
        # Steady (wall) time: with use_sim_time and no /clock yet a node-clock timer never fires.
        self._timer = node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def reject(self, topic: str, reason: str, detail: str = "") -> None:
        """Count one dropped message of `topic` for `reason` (a short key) and log it, throttled."""
        key = f"{topic}: {reason}"
        self.counts[key] += 1
        text = f"{topic}: dropped ({detail or reason}) [{self.counts[key]} so far]"
        self.node.get_logger().warning(text, throttle_duration_sec=self.log_throttle_s)

    def total(self) -> int:
        return sum(self.counts.values())

    def publish(self) -> None:
        status = DiagnosticStatus(name=self.node.get_name(), hardware_id="gail_footstep")
        fresh = self.counts != self._last_published
        status.level = DiagnosticStatus.WARN if fresh else DiagnosticStatus.OK
        status.message = f"{self.total()} messages rejected" if self.counts else "all input accepted"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counts.items())]
        msg = DiagnosticArray(status=[status])
        if self.profile is not None:
            msg.status.append(DiagnosticStatus(
                name=f"{self.node.get_name()}/tick_profile", hardware_id="gail_footstep", level=DiagnosticStatus.OK,
                message=f"{self.profile.ticks} ticks timed",
                values=[KeyValue(key=k, value=v) for k, v in self.profile.key_values()]))
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)
        self._last_published = Counter(self.counts)
