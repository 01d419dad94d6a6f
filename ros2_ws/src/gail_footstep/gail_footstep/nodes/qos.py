"""QoS profiles the gail_footstep nodes share (one place, so that publisher and subscribers match)."""

from sim_bridge.nodes.qos import profile
from sim_bridge.topics import GAIT_STATUS

STATUS_QOS = profile(GAIT_STATUS)
"""/gait_status: reliable and deep, every event of the controller reaches the planner."""
