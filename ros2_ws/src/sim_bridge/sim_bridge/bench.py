"""Speed figures of the simulation for `gail-footstep bench` (sim_rtf, sim_node_rtf, laser_scan_ms).

Both run the robot on the first world of the installed test suite, headless, laser on, every output
at its default rate (clock 200 Hz, joint states / contacts / odometry 100 Hz, scans 40 Hz), while the
legs crouch slowly (+-0.1 rad at 0.5 Hz) so that the contacts keep working.

The machines these run on are shared, so each wall-time figure comes with a CPU-time one
(`*_cpu`: sim seconds per CPU second used), which other processes' load does not change.
"""

from __future__ import annotations

import math
import os
import signal
import statistics
import subprocess
import tempfile
import time

import numpy as np

from sim_bridge import topics as T
from sim_bridge.physics.runner import output_schedule, resolve_world
from sim_bridge.physics.simulator import SimConfig, Simulator


def _crouch(q_nominal: np.ndarray, t_s: float) -> np.ndarray:
    """Nominal stance with HFE and KFE of every leg swinging +-0.1 rad at 0.5 Hz."""
    q = q_nominal.copy()
    d = 0.1 * math.sin(2.0 * math.pi * 0.5 * t_s)
    q[1::3] += d * np.sign(q_nominal[1::3])
    q[2::3] += 2.0 * d * np.sign(q_nominal[2::3])
    return q


def bench_sim_core(sim_seconds: float = 10.0, repeats: int = 3, suite: str = "", world: str = "") -> dict[str, float]:
    """sim_rtf: sim seconds per wall second of the physics core with every sensor read at its
    rate (what sim_node reads), one core, headless; median of `repeats` runs; on `world` of
    `suite` (default: the test suite's first)."""
    config = SimConfig()
    sim = Simulator(resolve_world(suite, world), config)
    schedule = output_schedule(config)
    q0 = sim.joint_targets()
    rtfs, rtfs_cpu = [], []
    try:
        for _ in range(repeats):
            sim.reset()
            t0, c0 = time.perf_counter(), time.process_time()
            while sim.time_s < sim_seconds:
                n, due = schedule.next_chunk(sim.step_count)
                sim.step(n)
                if "state" in due:
                    sim.set_joint_targets(_crouch(q0, sim.time_s))
                    sim.joint_state()
                    sim.foot_contact_forces()
                    sim.T_world_base()
                    sim.base_pose()
                    sim.base_twist()
                    sim.fall_status()
                if "scan" in due:
                    sim.laser_scan()
            rtfs.append(sim.time_s / (time.perf_counter() - t0))
            rtfs_cpu.append(sim.time_s / (time.process_time() - c0))
        if sim.fall_status()[0]:
            raise RuntimeError(f"bench robot fell: {sim.fall_status()[1]}")
    finally:
        sim.close()
    return {"sim_rtf": statistics.median(rtfs), "sim_rtf_cpu": statistics.median(rtfs_cpu)}


def _group_cpu_s(pgid: int) -> float:
    """CPU seconds (user + system) used so far by the live processes of process group `pgid`."""
    total, tick = 0, os.sysconf("SC_CLK_TCK")
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # After "pid (comm)": state ppid pgrp session tty_nr tpgid flags minflt cminflt majflt
        # cmajflt utime stime ... (proc(5)).
        if int(fields[2]) == pgid:
            total += int(fields[11]) + int(fields[12])
    return total / tick


