"""One episode through the ROS graph: every node its own process, a monitor node in this process.

    rec, mon = run_episode_ros(suite_path, world_name, RosEpisodeConfig(), planner=expert_planner())

The graph (sim_bridge.processes.NodeProcess, `ros2 run` per node, always stopped) is
launch/demo.launch.yaml's (graph_specs), with the episode's parameters on top:
  elevation_mapping_node, swing_controller_node (its terrain is /elevation_map), the
  footstep planner (a NodeSpec: expert_planner_node by default; footstep_policy_node with
  `policy:=PATH`), any `extra_nodes` (e.g. demo_recorder with `out:=BAG`), and last sim_node
  (real_time_factor as configured, 0 = as fast as it goes). Every node but sim_node runs with
  use_sim_time. sim_node starts only once the other nodes are in the graph, so the robot is not left
  standing for long while they start, and its first step waits at its start gate
  (SimNodeConfig.start_gate_topic) for the controller's and the mapper's "ready" (their
  subscriptions matched its publishers); the episode clock starts at the controller's first "ready"
  /gait_status (sim_time_s and max_sim_time_s count from there; inproc counts from its first tick).

Joint mode (issue 7): a planner NodeSpec with joint_commands=True (policy_planner sets it when the
policy file says action = "joint") publishes /joint_commands itself, so the graph runs WITHOUT
swing_controller_node (two publishers of /joint_commands would fight over the robot): sim_node
(its start gate is the policy node's "ready", so it does not free-run before the policy's state
subscriptions are matched; lockstep engages at the first command), elevation_mapping_node,
footstep_policy_node.
The episode clock then starts at the policy's first decision (its /planner_status with sets_sent
>= 1; it needs a map, so the standing before the first map is not scored; inproc starts after a
0.3 s warm-up with a map), and the touchdowns (edge distances) come from the contact forces,
ContactTouchdowns (no /gait_status events): the rule the
joint physics env uses, so `--via ros` and `--via inproc` records of a joint policy agree in keys
and definitions.

The monitor (this process) subscribes /joint_states, /odom, /contact_forces/<LEG> (one sample per
state stamp, closed_loop.InputSync), /sim_status (the simulator's latched fall flag), /gait_status
(touchdown events) and /planner_status ("done"), and feeds the same EpisodeMonitor that
evaluation/inproc.py feeds, so `record()` has the same keys and definitions. The episode ends when
the robot fell or stalled, after max_sim_time_s, hold_after_done_s after the planner said done, or
traversed_grace_s after traversing (for planners that never say done). The node processes'
environment (ROS_DOMAIN_ID ...) is this process's.

The module is over 400 lines because the node specs, the graph's start order and gates, the
monitor node and the teardown are one lifecycle: each part depends on the others' timing.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from elevation_map.core import MapperNodeConfig
from gail_footstep import conversions as cv
from gail_footstep.closed_loop import InputSync, course_goal_x, feet_in_odom
from gail_footstep.evaluation.metrics import ContactTouchdowns, EpisodeMonitor, MonitorConfig
from sim_bridge.processes import NodeProcess, wait_for
from sim_bridge import topics as T
from sim_bridge.nodes.qos import profile
from sim_bridge.physics.runner import gate_topics, resolve_world
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES
from sim_bridge.robot.transforms import quat_to_matrix
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.nodes.spinner import Spinner


@dataclass(frozen=True)
class NodeSpec:
    """A node process of the graph: `ros2 run package executable --ros-args -p k:=v ...`."""

    package: str
    executable: str
    params: dict = field(default_factory=dict)
    node_name: str = ""
    """Wait for this node name in the graph before starting sim_node ("" = do not wait)."""
    nice: int = 0
    """Niceness added to the process (its threads inherit it) [-]."""
    joint_commands: bool = False
    """The node publishes /joint_commands itself (a joint-mode policy): the graph runs without
    swing_controller_node and the episode clock starts at its first decision (/planner_status)."""
    privileged: bool = False
    """The planner reads the world's exact geometry (the scripted expert, the demonstrator): it is
    given suite and world. Any other planner is given only the course's goal (goal_x_m)."""
    ros_args: tuple = ()
    """--ros-args before the -p values (a launch file's --params-file, node name, remaps)."""


