"""System tests: sim_node as its own process, checked through what flows on its topics."""

from __future__ import annotations

import math
import time
import threading

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_msgs.msg import String
from std_srvs.srv import Trigger

from sim_bridge.processes import wait_for
from sim_bridge.physics.runner import resolve_world
from sim_bridge.robot.model import ANYMAL_B, JOINT_NAMES, LEG_NAMES
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.nodes.spinner import Spinner

pytestmark = pytest.mark.system

WEIGHT_N = ANYMAL_B.total_mass_kg * 9.81
TOPICS = {
    "/clock": Clock,
    "/joint_states": JointState,
    "/odom": Odometry,
    "/scan": LaserScan,
    **{f"/contact_forces/{leg}": WrenchStamped for leg in LEG_NAMES},
}
RATES_HZ = {"/clock": 200.0, "/joint_states": 100.0, "/odom": 100.0, "/scan": 40.0,
            **{f"/contact_forces/{leg}": 100.0 for leg in LEG_NAMES}}


def _t(msg) -> float:
    s = msg.clock if isinstance(msg, Clock) else msg.header.stamp
    return s.sec + 1e-9 * s.nanosec


class Probe:
    """A test-side node recording every message of sim_node's topics, spun in a thread."""

    def __init__(self):
        self.node = rclpy.create_node("sim_node_probe")
        self.lock = threading.Lock()
        self.msgs: dict[str, list] = {name: [] for name in TOPICS}
        self.status: list[str] = []
        # History of 10 s of each topic (the node's publishers keep as much): a probe starved by
        # other load takes the samples late instead of losing them (depth 50, 0.25 s of /clock,
        # counted 208 of 400 /clock stamps in a 2 s window under a load of 3).
        for name, kind in TOPICS.items():
            self.node.create_subscription(kind, name, lambda m, n=name: self._add(n, m), int(10 * RATES_HZ[name]))
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, "/sim_status", lambda m: self.status.append(m.data), latched)
        self.pub = self.node.create_publisher(JointState, "/joint_commands", 10)
        self.reset_client = self.node.create_client(Trigger, "/reset")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.spinner = Spinner(self.executor, name="sim_node_probe").start()

    def _add(self, name, msg):
        with self.lock:
            self.msgs[name].append(msg)

    def last(self, name):
        with self.lock:
            return self.msgs[name][-1] if self.msgs[name] else None

    def count(self, name) -> int:
        with self.lock:
            return len(self.msgs[name])

    def sim_time(self) -> float:
        m = self.last("/clock")
        return _t(m) if m else -1.0

    def wait_sim(self, dt_s: float, timeout_s: float = 20.0) -> bool:
        t_end = self.sim_time() + dt_s
        return wait_for(lambda: self.sim_time() >= t_end, timeout_s)

    def command(self, names, positions):
        self.pub.publish(JointState(name=list(names), position=[float(p) for p in positions]))

    def joint(self, name: str) -> float:
        m = self.last("/joint_states")
        return m.position[list(m.name).index(name)]

    def reset(self) -> Trigger.Response:
        assert self.reset_client.wait_for_service(timeout_sec=10.0)
        future = self.reset_client.call_async(Trigger.Request())
        assert wait_for(future.done, 10.0)
        return future.result()

    def close(self):
        assert self.spinner.stop(), "the probe's spin thread did not stop"
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def probe(ros):
    p = Probe()
    yield p
    p.close()


def _start(start_node, probe, **params):
    node = start_node("sim_bridge", "sim_node", params={"real_time_factor": 1.0, **params})
    # Discovery is per topic: wait until every topic has delivered something.
    assert wait_for(lambda: all(probe.count(n) > 0 for n in TOPICS) or not node.alive(), 30.0), node.output()
    assert node.alive(), node.output()
    return node


