"""The graph's interface in one place: every topic's name, message type and QoS.

Every node, recorder, bag reader and runner takes its topic names and types from here, so that a
publisher and its subscribers cannot disagree. Pure Python (no rclpy): the cores and the bag code
read the names and type strings; sim_bridge.nodes.qos turns a Topic's QoS into an rclpy profile.

QoS: reliable, keep-last `depth` (a subscriber may ask for a deeper queue); `latched` topics are
transient-local with depth 1, as tf2's /tf_static and robot_state_publisher's /robot_description
are, so that a late subscriber still gets the last message.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim_bridge.robot.model import LEG_NAMES


@dataclass(frozen=True)
class Topic:
    """One topic of the graph."""

    name: str
    """Topic name (absolute)."""
    type: str
    """Message type, 'package/msg/Name' (rosbags and rclpy spell it the same way)."""
    depth: int = 10
    """Keep-last queue depth of the publisher and of subscribers that ask for nothing else [-]."""
    latched: bool = False
    """Transient-local durability with depth 1: a late subscriber gets the last message."""


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState")
CONTACT_FORCES = tuple(Topic(f"/contact_forces/{leg}", "geometry_msgs/msg/WrenchStamped") for leg in LEG_NAMES)
"""One per leg, in LEG_NAMES order (LF, RF, LH, RH); frame <leg>_FOOT."""
ODOM = Topic("/odom", "nav_msgs/msg/Odometry")
SCAN = Topic("/scan", "sensor_msgs/msg/LaserScan")
SIM_STATUS = Topic("/sim_status", "std_msgs/msg/String", depth=1, latched=True)
JOINT_COMMANDS = Topic("/joint_commands", "sensor_msgs/msg/JointState")
ELEVATION_MAP = Topic("/elevation_map", "sensor_msgs/msg/PointCloud2", depth=2)
FOOTSTEP_PLAN = Topic("/footstep_plan", "geometry_msgs/msg/PoseArray")
GAIT_STATUS = Topic("/gait_status", "std_msgs/msg/String", depth=100)
"""Deep: every event of the controller (set_complete, touchdown) reaches the planner."""
PLANNER_STATUS = Topic("/planner_status", "std_msgs/msg/String", depth=1, latched=True)

MAPPER_READY = Topic("/mapper_ready", "std_msgs/msg/String", depth=1, latched=True)
CONTROLLER_READY = Topic("/controller_ready", "std_msgs/msg/String", depth=1, latched=True)
POLICY_READY = Topic("/policy_ready", "std_msgs/msg/String", depth=1, latched=True)
RECORDER_READY = Topic("/recorder_ready", "std_msgs/msg/String", depth=1, latched=True)

GRAPH: dict[str, Topic] = {
    t.name: t
    for t in (
        CLOCK,
        JOINT_STATES,
        *CONTACT_FORCES,
        ODOM,
        SCAN,
        SIM_STATUS,
        JOINT_COMMANDS,
        ELEVATION_MAP,
        FOOTSTEP_PLAN,
        GAIT_STATUS,
        PLANNER_STATUS,
    )
}
"""The data topics of one episode's graph by name (the ready signals are not recorded)."""

RECORDED: tuple[str, ...] = (
    JOINT_STATES.name,
    *(t.name for t in CONTACT_FORCES),
    SCAN.name,
    ODOM.name,
    ELEVATION_MAP.name,
    FOOTSTEP_PLAN.name,
    GAIT_STATUS.name,
    CLOCK.name,
)
"""What a demonstration bag holds by default (demo_recorder, `gail-footstep record`)."""


def type_of(name: str) -> str:
    """The message type of a graph topic by name; KeyError names the topic when it is unknown."""
    try:
        return GRAPH[name].type
    except KeyError:
        raise KeyError(f"{name}: not a topic of the graph (sim_bridge.topics.GRAPH)") from None
