"""sim_node: the PyBullet simulation published over ROS 2 (a thin adapter over physics.Simulator).

Publishes (stamps are sim time; /clock never goes backwards, also not across /reset):
  /clock                     rosgraph_msgs/Clock        clock_rate_hz (200 Hz)
  /joint_states              sensor_msgs/JointState     state_rate_hz (100 Hz), LF_HAA ... RH_KFE
  /contact_forces/<LEG>      geometry_msgs/WrenchStamped state_rate_hz, force.z = normal force [N]
  /odom                      nav_msgs/Odometry          state_rate_hz, odom -> base, twist in base
  /scan                      sensor_msgs/LaserScan      scan_rate_hz (40 Hz), frame laser
  /tf                        tf2_msgs/TFMessage         state_rate_hz: odom -> base and the 12 joints
  /tf_static                 tf2_msgs/TFMessage         once, latched: base -> laser, <LEG>_SHANK -> <LEG>_FOOT
  /robot_description         std_msgs/String            once, latched: the URDF (as robot_state_publisher)
  /sim_status                std_msgs/String            on events ("ready ...", "reset ...", "fell: ...");
                                                        transient local, so late joiners get the last
Subscribes /joint_commands (sensor_msgs/JointState position targets by joint name, any subset);
           start_gate_topic when set (std_msgs/String, transient local; one or more topics,
           comma-separated): the first step waits until each has delivered a message.
Service reset (std_srvs/Trigger): back to the world's start pose in the nominal stance.
Every name is relative to the node's namespace (sim_bridge.topics).
Parameters: every field of SimConfig and SimNodeConfig, under the same name and default.

The physics runs in the main thread on wall time (paced to real_time_factor); ROS callbacks run in
an executor thread and hand their data over by reference (a new command array, a reset request
that the physics thread carries out between two chunks). The node's own clock is wall time (it is
the sim-time source); everything it stamps is sim time. Without lockstep nothing waits for the
other nodes: at real_time_factor 0 (or any factor they cannot keep up with) closed loops see their
commands late in sim time, so closed-loop runs should use a factor the graph keeps up with or
lockstep. With start_gate_topic the first step waits for the "ready" of each node that must see
the simulation from its first step: a recorder, the controller, the mapper (sim_bridge.nodes.start_gate;
this node's publishers are created before that, so those nodes can match them first).
"""

from __future__ import annotations

import sys
import threading
import time

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from sim_bridge import conversions as cv
from sim_bridge import topics as T
from sim_bridge.params import declare_config, spin_until_shutdown
from sim_bridge.profiling import StageTimes
from sim_bridge.physics.runner import Pacer, SimNodeConfig, gate_topics, output_schedule, resolve_world
from sim_bridge.physics.simulator import SimConfig, Simulator
from sim_bridge.robot.frames import static_transforms
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES
from sim_bridge.robot.urdf import build_urdf
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge.nodes.start_gate import LATCHED


QUEUE_DEPTH = 2000
"""Publisher history [messages]: 10 s of /clock at 200 Hz."""


TICK_STAGES = ("physics", "laser", "clock_scan_publish", "state_publish", "lockstep_wait",
               "command_dds")
"""sim_node's stages of one state tick (its profile on /diagnostics): the physics steps since the
last tick, the laser's ray casting when a scan is due, publishing /clock and /scan when due, the
state (/joint_states, contacts, /odom, /tf), waiting for the tick's command, and the command's
DDS hop from the controller's publish (which lies within the wait)."""


