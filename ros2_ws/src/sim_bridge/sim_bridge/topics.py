"""The graph's interface in one place: every topic's name, message type and QoS.

Every node, recorder, bag reader and runner takes its topic names and types from here, so that a
publisher and its subscribers cannot disagree. Pure Python (no rclpy): the cores and the bag code
read the names and type strings; sim_bridge.nodes.qos turns a Topic's QoS into an rclpy profile.

Names: `name` is the topic's name in a graph in the root namespace, as bags store it; nodes create
their publishers and subscriptions with `rel`, the same name relative, so that a graph started
under `__ns:=/a` lives in /a and two robots share a domain without crosstalk. A namespaced graph
also remaps `/clock:=clock` (rclpy's time source subscribes to the absolute /clock), which
sim_bridge.processes does for every node it starts.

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
    sensor: bool = False
    """Sensor data: subscribers take it best-effort, so that a best-effort sensor-data publisher (a
    lidar driver) matches them; sim_node's reliable publisher matches a best-effort subscription too."""

    @property
    def rel(self) -> str:
        """The name relative to the node's namespace (what nodes create it with)."""
        return self.name.lstrip("/")


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState")
CONTACT_FORCES = tuple(Topic(f"/contact_forces/{leg}", "geometry_msgs/msg/WrenchStamped") for leg in LEG_NAMES)
"""One per leg, in LEG_NAMES order (LF, RF, LH, RH); frame <leg>_FOOT."""
ODOM = Topic("/odom", "nav_msgs/msg/Odometry")
SCAN = Topic("/scan", "sensor_msgs/msg/LaserScan", sensor=True)
SIM_STATUS = Topic("/sim_status", "std_msgs/msg/String", depth=1, latched=True)
JOINT_COMMANDS = Topic("/joint_commands", "sensor_msgs/msg/JointState")
ELEVATION_MAP = Topic("/elevation_map", "sensor_msgs/msg/PointCloud2", depth=2)
FOOTSTEP_PLAN = Topic("/footstep_plan", "geometry_msgs/msg/PoseArray")
GAIT_STATUS = Topic("/gait_status", "std_msgs/msg/String", depth=100)
"""Deep: every event of the controller (set_complete, touchdown) reaches the planner."""
FOOTSTEP_MARKERS = Topic("/footstep_markers", "visualization_msgs/msg/MarkerArray", depth=100)
"""For RViz and Foxglove: the accepted plan's four targets (ns "plan", half transparent) and every
touchdown (ns "touchdowns"), published by swing_controller_node."""
PLANNER_STATUS = Topic("/planner_status", "std_msgs/msg/String", depth=1, latched=True)
TEACH_EVENTS = Topic("/teach_events", "std_msgs/msg/String", depth=100, latched=True)
"""teach_node's JSON events ({"event": "undo_set", "set": k, "t"}: the person takes set k back, and
the dataset leaves its pair out); transient local, so that a late recorder still gets them all."""

TF = Topic("/tf", "tf2_msgs/msg/TFMessage", depth=100)
"""odom -> base and the 12 joints at the state rate (sim_bridge.robot.frames)."""
TF_STATIC = Topic("/tf_static", "tf2_msgs/msg/TFMessage", depth=1, latched=True)
"""The fixed frames: base -> laser, each shank -> foot (published once, latched, as tf2 does)."""
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/msg/String", depth=1, latched=True)
"""The URDF (sim_bridge.robot.urdf), latched, as robot_state_publisher publishes it."""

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
        TEACH_EVENTS,
        FOOTSTEP_MARKERS,
        TF,
        TF_STATIC,
        ROBOT_DESCRIPTION,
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