def test_every_topic_at_its_rate(start_node, probe):
    node = _start(start_node, probe)
    assert probe.wait_sim(2.5), node.output()
    # Rates on sim time: messages stamped in a 2 s window of sim time after the first 0.3 s.
    t0 = probe.sim_time() - 2.1
    for name, rate in RATES_HZ.items():
        with probe.lock:
            n = sum(1 for m in probe.msgs[name] if t0 <= _t(m) < t0 + 2.0)
        assert n == pytest.approx(2.0 * rate, rel=0.1), name
    js, odom, scan = probe.last("/joint_states"), probe.last("/odom"), probe.last("/scan")
    assert list(js.name) == list(JOINT_NAMES) and len(js.position) == len(js.velocity) == len(js.effort) == 12
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base")
    p = odom.pose.pose.position
    floor_z = TerrainGeometry.from_spec(resolve_world("", "")).height_at(p.x, p.y)  # the node's default world
    assert p.z - floor_z == pytest.approx(0.497, abs=0.02)  # standing: anymal.md §6
    assert scan.header.frame_id == "laser" and len(scan.ranges) == 1081
    assert scan.angle_min == pytest.approx(-0.75 * math.pi) and scan.angle_max == pytest.approx(0.75 * math.pi)
    forces = [probe.last(f"/contact_forces/{leg}").wrench.force.z for leg in LEG_NAMES]
    assert sum(forces) == pytest.approx(WEIGHT_N, rel=0.05)
    assert any("ready" in s for s in probe.status)


def test_commands_move_joints_bad_ones_are_dropped_and_reset_works(start_node, probe):
    node = _start(start_node, probe)
    q_nominal = ANYMAL_B.nominal_joint_positions()
    probe.command(["LF_HAA", "RF_HAA"], [0.25, -0.25])  # a subset of the joints
    assert wait_for(lambda: abs(probe.joint("LF_HAA") - 0.25) < 0.02, 10.0), probe.joint("LF_HAA")
    assert probe.joint("RF_HAA") == pytest.approx(-0.25, abs=0.02)
    assert probe.joint("LH_HAA") == pytest.approx(q_nominal[6], abs=0.02)

    bad = [
        (["LF_HAA", "NO_SUCH_JOINT"], [0.0, 0.0]),
        (["LF_HAA", "RF_HAA"], [0.0]),
        (["LF_HAA"], [float("nan")]),
        (["LF_HAA"], [float("inf")]),
        ([], []),
    ]
    for names, positions in bad:
        probe.pub.publish(JointState(name=names, position=positions))
    n_clock = probe.count("/clock")
    assert probe.wait_sim(0.5)
    assert node.alive() and probe.count("/clock") > n_clock
    assert probe.joint("LF_HAA") == pytest.approx(0.25, abs=0.02)  # the last good command is held
    assert "/joint_commands: dropped" in node.output()

    t_before = probe.sim_time()
    response = probe.reset()
    assert response.success
    assert wait_for(lambda: abs(probe.joint("LF_HAA") - q_nominal[0]) < 0.01, 10.0)
    assert probe.sim_time() >= t_before  # /clock does not go back
    assert wait_for(lambda: any(s.startswith("reset") for s in probe.status), 5.0)


def test_fall_is_reported_and_the_node_keeps_serving(start_node, probe):
    node = _start(start_node, probe, real_time_factor=0.0)  # as fast as it goes: /reset must not starve
    lo, hi = ANYMAL_B.joint_limits()
    q = ANYMAL_B.nominal_joint_positions()
    q[2::3] = [lo[i] if q[i] < 0 else hi[i] for i in range(2, 12, 3)]  # every knee folds fully
    probe.command(JOINT_NAMES, q)
    assert wait_for(lambda: any(s.startswith("fell") for s in probe.status), 15.0), node.output()
    n_clock = probe.count("/clock")
    assert probe.wait_sim(0.5) and probe.count("/clock") > n_clock
    assert probe.reset().success
    assert probe.wait_sim(0.5)
    assert node.alive()
    # Standing again; waited for, as /odom reaches the probe behind /clock on a loaded machine.
    assert wait_for(lambda: probe.last("/odom").pose.pose.position.z > 0.4, 10.0), probe.last("/odom").pose.pose