class SimNode(Node):
    def __init__(self):
        super().__init__("sim_node")
        self.sim_config = declare_config(self, SimConfig)
        self.node_config = declare_config(self, SimNodeConfig)
        world = resolve_world(self.node_config.suite, self.node_config.world)
        self.sim = Simulator(world, self.sim_config, gui=self.node_config.gui)
        if self.node_config.gui and not self.sim.gui_active:
            self.get_logger().warning("gui: no display (DISPLAY unset); running headless")
        self.schedule = output_schedule(self.sim_config)
        self.pacer = Pacer(self.node_config.real_time_factor)
        self._reset_request: threading.Event | None = None
        self._t_offset_s = 0.0  # published time = offset + sim.time_s (monotonic across resets)
        self._commanded = self._applied = self.sim.joint_targets()
        self._bad_commands = 0
        self.rejections = Rejections(self)
        # The lockstep tick profile (docs/BENCHMARKS.md): wall time per state tick of each stage;
        # command_dds is the controller's publish -> this node's callback (the DDS hop back).
        self.profile = StageTimes(TICK_STAGES)
        self.rejections.profile = self.profile
        self._fall_reported = False
        # Lockstep: the stamp [ns] of the newest good command, and a condition to wait on it.
        self._command_stamp_ns = -1
        self._command_arrived = threading.Condition()
        self._lockstep_timeouts = 0

        # A deep history: a reliable subscriber that lags (the bag recorder with the physics as fast
        # as it goes) can still get every sample resent; depth 10 lost up to 2.7 s of /clock.
        depth = QUEUE_DEPTH
        self.pub_clock = self.create_publisher(Clock, T.CLOCK.rel, depth)
        self.pub_joints = self.create_publisher(JointState, T.JOINT_STATES.rel, depth)
        self.pub_contacts = [self.create_publisher(WrenchStamped, t.rel, depth) for t in T.CONTACT_FORCES]
        self.pub_odom = self.create_publisher(Odometry, T.ODOM.rel, depth)
        self.pub_scan = self.create_publisher(LaserScan, T.SCAN.rel, depth)
        self.pub_status = self.create_publisher(String, T.SIM_STATUS.rel, LATCHED)
        self.pub_tf = self.create_publisher(TFMessage, T.TF.rel, depth)
        self.pub_tf_static = self.create_publisher(TFMessage, T.TF_STATIC.rel, LATCHED)
        self.pub_description = self.create_publisher(String, T.ROBOT_DESCRIPTION.rel, LATCHED)
        self.create_subscription(JointState, T.JOINT_COMMANDS.rel, self._on_command, T.JOINT_COMMANDS.depth)
        self.start_gate = threading.Event()
        # topics not heard from yet, fully qualified (relative names resolve in this node's namespace)
        self._gate_waiting = [self.resolve_topic_name(t) for t in gate_topics(self.node_config.start_gate_topic)]
        self._gate_lock = threading.Lock()
        for topic in self._gate_waiting:
            self.create_subscription(String, topic, lambda msg, topic=topic: self._on_start_gate(topic, msg), LATCHED)
        if not self._gate_waiting:
            self.start_gate.set()
        self.create_service(Trigger, "reset", self._on_reset)

        self.msg_clock = Clock()
        self.msg_joints = cv.joint_state_msg()
        self.msg_contacts = [cv.contact_msg(leg) for leg in LEG_NAMES]
        self.msg_odom = cv.odometry_msg()
        self.msg_scan = cv.laser_scan_msg(self.sim.laser_config, self.sim_config.scan_rate_hz)
        self.tf_packer = cv.TfStatePacker(ANYMAL_B.nominal_joint_positions())  # /tf as bytes (its docstring)
        self.pub_tf_static.publish(cv.tf_message(static_transforms(), 0.0))
        self.pub_description.publish(String(data=build_urdf()))
        c = self.sim_config
        self.get_logger().info(
            f"physics {1.0 / c.time_step_s:g} Hz, real_time_factor {self.node_config.real_time_factor:g} "
            f"(0 = as fast as possible); /clock {c.clock_rate_hz:g} Hz, joint states/contacts/odom "
            f"{c.state_rate_hz:g} Hz, /scan {c.scan_rate_hz:g} Hz" + ("" if c.laser_enabled else " (laser off)")
        )
        self._status(f"ready: world '{world.name}', seed {self.sim.seed}")

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _on_command(self, msg: JointState, info: dict) -> None:
        """info: rclpy's MessageInfo (source_timestamp: the publisher's, received_timestamp: the
        middleware's reception here, both ns of the system clock)."""
        sent, received = info.get("source_timestamp") or 0, info.get("received_timestamp") or 0
        if 0 < sent <= received:
            self.profile.add("command_dds", 1e-9 * (received - sent))
        q, problem = cv.merge_joint_command(msg.name, msg.position, self._commanded)
        if q is None:
            self._bad_commands += 1
            self.rejections.reject(T.JOINT_COMMANDS.name, "malformed", f"{problem}; holding the last good command")
            return
        with self._command_arrived:
            self._commanded = q
            self._command_stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            self._command_arrived.notify()

    def _on_start_gate(self, topic: str, msg: String) -> None:
        with self._gate_lock:
            if topic not in self._gate_waiting:
                return
            self._gate_waiting.remove(topic)
            left = list(self._gate_waiting)
        self.get_logger().info(
            f"{topic}: '{msg.data[:200]}'; " + (f"still waiting for {', '.join(left)}" if left else "starting")
        )
        if not left:
            self.start_gate.set()

    def wait_at_start_gate(self) -> None:
        """Before the first step: wait for the start gate message (SimNodeConfig.start_gate_topic)."""
        nc = self.node_config
        deadline = time.monotonic() + nc.start_gate_timeout_s
        while not self.start_gate.wait(timeout=0.05):
            if not rclpy.ok():  # shut down (SIGINT/SIGTERM) while waiting
                return
            if time.monotonic() > deadline:
                with self._gate_lock:
                    left = ", ".join(self._gate_waiting)
                self.get_logger().warning(
                    f"start gate: nothing on {left} within {nc.start_gate_timeout_s} s; starting anyway"
                )
                return

    def _on_reset(self, request, response):
        # The physics thread does the reset between two chunks; this callback waits for it.
        done = threading.Event()
        self._reset_request = done
        response.success = done.wait(timeout=30.0)
        response.message = f"reset to the start of '{self.sim.world.name}'" if response.success else "reset timed out"
        return response

    def _status(self, text: str) -> None:
        self.get_logger().info(text)
        self.pub_status.publish(String(data=text))

    # ------------------------------------------------------------------ physics loop (main thread)
    def run_chunk(self) -> float:
        """Step to the next due output, publish it; returns the wall seconds to wait after."""
        sim = self.sim
        if self._reset_request is not None:
            self._reset()
        if self._commanded is not self._applied:
            self._applied = self._commanded
            sim.set_joint_targets(self._applied)
        n, due = self.schedule.next_chunk(sim.step_count)
        prof, t0 = self.profile, time.perf_counter()
        sim.step(n)
        t = cv.stamp(self._t_offset_s + sim.time_s)
        t1 = time.perf_counter()
        prof.add("physics", t1 - t0)
        if "clock" in due:
            self.msg_clock.clock = t
            self.pub_clock.publish(self.msg_clock)
        laser_s = 0.0
        if "scan" in due:
            ranges = sim.laser_scan()
            laser_s = time.perf_counter() - t1
            self.pub_scan.publish(cv.fill_laser_scan(self.msg_scan, t, ranges))
        t2 = time.perf_counter()
        prof.add("laser", laser_s)
        prof.add("clock_scan_publish", t2 - t1 - laser_s)
        if "state" in due:
            self._publish_state(t)
            t3 = time.perf_counter()
            prof.add("state_publish", t3 - t2)
            if self.node_config.lockstep:
                self._wait_for_command(t.sec * 1_000_000_000 + t.nanosec)
                prof.add("lockstep_wait", time.perf_counter() - t3)
            prof.tick()
        return self.pacer.wait_s(sim.time_s)

    def _wait_for_command(self, t_ns: int) -> None:
        """Lockstep: block until a command stamped >= t_ns arrived (engaged after the first one)."""
        with self._command_arrived:
            if self._command_stamp_ns < 0:
                return
            ok = self._command_arrived.wait_for(
                lambda: self._command_stamp_ns >= t_ns or not rclpy.ok(), timeout=self.node_config.lockstep_timeout_s
            )
        if not ok:
            self._lockstep_timeouts += 1
            self.get_logger().warning(
                f"lockstep: no /joint_commands for t = {t_ns * 1e-9:.3f} s within "
                f"{self.node_config.lockstep_timeout_s} s; stepping on with the last command "
                f"[{self._lockstep_timeouts} time-outs so far]",
                throttle_duration_sec=1.0,
            )

    def _reset(self) -> None:
        self._t_offset_s += self.sim.time_s + self.sim_config.time_step_s
        self.sim.reset()
        self._commanded = self._applied = self.sim.joint_targets()
        self._fall_reported = False
        self.pacer.restart(self.sim.time_s)
        self._status(f"reset to the start of '{self.sim.world.name}'")
        request, self._reset_request = self._reset_request, None
        request.set()

    def _publish_state(self, t) -> None:
        sim = self.sim
        q_joints, qd_joints, tau_joints = sim.joint_state()
        self.pub_joints.publish(cv.fill_joint_state(self.msg_joints, t, q_joints, qd_joints, tau_joints))
        for pub, msg, f in zip(self.pub_contacts, self.msg_contacts, sim.foot_contact_forces()):
            msg.header.stamp = t
            msg.wrench.force.z = float(f)
            pub.publish(msg)
        T = sim.T_world_base()
        p, q = sim.base_pose()
        v, w = sim.base_twist()
        self.pub_odom.publish(cv.fill_odometry(self.msg_odom, t, p, q, v, w, T[:3, :3]))
        self.pub_tf.publish(self.tf_packer.pack(t, p, q, q_joints))
        fell, reason = sim.fall_status()
        if fell and not self._fall_reported:
            self._fall_reported = True
            self.get_logger().warning(f"robot fell ({reason}); still serving, call /reset to restart")
            self.pub_status.publish(String(data=f"fell: {reason}"))


def _spin_quietly(executor) -> None:
    """The executor thread: spins until shutdown (params.spin_until_shutdown)."""
    spin_until_shutdown(executor.spin)


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = SimNode()
        except (ValueError, KeyError, OSError, RuntimeError) as exc:  # bad parameters or suite file
            rclpy.logging.get_logger("sim_node").fatal(f"cannot start: {exc}")
            rclpy.try_shutdown()
            return 1
        # A callback thread woken by a message waits for the GIL up to the switch interval (5 ms by
        # default) while the physics loop runs: 1 ms keeps command latency near one chunk.
        sys.setswitchinterval(0.001)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        threading.Thread(target=_spin_quietly, args=(executor,), daemon=True).start()
        node.wait_at_start_gate()
        while rclpy.ok():
            try:
                wait = node.run_chunk()
            except RCLError:  # a signal shut the context down between rclpy.ok() and a publish
                if rclpy.ok():
                    raise
                break
            if wait > 0.0:
                time.sleep(wait)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node.get_logger().info(f"tick profile [ms per state tick, wall]: {node.profile.line()}")
            except Exception:  # logging after shutdown: the profile is on /diagnostics too
                pass
            node.sim.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
