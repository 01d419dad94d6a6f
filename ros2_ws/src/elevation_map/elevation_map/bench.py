"""Benchmarks of the mapper for `gail-footstep bench` (each returns a flat dict of figures).

bench_map_core: the numpy core on one core, no ROS.
  map_scan_fuse_ms   median time of move_to + fuse_scan (cleanup included) for one 1081-ray scan,
                     over 200 scans of a base walking up a staircase at 0.3 m/s (sim_bridge laser,
                     1 cm noise). Goal <= 1 ms.
  map_points_per_s   points / s of fuse_points with 100,000-point batches spread over the whole map
                     (heights of the same staircase + 1 cm noise), median of 20 batches. Goal >= 1e7.
bench_map_node: elevation_mapping_node as a process (`ros2 run`), fed /odom and /scan at 40 Hz from
  this process with wall-clock stamps (use_sim_time false, publish_rate_hz 0 = a map per scan).
  map_node_latency_ms  median of (wall time a map arrives here - its stamp, which is the stamp of
                       the scan it contains): fusing, building and sending the 640 KB cloud.
"""

from __future__ import annotations

import time

import numpy as np
from sim_bridge import topics as T
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import make_T
from sim_bridge.sensors.laser import LaserConfig, LaserScanner
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import FlatSpec, StairsSpec, StartPose, WorldSpec

from elevation_map.core import ElevationMap

_WORLD = WorldSpec(
    name="bench_stairs",
    width=1.6,
    segments=(
        FlatSpec(1.5),
        StairsSpec(steps=5, rise=0.16, tread=0.29),
        FlatSpec(1.2),
        StairsSpec(steps=5, rise=-0.16, tread=0.29),
        FlatSpec(1.5),
    ),
    start=StartPose(x=0.6),
)
BASE_HEIGHT_M = 0.45


def _walk_scans(n: int, speed_m_s: float = 0.3, seed: int = 0):
    """n scans at 40 Hz of a level base gliding along the course: [(t, T_odom_base, T_odom_laser, ranges)]."""
    g = TerrainGeometry.from_spec(_WORLD)
    cfg = LaserConfig()
    scanner = LaserScanner(cfg, g, seed=seed)
    out = []
    for i in range(n):
        t = i / cfg.rate_hz
        x = _WORLD.start.x + speed_m_s * t
        T_base = make_T(np.array([x, 0.0, float(g.height_at(x, 0.0)) + BASE_HEIGHT_M]), np.eye(3))
        T_laser = T_base @ ANYMAL_B.T_base_laser()
        out.append((t, T_base, T_laser, scanner.scan(T_laser)))
    return g, cfg.angles(), out


def bench_map_core(n_scans: int = 200, n_batches: int = 20) -> dict[str, float]:
    g, angles, scans = _walk_scans(n_scans)
    m = ElevationMap()
    times = []
    for t, T_base, T_laser, ranges in scans:
        t0 = time.perf_counter()
        m.move_to(T_base[0, 3], T_base[1, 3])
        m.fuse_scan(ranges, angles, T_laser, t)
        times.append(time.perf_counter() - t0)

    rng = np.random.default_rng(0)
    m = ElevationMap()
    m.move_to(2.5, 0.0)
    n = 100_000
    batches = []
    for _ in range(n_batches):
        xy = np.c_[rng.uniform(m.x_min, m.x_min + 4.0, n), rng.uniform(m.y_min, m.y_min + 4.0, n)]
        z = g.height_at(xy[:, 0], xy[:, 1]) + rng.normal(0.0, 0.01, n)
        batches.append((np.c_[xy, z], np.full(n, 1e-4)))
    batch_times = []
    for k, (pts, var) in enumerate(batches):
        t0 = time.perf_counter()
        m.fuse_points(pts, var, 0.1 * k)
        batch_times.append(time.perf_counter() - t0)
    return {
        "map_scan_fuse_ms": float(np.median(times) * 1e3),
        "map_points_per_s": float(n / np.median(batch_times)),
    }


def bench_map_node(n_scans: int = 120, timeout_s: float = 30.0) -> dict[str, float]:
    import rclpy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan, PointCloud2
    from sim_bridge import conversions as scv

    from sim_bridge.processes import NodeProcess, wait_for

    from elevation_map.conversions import stamp_to_s

    _, _, scans = _walk_scans(n_scans)
    node_proc = NodeProcess(
        "elevation_map", "elevation_mapping_node", params={"publish_rate_hz": 0.0, "use_sim_time": False}
    )
    rclpy.init()
    node = rclpy.create_node("bench_map_node")
    latencies: list[float] = []
    try:
        pub_odom = node.create_publisher(Odometry, T.ODOM.rel, 50)
        pub_scan = node.create_publisher(LaserScan, T.SCAN.rel, 10)
        from sim_bridge.nodes.qos import LATCHED
        from sim_bridge.robot.frames import static_transforms
        from tf2_msgs.msg import TFMessage

        pub_tf = node.create_publisher(TFMessage, T.TF_STATIC.rel, LATCHED)  # the scanner's mount, as sim_node
        pub_tf.publish(scv.tf_message(static_transforms(), 0.0))

        def on_map(msg: PointCloud2) -> None:
            latencies.append(time.time() - stamp_to_s(msg.header.stamp))

        node.create_subscription(PointCloud2, T.ELEVATION_MAP.rel, on_map, 10)
        if not wait_for(
            lambda: pub_scan.get_subscription_count() > 0 and node.count_publishers(T.ELEVATION_MAP.name) > 0, timeout_s
        ):
            raise RuntimeError(f"elevation_mapping_node did not come up; log:\n{node_proc.output()[-2000:]}")
        msg_odom, msg_scan = scv.odometry_msg(), scv.laser_scan_msg(LaserConfig(), 40.0)
        zero = np.zeros(3)
        for _, T_base, _, ranges in scans:
            t = time.time()
            stamp = scv.stamp(t)
            p, q = T_base[:3, 3], np.array([0.0, 0.0, 0.0, 1.0])
            pub_odom.publish(scv.fill_odometry(msg_odom, stamp, p, q, zero, zero, np.eye(3)))
            pub_scan.publish(scv.fill_laser_scan(msg_scan, stamp, ranges))
            deadline = t + 0.025
            while time.time() < deadline:
                rclpy.spin_once(node, timeout_sec=max(0.0, deadline - time.time()))
        end = time.time() + 1.0
        while time.time() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        node_proc.stop()
    if len(latencies) < n_scans // 2:
        raise RuntimeError(f"only {len(latencies)} maps for {n_scans} scans; node log:\n{node_proc.output()[-2000:]}")
    return {"map_node_latency_ms": float(np.median(latencies[5:]) * 1e3)}
