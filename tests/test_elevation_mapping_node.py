"""System test: sim_node and elevation_mapping_node as processes; the map on /elevation_map is
the 200 x 200 contract layout in `odom`, centred on the robot, and its heights match the world."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import PointCloud2

from elevation_map.conversions import pointcloud2_to_map
from sim_bridge.processes import wait_for
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import load_suite
from sim_bridge.nodes.spinner import Spinner

pytestmark = pytest.mark.system

# A standing robot's scan plane meets level ground on a line ~0.75 m ahead of the base: the world
# puts a 0.12 m platform there (edge 0.16 m before the line), so the map must show the platform.
SUITE_YAML = """suite: map_system_test
worlds:
  - name: platform
    width: 1.5
    segments:
      - flat: 1.2
      - stairs: {steps: 1, rise: 0.12, tread: 1.0}
      - flat: 1.5
    start: {x: 0.6, y: 0.0, yaw: 0.0}
"""


class MapProbe:
    def __init__(self):
        self.node = rclpy.create_node("elevation_map_probe")
        self.lock = threading.Lock()
        self.maps: list[PointCloud2] = []
        self.odom: Odometry | None = None
        self.node.create_subscription(PointCloud2, "/elevation_map", self._on_map, 5)
        self.node.create_subscription(Odometry, "/odom", self._on_odom, 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.spinner = Spinner(self.executor, name="elevation_map_probe").start()

    def _on_map(self, msg):
        with self.lock:
            self.maps.append(msg)

    def _on_odom(self, msg):
        with self.lock:
            self.odom = msg

    def count(self) -> int:
        with self.lock:
            return len(self.maps)

    def close(self):
        assert self.spinner.stop(), "the probe's spin thread did not stop"
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe():
    rclpy.init()
    p = MapProbe()
    yield p
    p.close()
    rclpy.try_shutdown()


def test_map_from_the_simulated_scanner_matches_the_world(start_node, probe, tmp_path):
    suite = tmp_path / "map_system_test.yaml"
    suite.write_text(SUITE_YAML)
    world = load_suite(suite).worlds[0]
    geometry = TerrainGeometry.from_spec(world)
    # The mapper first, and sim_node's first step waits for its "ready" (its /scan and /odom matched).
    mapper = start_node(
        "elevation_map", "elevation_mapping_node", params={"use_sim_time": True, "publish_rate_hz": 5.0}
    )
    sim = start_node(
        "sim_bridge",
        "sim_node",
        params={"suite": str(suite), "real_time_factor": 1.0, "start_gate_topic": "/mapper_ready"},
    )
    assert wait_for(
        lambda: (probe.count() >= 4 and probe.odom is not None) or not (sim.alive() and mapper.alive()), 35.0
    ), f"{probe.count()} maps\n--- sim:\n{sim.output()[-2000:]}\n--- mapper:\n{mapper.output()[-2000:]}"
    with probe.lock:
        msg, odom = probe.maps[-1], probe.odom
    m = pointcloud2_to_map(msg)
    assert (msg.height, msg.width) == (200, 200) and m.frame_id == "odom"
    assert m.resolution_m == pytest.approx(0.02, abs=1e-6)
    # Centred on the robot (to the nearest cell corner) and on the world-aligned grid.
    p = odom.pose.pose.position
    assert abs(m.x_min + 2.0 - p.x) <= 0.011 + 0.02 and abs(m.y_min + 2.0 - p.y) <= 0.011 + 0.02
    assert m.x_min / 0.02 == pytest.approx(round(m.x_min / 0.02), abs=1e-3)
    known = np.isfinite(m.elevation)
    assert known.sum() > 150, f"only {known.sum()} known cells\n{mapper.output()[-2000:]}"
    assert np.array_equal(known, np.isfinite(m.variance))
    truth = geometry.height_at(m.x, m.y)
    away = (geometry.edge_distance(m.x) > 0.05) & (np.abs(np.abs(m.y) - world.width / 2) > 0.05)
    err = np.abs(m.elevation - truth)[known & away]
    assert err.size > 100
    # A standing robot hits the same band every scan. The range noise moves a point along its beam
    # (~45 deg down), so its x and z errors are correlated: the band's first and last cell rows only
    # get points from one tail of the noise and sit up to ~2.5 cm off; the rows inside are within a
    # few mm. (Walking, every cell gets both tails: test_map_staircase.py holds all to 2 cm.)
    assert np.median(err) <= 0.01 and (err <= 0.02).mean() >= 0.7 and err.max() <= 0.03, np.sort(err)[-5:]
    on_platform = known & away & (np.abs(m.y) < 0.6)
    assert on_platform.sum() > 100 and np.median(m.elevation[on_platform]) == pytest.approx(0.12, abs=0.005)
    assert np.isnan(m.elevation[m.x < p.x]).all()  # nothing behind the base is in view
    assert "/mapper_ready: 'ready: /scan and /odom matched, /tf_static received'; starting" in sim.output()
    assert "Traceback" not in mapper.output()
