"""Driving a Simulator on wall time, outside ROS: world selection, output schedule, pacing.

sim_node (the ROS adapter) and the benchmark (sim_bridge.bench) both use these, so the benchmark
measures the loop the node runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from sim_bridge.physics.schedule import OutputSchedule
from sim_bridge.physics.simulator import SimConfig
from sim_bridge.worlds.spec import WorldSpec, load_suite, resolve_suite_path


@dataclass(frozen=True)
class SimNodeConfig:
    """What sim_node adds to SimConfig: which world, how fast, and whether to show it."""

    suite: str = ""
    """Suite YAML file: a path, or a name looked up in the installed share/sim_bridge/worlds
    ("" = test.yaml)."""
    world: str = ""
    """Name of the world in the suite; "" = the suite's first world."""
    real_time_factor: float = 1.0
    """Sim seconds per wall second to run at [-]; 0 = as fast as possible."""
    gui: bool = False
    """Open PyBullet's own viewer (needs a display; headless otherwise)."""
    lockstep: bool = False
    """Wait, after each state publication (joint states, contacts, odometry at stamp t), for a
    /joint_commands message stamped >= t before stepping on, like Gazebo's lockstep with its
    controllers: a closed loop through ROS then sees the same command timing as in-process, at
    whatever speed the slowest participant allows (with real_time_factor 0). It engages with the
    first command, so the robot stands until a controller joins."""
    lockstep_timeout_s: float = 2.0
    """Wall seconds to wait for the controller in lockstep before stepping on anyway (with the last
    command held, and a warning), so a dead controller cannot hang the simulator [s]."""
    start_gate_topic: str = ""
    """If set, the first physics step waits for a message on each of these topics (comma-separated;
    std_msgs/String, reliable, transient local): a node that must see the simulation from its first
    step announces there that its subscriptions matched this node's publishers (sim_bridge.nodes.start_gate:
    the bag recorder's /recorder_ready, the controller's /controller_ready, the mapper's
    /mapper_ready). "" = start at once."""
    start_gate_timeout_s: float = 30.0
    """Wall seconds to wait at the start gate before starting anyway (with a warning) [s]."""

    def __post_init__(self) -> None:
        gate_topics(self.start_gate_topic)  # raises on a bad entry
        if not (self.start_gate_timeout_s > 0.0):
            raise ValueError(f"start_gate_timeout_s: must be > 0, got {self.start_gate_timeout_s}")
        if not (self.real_time_factor >= 0.0):
            raise ValueError(f"real_time_factor: must be >= 0 (0 = as fast as possible), got {self.real_time_factor}")
        if not (self.lockstep_timeout_s > 0.0):
            raise ValueError(f"lockstep_timeout_s: must be > 0, got {self.lockstep_timeout_s}")


def gate_topics(spec: str) -> list[str]:
    """The topics of a start_gate_topic value: comma-separated, blanks ignored, duplicates once,
    in order; "" = none. Names are relative (resolved in sim_node's namespace) or absolute. Raises
    ValueError naming the entry that is not a topic name."""
    topics: list[str] = []
    for part in spec.split(","):
        name = part.strip()
        if not name:
            continue
        if not name.strip("/") or "//" in name or not all(c.isalnum() or c in "/_~" for c in name):
            raise ValueError(f"start_gate_topic: {name!r} is not a topic name (e.g. controller_ready)")
        if name not in topics:
            topics.append(name)
    return topics


def resolve_world(suite_path: str, world_name: str) -> WorldSpec:
    """The world `world_name` ("" = first) of the suite `suite_path`: a path or a bare name looked up
    by worlds.spec.resolve_suite_path ("" = the installed test.yaml).

    Raises the suite loader's error (naming the file, world and key) or KeyError listing the names.
    """
    suite = load_suite(resolve_suite_path(suite_path or "test.yaml"))
    return suite.world(world_name) if world_name else suite.worlds[0]


def output_schedule(config: SimConfig) -> OutputSchedule:
    """Steps between due outputs: 'clock', 'state' (joints, contacts, odometry) and 'scan'."""
    periods = {
        "clock": config.period_steps("clock_rate_hz"),
        "state": config.period_steps("state_rate_hz"),
    }
    if config.laser_enabled:
        periods["scan"] = config.period_steps("scan_rate_hz")
    return OutputSchedule(periods)


class Pacer:
    """Holds sim time to real_time_factor x wall time (0: no waiting).

    wait_s(t_sim) is how long to wait before running past sim time t_sim: the wall time at which
    t_sim is due is wall0 + (t_sim - sim0) / rtf. When the loop falls behind by more than
    max_lag_s of wall time it re-anchors instead of running fast to catch up.
    """

    def __init__(self, real_time_factor: float, max_lag_s: float = 0.2, clock=time.monotonic):
        self.rtf = float(real_time_factor)
        self.max_lag_s = max_lag_s
        self._clock = clock
        self.restart(0.0)

    def restart(self, sim_time_s: float) -> None:
        self._wall0 = self._clock()
        self._sim0 = sim_time_s

    def wait_s(self, sim_time_s: float) -> float:
        if self.rtf <= 0.0:
            return 0.0
        wait = self._wall0 + (sim_time_s - self._sim0) / self.rtf - self._clock()
        if wait < -self.max_lag_s:
            self.restart(sim_time_s)
            return 0.0
        return max(wait, 0.0)