def bench_sim_node(window_s: float = 6.0, warmup_s: float = 3.0, timeout_s: float = 30.0) -> dict[str, float]:
    """sim_node_rtf: sim seconds per wall second of sim_node at real_time_factor 0, measured from
    the /clock stamps a subscriber in this process receives over a wall-time window. The node runs
    as its own process (`ros2 run sim_bridge sim_node`) on a core other than this one when there
    is one, in a ROS domain of its own. sim_node_rtf_cpu: sim seconds per CPU second of the node's
    process group over the same window (all its threads, DDS included)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    domain = 1 + (os.getpid() * 13) % 101
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    all_cores = sorted(range(os.cpu_count() or 1))
    other = [c for c in all_cores if c not in cores[:1]] or all_cores

    def _pin():  # runs in the child before exec: the node gets a core of its own
        if hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(0, {other[0]})

    cmd = ["ros2", "run", "sim_bridge", "sim_node", "--ros-args", "-p", "real_time_factor:=0.0"]
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, preexec_fn=_pin)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    samples: list[tuple[float, float]] = []
    cpu_marks: list[tuple[float, float]] = []  # (sim time at the mark, node CPU seconds)
    try:
        node = rclpy.create_node("bench_sim_node_clock", context=ctx)
        node.create_subscription(
            Clock, T.CLOCK.rel, lambda m: samples.append((time.monotonic(), m.clock.sec + 1e-9 * m.clock.nanosec)), 100
        )
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while not samples and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        if not samples:
            log.seek(0)
            tail = log.read()[-2000:].decode(errors="replace")
            raise RuntimeError(f"no /clock from sim_node within {timeout_s} s; its log:\n{tail}")
        end = time.monotonic() + warmup_s + window_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
            if not cpu_marks and time.monotonic() > end - window_s:
                cpu_marks.append((samples[-1][1], _group_cpu_s(proc.pid)))
        cpu_marks.append((samples[-1][1], _group_cpu_s(proc.pid)))
        t_start = samples[-1][0] - window_s
        window = [s for s in samples if s[0] >= t_start]
        (w0, s0), (w1, s1) = window[0], window[-1]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        log.close()
    (cs0, cpu0), (cs1, cpu1) = cpu_marks[0], cpu_marks[-1]
    return {"sim_node_rtf": (s1 - s0) / (w1 - w0), "sim_node_rtf_cpu": (cs1 - cs0) / max(cpu1 - cpu0, 1e-9)}


def bench_laser(repeats: int = 40) -> dict[str, float]:
    """laser_scan_ms: our analytic 1081-ray scan on the train world with the most boxes, from its
    start pose, median of `repeats`; laser_raytestbatch_ms: Bullet's rayTestBatch on the same rays
    (ray lists prepared beforehand, so the call alone) in the same world; their ratio. The scanner
    is analytic (ray-box slabs, shared/DESIGN.md) because it was measured faster than Bullet's."""
    import pybullet as p

    from sim_bridge.robot.model import ANYMAL_B
    from sim_bridge.robot.transforms import make_T, rpy_to_matrix
    from sim_bridge.sensors.laser import LaserConfig, LaserScanner
    from sim_bridge.worlds.builder import build_pybullet_world
    from sim_bridge.worlds.geometry import TerrainGeometry
    from sim_bridge.worlds.spec import load_suite, resolve_suite_path

    suite = load_suite(resolve_suite_path("train.yaml"))
    g = max((TerrainGeometry.from_spec(w) for w in suite), key=lambda g: g.num_boxes)
    s = g.start_pose
    T = (
        make_T(np.array([s.x, s.y, g.height_at(s.x, s.y) + 0.5]), rpy_to_matrix(0.0, 0.0, s.yaw))
        @ ANYMAL_B.T_base_laser()
    )
    scanner = LaserScanner(LaserConfig(), g, seed=0)
    cid = p.connect(p.DIRECT)
    try:
        build_pybullet_world(g, cid)
        frm = np.tile(T[:3, 3], (scanner.dirs_laser.shape[0], 1))
        to = (frm + 30.0 * scanner.dirs_laser @ T[:3, :3].T).tolist()
        frm = frm.tolist()

        def median_ms(fn, n: int) -> float:
            ts = []
            for _ in range(n):
                t0 = time.perf_counter()
                fn()
                ts.append(time.perf_counter() - t0)
            return 1e3 * statistics.median(ts)

        ours = median_ms(lambda: scanner.scan(T), repeats)
        theirs = median_ms(lambda: p.rayTestBatch(frm, to, physicsClientId=cid), max(repeats // 4, 3))
    finally:
        p.disconnect(cid)
    return {"laser_scan_ms": ours, "laser_raytestbatch_ms": theirs, "laser_speedup_vs_raytestbatch": theirs / ours}