def test_start_gate_waits_for_every_listed_topic(start_node, probe):
    """With two gate topics, one announcement is not enough: no /clock until both have spoken."""
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    gate = {t: probe.node.create_publisher(String, t, latched) for t in ("/gate_a", "/gate_b")}
    node = start_node("sim_bridge", "sim_node", params={"real_time_factor": 0.0, "laser_enabled": False,
                                                       "start_gate_topic": "/gate_a, /gate_b"})
    assert wait_for(lambda: any(s.startswith("ready") for s in probe.status) or not node.alive(), 30.0), node.output()
    gate["/gate_a"].publish(String(data="a ready"))
    assert wait_for(lambda: "still waiting for /gate_b" in node.output() or not node.alive(), 30.0), node.output()
    time.sleep(1.0)
    assert probe.count("/clock") == 0 and node.alive(), node.output()
    gate["/gate_b"].publish(String(data="b ready"))
    assert wait_for(lambda: probe.count("/clock") > 0, 30.0), node.output()
    assert "/gate_b: 'b ready'; starting" in node.output()


def test_a_bad_suite_file_stops_it_with_a_clear_error(start_node, probe):
    node = start_node("sim_bridge", "sim_node", params={"suite": "/nonexistent/suite.yaml"})
    assert wait_for(lambda: not node.alive(), 30.0)
    assert node.proc.returncode == 1
    assert "/nonexistent/suite.yaml" in node.output()


def test_node_benchmark_measures_from_clock():
    from sim_bridge.bench import bench_sim_node

    figures = bench_sim_node(window_s=1.0, warmup_s=0.5)
    assert set(figures) == {"sim_node_rtf", "sim_node_rtf_cpu"}
    assert all(v > 0.5 for v in figures.values())  # as fast as possible: well above real time


def test_lockstep_waits_for_each_ticks_command(start_node, tmp_path):
    """With lockstep, sim time advances only as fast as a controller answers each state stamp."""
    from rclpy.context import Context

    start_node(
        "sim_bridge", "sim_node",
        params={"real_time_factor": 0.0, "lockstep": True, "lockstep_timeout_s": 5.0, "laser_enabled": False},
    )
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("lockstep_probe", context=context)
    pub = node.create_publisher(JointState, "/joint_commands", 100)
    stamps: list[float] = []  # every /joint_states stamp received [s]
    arrivals: list[float] = []  # the wall time each arrived [s, monotonic]
    answer = threading.Event()
    answer.set()
    q = ANYMAL_B.nominal_joint_positions().tolist()

    def on_state(msg: JointState) -> None:
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        arrivals.append(time.monotonic())
        if answer.is_set():
            cmd = JointState(name=list(JOINT_NAMES), position=q)
            cmd.header.stamp = msg.header.stamp
            pub.publish(cmd)

    node.create_subscription(JointState, "/joint_states", on_state, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = Spinner(executor, name="lockstep_probe").start()
    try:
        assert wait_for(lambda: len(stamps) > 50, 30.0), "no joint states"
        # Lockstep engages with the first command sim_node receives; until its subscription has
        # matched this publisher (discovery, slow under load) it steps freely. Wait for the match
        # and for 50 more answered states, so the pause below is one of lockstep (a CI run that
        # paused before the match counted 1774 free ticks).
        assert wait_for(lambda: pub.get_subscription_count() > 0, 30.0), "sim_node never subscribed to /joint_commands"
        n_matched = len(stamps)
        assert wait_for(lambda: len(stamps) > n_matched + 50, 30.0), "no joint states after the match"
        answer.clear()  # the controller stops answering: sim_node holds each tick up to its time-out
        # States the sim published while it stepped freely (before the first command reached it) may
        # still be queued here; they drain for a while after the pause began (a CI run under load
        # counted 294 such late arrivals). So wait for the stream to go quiet for 1 s (lockstep's
        # time-out is 5 s): a free-running sim never goes quiet.
        assert wait_for(lambda: time.monotonic() - arrivals[-1] > 1.0, 30.0), (
            "sim stepped on without commands: the states never stopped"
        )
        n_paused = len(stamps)
        time.sleep(1.5)
        assert len(stamps) == n_paused, f"sim stepped on without commands: {len(stamps) - n_paused} ticks"
        answer.set()
        assert wait_for(lambda: len(stamps) > n_paused + 50, 30.0), "did not resume"
        dt = np.diff(stamps[-40:])
        np.testing.assert_allclose(dt, 0.01, atol=1e-6)  # still one state per 10 ms of sim time
    finally:
        spinner.stop()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
