"""QoS profiles the gail_footstep nodes share (one place, so that publisher and subscribers match)."""

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

STATUS_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
"""/gait_status: reliable and deep, every event of the controller reaches the planner."""