def expert_planner(**params) -> NodeSpec:
    """The scripted expert as the graph's planner (suite and world are added by the runner)."""
    return NodeSpec("gail_footstep", "expert_planner_node", dict(params), node_name="expert_planner_node",
                    privileged=True)


def policy_planner(policy: str, **params) -> NodeSpec:
    """The learned policy (footstep_policy_node, `policy:=` a path or a shipped name) as the planner;
    the policy file's mode decides whether it drives the joints itself (joint_commands)."""
    from gail_footstep.learning.joint_policy import policy_mode
    from gail_footstep.learning.policy import resolve_policy_path
    from gail_footstep.learning.runners.checkpoint import load_policy

    joint = policy_mode(load_policy(resolve_policy_path(policy, None))) == "joint"
    return NodeSpec("gail_footstep", "footstep_policy_node", {"policy": policy, **params},
                    node_name="footstep_policy_node", joint_commands=joint)


def demo_recorder(out: str, suite: str = "", world: str = "", seed: int = 0, **params) -> NodeSpec:
    """demo_recorder writing the episode's bag to `out` (must not exist), for `extra_nodes`; sim_node
    starts once it is in the graph. The recorder subscribes its topics of known type (the default
    list) at start, so sim_node's publishers match it as they are created (see demo_recorder)."""
    return NodeSpec(
        "gail_footstep", "demo_recorder", {"out": out, "suite": suite, "world": world, "seed": seed, **params},
        node_name="demo_recorder",
    )


@dataclass(frozen=True)
class RosEpisodeConfig:
    """Limits and settings of one episode through the ROS graph."""

    lockstep: bool = True
    """sim_node waits for the controller's command of each state tick before stepping on
    (SimNodeConfig.lockstep): the graph then sees in-process command timing and runs as fast as its
    slowest node allows. Off, sim_node free-runs at real_time_factor and commands arrive late in sim
    time (without lockstep at real_time_factor 0, ~2.5x real time on a loaded 2-core machine,
    commands were up to 0.1-0.3 s of sim time late (p95) and the crawl fell)."""
    real_time_factor: float = 0.0
    """sim_node's pacing [-]; 0 = as fast as possible (with lockstep: as fast as the controller)."""
    max_sim_time_s: float = 600.0
    """The episode ends after this much sim time from the controller's first ready status [s]."""
    hold_after_done_s: float = 1.0
    """Sim time the robot keeps standing after the planner reported done [s] (as inproc)."""
    traversed_grace_s: float = 20.0
    """End this long after traversing even when the planner never reports done [s of sim time]."""
    background_nice: int = 10
    """Niceness of sim_node and elevation_mapping_node: with real_time_factor 0 the simulator then
    only runs ahead on CPU the controller and the planner do not need (fewer late commands) [-]."""
    laser_enabled: bool = True
    """sim_node's laser (the mapper needs it; the expert does not)."""
    startup_timeout_s: float = 90.0
    """Wall time for the nodes to appear and the controller to report ready [s]."""
    wall_timeout_s: float = 3600.0
    """Wall-time limit of the episode after startup [s]; the record then ends where it is."""
    controller_params: dict = field(default_factory=dict)
    """Extra -p parameters of swing_controller_node (e.g. CrawlConfig values, given the planner too)."""
    sim_params: dict = field(default_factory=dict)
    """Extra -p parameters of sim_node (e.g. `seed`: the laser noise seed of the episode)."""
    mapper_params: dict = field(default_factory=dict)
    """Extra -p parameters of elevation_mapping_node (e.g. `publish_rate_hz` when recording)."""
    log_dir: str | None = None
    """Directory for the node logs (None: the system temp dir)."""
    namespace: str = ""
    """ROS namespace of the whole graph, e.g. "/robot_a" ("" = the root): episodes in different
    namespaces run side by side in one domain (sim_bridge.processes.NodeProcess)."""

    def __post_init__(self) -> None:
        for name in ("max_sim_time_s", "startup_timeout_s", "wall_timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if not self.real_time_factor >= 0.0:
            raise ValueError(f"real_time_factor: must be >= 0, got {self.real_time_factor}")
        if self.namespace and not (self.namespace.startswith("/") and self.namespace.strip("/")):
            raise ValueError(f"namespace: expected an absolute namespace such as /robot_a, got {self.namespace!r}")


class GraphFailure(RuntimeError):
    """A node died or the graph did not come up; the message carries the node's log tail."""


class _Monitor:
    """The evaluate process's node: state samples -> EpisodeMonitor (see the module docstring)."""

    def __init__(self, context: Context, geometry, monitor: MonitorConfig, joint_mode: bool = False,
                 namespace: str = ""):
        self.node = rclpy.create_node("episode_monitor", context=context, namespace=namespace)
        self.mon = EpisodeMonitor(geometry, monitor)
        # Joint mode: no controller, so no ready status and no touchdown events (module doc).
        self.touchdowns = ContactTouchdowns(monitor.contact_threshold_n) if joint_mode else None
        self.lock = threading.Lock()
        self.sync = InputSync(0.01, 0.03)
        self.q = self.p_base = self.q_base = None
        self.forces = np.zeros(len(LEG_NAMES))
        self.sim_fell, self.fall_reason = False, ""
        self.t_ready: float | None = None
        self.t_now = 0.0
        self.t_done: float | None = None
        self.t_traversed: float | None = None
        self.planner_status: dict = {}
        """The planner's latest /planner_status body."""
        self.status_count = 0
        n = self.node
        n.create_subscription(JointState, T.JOINT_STATES.rel, self._on_joints, 50)
        n.create_subscription(Odometry, T.ODOM.rel, self._on_odom, 50)
        for i, topic in enumerate(T.CONTACT_FORCES):
            n.create_subscription(WrenchStamped, topic.rel, lambda m, i=i: self._on_contact(i, m), 50)
        n.create_subscription(String, T.SIM_STATUS.rel, self._on_sim_status, profile(T.SIM_STATUS))
        n.create_subscription(String, T.GAIT_STATUS.rel, self._on_gait_status, profile(T.GAIT_STATUS))
        n.create_subscription(String, T.PLANNER_STATUS.rel, self._on_planner_status, profile(T.PLANNER_STATUS))
        n.create_subscription(JointState, T.JOINT_COMMANDS.rel, self._on_command, 50)
        self.command_lags_s: list[float] = []

    def _on_command(self, msg):
        # Sim time between the state a command was computed from and the newest state seen here.
        self.command_lags_s.append(self.t_now - 1e-9 * _ns(msg.header.stamp))
        q_cmd, _ = cv.joint_positions(msg)  # joint-target jerk (metrics.py), on the monitor's clock
        with self.lock:
            if q_cmd is not None and self.t_ready is not None:
                self.mon.command(1e-9 * _ns(msg.header.stamp) - self.t_ready, q_cmd)

    def _on_joints(self, msg):
        q, _ = cv.joint_positions(msg)
        if q is not None:
            self.q = q
            self._maybe_sample(self.sync.update("joints", _ns(msg.header.stamp)))

    def _on_odom(self, msg):
        self.p_base, self.q_base = cv.odom_pose(msg)
        self._maybe_sample(self.sync.update("odom", _ns(msg.header.stamp)))

    def _on_contact(self, leg, msg):
        self.forces[leg] = msg.wrench.force.z
        self._maybe_sample(self.sync.update(leg, _ns(msg.header.stamp)))

    def _on_sim_status(self, msg):
        if msg.data.startswith("fell"):
            self.sim_fell, self.fall_reason = True, msg.data.partition(":")[2].strip()

    def _on_gait_status(self, msg):
        status, _ = cv.parse_gait_status(msg)
        if status is None:
            return
        with self.lock:
            self.status_count += 1
            if self.t_ready is None and status["ready"]:
                self.t_ready = float(status["t"])
            for ev in status["events"]:
                if ev.get("event") == "touchdown" and self.t_ready is not None:
                    self.mon.touchdown(ev["leg"], ev["p_world_foot"], float(ev["t"]) - self.t_ready)

    def _on_planner_status(self, msg):
        body = cv.parse_planner_status(msg)
        if body and self.touchdowns is not None and self.t_ready is None and body.get("sets_sent", 0) >= 1:
            with self.lock:  # joint mode: the clock starts at the policy's first decision
                self.t_ready = float(body["t"])
        if body:
            self.planner_status = body
        if body and body["done"] and self.t_done is None:
            self.t_done = self.t_now

    def _maybe_sample(self, t_ns):
        if t_ns is None:
            return
        with self.lock:
            self.t_now = 1e-9 * t_ns
            if self.t_ready is None:
                return
            t = self.t_now - self.t_ready
            p_feet = feet_in_odom(self.p_base, quat_to_matrix(self.q_base), fk_all(self.q, ANYMAL_B))
            self.mon.sample(t, self.p_base, self.q_base, p_feet, self.forces.copy(), self.sim_fell, self.fall_reason)
            if self.touchdowns is not None:
                for leg in self.touchdowns.update(t, self.forces):
                    self.mon.touchdown(LEG_NAMES[leg], p_feet[leg], t)
            if self.mon.traversed and self.t_traversed is None:
                self.t_traversed = self.t_now

    def ended(self, cfg: RosEpisodeConfig) -> str:
        """'' while the episode runs, else why it ended."""
        with self.lock:
            m = self.mon
            if self.t_ready is None:
                return ""
            if m.fell:
                return f"fell ({m.fall_reason})"
            if m.stalled:
                return "stalled"
            if m.sim_time_s >= cfg.max_sim_time_s:
                return "max sim time"
            if self.t_done is not None and self.t_now - self.t_done >= cfg.hold_after_done_s:
                return "planner done"
            if self.t_traversed is not None and self.t_now - self.t_traversed >= cfg.traversed_grace_s:
                return "traversed (planner not done)"
            return ""


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def run_episode_ros(
    suite_path: str,
    world_name: str,
    config: RosEpisodeConfig = RosEpisodeConfig(),
    planner: NodeSpec | None = None,
    extra_nodes: list[NodeSpec] | tuple = (),
    monitor: MonitorConfig = MonitorConfig(),
    log=print,
    on_progress=None,
) -> tuple[dict, EpisodeMonitor]:
    """Run one world of a suite through the graph; returns (the per-world record, the monitor).

    `planner` publishes /footstep_plan (default: expert_planner(), given suite and world), or, with
    planner.joint_commands, /joint_commands (no swing_controller_node then; module doc);
    `extra_nodes` start with the graph (before sim_node) and stop with it, e.g.
    NodeSpec("gail_footstep", "demo_recorder", {"out": bag_dir, "suite": ..., "world": ...}).
    `on_progress(monitor)`, if given, is called about every 0.1 s of wall time during the episode
    (under the monitor's lock) for progress displays.
    Raises GraphFailure when a node dies or the graph does not come up in startup_timeout_s.
    """
    wall0 = time.perf_counter()
    suite_path = os.fspath(suite_path)
    world = resolve_world(suite_path, world_name)
    geometry = TerrainGeometry.from_spec(world)
    where = {"suite": suite_path, "world": world.name}
    planner = planner or expert_planner()
    sim_spec, *specs = graph_specs(planner, config, where, geometry)
    specs += list(extra_nodes)
    ready_what = (
        "the policy's first decision (/planner_status)"
        if planner.joint_commands
        else "the controller's first ready /gait_status"
    )
    context = Context()
    # No rclpy signal handler: Ctrl-C must raise KeyboardInterrupt here (rclpy's would only shut
    # the context down and leave this loop waiting), and SIGTERM raises SystemExit, so that the
    # `finally` below stops every node process either way (they run in their own sessions and
    # get neither signal from a terminal).
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    procs: list[NodeProcess] = []
    mon = None
    spinner = None
    restore_term = _raise_on_sigterm()
    try:
        mon = _Monitor(context, geometry, monitor, joint_mode=planner.joint_commands, namespace=config.namespace)
        executor.add_node(mon.node)
        spinner = Spinner(executor, name="episode_monitor").start()
        for s in specs:
            procs.append(_start(s, {"use_sim_time": True, **s.params}, config.log_dir, config.namespace))
        wanted = {s.node_name for s in specs if s.node_name}
        _wait(
            lambda: wanted <= set(mon.node.get_node_names()), config.startup_timeout_s, procs, f"nodes {sorted(wanted)}"
        )
        procs.append(_start(sim_spec, sim_spec.params, config.log_dir, config.namespace))
        _wait(lambda: mon.t_ready is not None, config.startup_timeout_s, procs, ready_what)
        log(f"[ros] {world.name}: graph up after {time.perf_counter() - wall0:.1f} s wall, "
            f"{'policy driving' if planner.joint_commands else 'controller ready'} at sim t = {mon.t_ready:.2f} s")
        deadline = time.monotonic() + config.wall_timeout_s
        reason = ""
        while not reason:
            time.sleep(0.1)
            _check_alive(procs)
            reason = mon.ended(config)
            if on_progress is not None:
                with mon.lock:
                    on_progress(mon.mon)
            if time.monotonic() > deadline:
                reason = f"wall timeout ({config.wall_timeout_s} s)"
        lags = np.asarray(mon.command_lags_s[10:] or [np.nan])
        log(f"[ros] {world.name}: episode ended: {reason} at sim t = {mon.mon.sim_time_s:.2f} s; "
            f"command lag (sim time) median {np.median(lags):.3f} s, p95 {np.percentile(lags, 95):.3f} s, "
            f"{len(mon.command_lags_s)} commands")
    finally:
        for p in reversed(procs):
            p.stop()
        if spinner is not None:
            spinner.stop()
        executor.shutdown()
        if mon is not None:
            mon.node.destroy_node()
        context.try_shutdown()
        restore_term()
    with mon.lock:
        record = mon.mon.record(time.perf_counter() - wall0)
        if mon.planner_status.get("abandoned"):  # teach_node: the person reset the world
            record["abandoned"] = True
        return record, mon.mon


DEMO_LAUNCH = ("gail_footstep", "demo.launch.yaml")
"""The launch file the runner's graphs come from: <share>/gail_footstep/launch/demo.launch.yaml."""
TEACH_LAUNCH = ("gail_footstep", "teach.launch.yaml")
"""The teaching graph's file (planner teach_node: `gail-footstep teach`)."""


def graph_specs(planner: NodeSpec, config: RosEpisodeConfig, where: dict, geometry,
                launch_file: str | None = None) -> list[NodeSpec]:
    """The graph of launch/demo.launch.yaml (sim_node first, then the robot's nodes, in the file's
    order), read with sim_bridge.launch_files as `ros2 launch` would run it, for this episode:
    the file's nodes, parameters file, use_sim_time and conditions (expert:= for the expert,
    joint_mode:= drops the swing controller), then the runner's -p values on top (the episode's
    pacing, lockstep, start gate, the planner's own and config's controller/mapper/sim params).
    launch_file: another file of the same arguments (default: the installed demo file)."""
    from ament_index_python.packages import get_package_share_directory

    from sim_bridge.launch_files import load

    teach = planner.executable == "teach_node"
    if planner.executable not in ("expert_planner_node", "footstep_policy_node", "teach_node"):
        raise ValueError(f"planner: {planner.executable} is none of the launch files' planners "
                         "(expert_planner_node, footstep_policy_node in demo.launch.yaml; teach_node in "
                         "teach.launch.yaml)")
    package, name = TEACH_LAUNCH if teach else DEMO_LAUNCH
    path = launch_file or os.path.join(get_package_share_directory(package), "launch", name)
    params = dict(planner.params) if teach else planner_params(planner, where, geometry)
    args = {"suite": where["suite"], "world": where["world"]}
    if not teach:
        args.update(expert=str(planner.executable == "expert_planner_node").lower(),
                    joint_mode=str(planner.joint_commands).lower())
    if "policy" in params:
        args["policy"] = str(params["policy"])
    overrides = {
        "sim_node": {**where, "real_time_factor": config.real_time_factor, "lockstep": config.lockstep,
                     "laser_enabled": config.laser_enabled, **config.sim_params,
                     "start_gate_topic": sim_start_gate(planner, config)},
        "elevation_mapping_node": dict(config.mapper_params),
        "swing_controller_node": dict(config.controller_params),
        planner.executable: params,
    }
    nice = {"sim_node": config.background_nice, "elevation_mapping_node": config.background_nice}
    specs = [
        NodeSpec(n.package, n.executable, {**n.params, **overrides.get(n.executable, {})},
                 "" if n.executable == "sim_node" else (n.name or n.executable), nice.get(n.executable, 0),
                 ros_args=tuple(n.ros_args()))
        for n in load(path, args)
    ]
    if [s.executable for s in specs[:1]] != ["sim_node"]:
        raise ValueError(f"{path}: expected sim_node as the first node, got {[s.executable for s in specs]}")
    return specs


def planner_params(planner: NodeSpec, where: dict, geometry) -> dict:
    """The planner's -p parameters: the world (suite, world) for the privileged expert, only the
    course's goal for any other planner (it sees the terrain on /elevation_map), then its own."""
    return {**(where if planner.privileged else {"goal_x_m": course_goal_x(geometry)}), **planner.params}


def _raise_on_sigterm():
    """While an episode runs in the main thread, SIGTERM raises SystemExit(143) (Python's default
    is to die without running `finally`, leaving the node processes behind); returns the undo."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def on_term(signum, frame):
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, on_term)
    return lambda: signal.signal(signal.SIGTERM, previous)


def sim_start_gate(planner: NodeSpec, config: RosEpisodeConfig) -> str:
    """sim_node's start_gate_topic for this graph. The first step waits for the node that commands
    the joints to have matched its state subscriptions: the policy node (joint mode) or
    swing_controller_node (footstep mode; without it sim_node stood 7-46 s of sim time before the
    first command under load); and for the mapper, so that the first map holds the start-up survey
    (unless mapper_params sets ready_topic ""). sim_params' own start_gate_topic (the recorder's)
    is added to these."""
    return ",".join(gate_topics(",".join([
        _policy_ready_topic() if planner.joint_commands else _controller_ready_topic(),
        str(config.mapper_params.get("ready_topic", MapperNodeConfig.ready_topic)),
        str(config.sim_params.get("start_gate_topic", "")),
    ])))


def _controller_ready_topic() -> str:
    from gail_footstep.nodes.swing_controller_node import CONTROLLER_READY_TOPIC

    return CONTROLLER_READY_TOPIC


def _policy_ready_topic() -> str:
    from gail_footstep.nodes.footstep_policy_node import POLICY_READY_TOPIC

    return POLICY_READY_TOPIC


def _start(spec: NodeSpec, params: dict, log_dir: str | None, namespace: str = "") -> NodeProcess:
    proc = NodeProcess(spec.package, spec.executable, params, ros_args=list(spec.ros_args), log_dir=log_dir,
                       namespace=namespace)
    if spec.nice:
        # The `ros2 run` stand-in execs the node in this pid; threads created later inherit the value.
        try:
            os.setpriority(os.PRIO_PROCESS, proc.proc.pid, os.getpriority(os.PRIO_PROCESS, 0) + spec.nice)
        except OSError:
            pass
    return proc


def _check_alive(procs: list[NodeProcess]) -> None:
    for p in procs:
        if not p.alive():
            raise GraphFailure(f"{p.name} exited with {p.proc.returncode}; log tail:\n{p.output()[-3000:]}")


def _wait(predicate, timeout_s: float, procs: list[NodeProcess], what: str) -> None:
    def ok():
        _check_alive(procs)
        return predicate()

    if not wait_for(ok, timeout_s, period_s=0.1):
        logs = "\n".join(f"--- {p.name}:\n{p.output()[-1500:]}" for p in procs)
        raise GraphFailure(f"timed out after {timeout_s} s waiting for {what}\n{logs}")
