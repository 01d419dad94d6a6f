"""elevation_mapping_node: /scan + /odom in, a robot-centric elevation map out (thin adapter).

Subscribes  /scan (sensor_msgs/LaserScan, best-effort as sensor data), /odom (nav_msgs/Odometry,
            base pose in `odom`), /tf_static (tf2_msgs/TFMessage, transient local, depth 100 as
            tf2_ros's listener keeps it, qos.STATIC_LISTENER_DEPTH): the scanner's pose in the
            base is the chain of fixed transforms from base_frame to the scan's header.frame_id
            (sim_node publishes base -> laser); a scan whose frame is not on /tf_static is dropped.
            The base pose at each scan's stamp is interpolated from the /odom history (position
            lerp, orientation slerp).
Publishes   ready_topic (mapper_ready, std_msgs/String, transient local) once /scan and /odom have
            matched and /tf_static has arrived, for sim_node's start gate (sim_bridge.nodes.start_gate);
            /elevation_map (sensor_msgs/PointCloud2, organised 200 x 200 in `odom`, fields x y z
            variance, NaN = unknown; layout in elevation_map.conversions), stamped with the last
            fused scan's stamp, at publish_rate_hz (default 5 Hz of scan time, right after the scan
            that makes it due; see MapperNodeConfig).
Parameters  one per field of ElevationMapConfig and of MapperNodeConfig, same name and default.
            Run with use_sim_time:=true next to sim_node; the mapping itself only uses stamps.
Bad input (elevation_map.core.pipeline): dropped, counted, and logged at most once per kind per
log_throttle_s; never a crash. A stamp going backwards clears the map.
"""

from __future__ import annotations

import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan, PointCloud2
from sim_bridge import topics as T
from sim_bridge.conversions import transforms_from_msg
from sim_bridge.nodes.diagnostics import Rejections
from sim_bridge.nodes.qos import STATIC_LISTENER_DEPTH, profile, subscription_profile
from sim_bridge.params import declare_config, spin_node
from sim_bridge.robot.frames import chain
from sim_bridge.nodes.start_gate import announce_when_matched
from tf2_msgs.msg import TFMessage

from elevation_map import conversions as cv
from elevation_map.core import ElevationMapConfig, MapperNodeConfig
from elevation_map.core.pipeline import MappingPipeline, Problem


class ElevationMappingNode(Node):
    def __init__(self):
        super().__init__("elevation_mapping_node")
        self.config = declare_config(self, ElevationMapConfig)
        self.node_config = declare_config(self, MapperNodeConfig)
        self.pipeline = MappingPipeline(self.config, self.node_config, np.eye(4))  # the sensor pose: /tf_static
        self._static: dict = {}  # child frame -> FrameTransform, from /tf_static
        self._T_base_sensor: dict[str, np.ndarray] = {}  # scan frame -> T_base_sensor, cached
        self.rejections = Rejections(self)  # /diagnostics: the pipeline's problem counts by kind
        self._last_log_s: dict[str, float] = {}
        self._msg_map: PointCloud2 | None = None
        self.pub_map = self.create_publisher(PointCloud2, T.ELEVATION_MAP.rel, T.ELEVATION_MAP.depth)
        # Deep queues (5 s of each stream): a mapper that lags behind the simulator on a loaded
        # machine catches up instead of losing scans (depth 10 dropped 1-2 s of scans in a graph run).
        subs = [self.create_subscription(Odometry, T.ODOM.rel, self._on_odom, 500),
                self.create_subscription(LaserScan, T.SCAN.rel, self._on_scan, subscription_profile(T.SCAN, 200))]
        self.create_subscription(TFMessage, T.TF_STATIC.rel, self._on_tf_static,
                                 profile(T.TF_STATIC, STATIC_LISTENER_DEPTH))
        if self.node_config.ready_topic:  # sim_node's start gate
            announce_when_matched(self, self.node_config.ready_topic, subs,
                                  "ready: /scan and /odom matched, /tf_static received",
                                  condition=lambda: bool(self._static))
        self.get_logger().info(
            f"mapping {self.config.length_cells} x {self.config.length_cells} cells of {self.config.resolution_m} m "
            f"in '{self.node_config.map_frame}', publishing /elevation_map at {self.node_config.publish_rate_hz} Hz"
        )

    # ------------------------------------------------------------------ callbacks
    def _on_odom(self, msg: Odometry) -> None:
        if msg.header.frame_id != self.node_config.map_frame:
            self.pipeline.counters["odom_frame"] += 1
            self._after([("odom_frame", f"/odom: header.frame_id '{msg.header.frame_id}', expected "
                                        f"'{self.node_config.map_frame}', dropped")])
            return
        pos, ori = msg.pose.pose.position, msg.pose.pose.orientation
        problems = self.pipeline.add_pose(
            cv.stamp_to_s(msg.header.stamp), np.array([pos.x, pos.y, pos.z]), np.array([ori.x, ori.y, ori.z, ori.w])
        )
        self._after(problems)

    def _on_tf_static(self, msg) -> None:
        good, problems = transforms_from_msg(msg)
        for edge in good:
            self._static[edge.child] = edge
        if good:
            self._T_base_sensor.clear()  # recomputed from the new edges at the next scan
        self.pipeline.counters["tf_static"] += len(problems)
        self._after([("tf_static", f"/tf_static: {text}, dropped") for text in problems])

    def _sensor_pose(self, frame: str) -> np.ndarray | None:
        """T_base_sensor of a scan frame from /tf_static, or None when the frame is not on it."""
        if frame not in self._T_base_sensor:
            if frame not in self._static:
                return None
            try:
                self._T_base_sensor[frame] = chain(list(self._static.values()), self.node_config.base_frame, frame)
            except KeyError:
                return None
        return self._T_base_sensor[frame]

    def _on_scan(self, msg: LaserScan) -> None:
        T_base_sensor = self._sensor_pose(msg.header.frame_id)
        if T_base_sensor is None:
            self.pipeline.counters["scan_frame"] += 1
            self._after([("scan_frame", f"/scan: header.frame_id '{msg.header.frame_id}' is not connected to "
                                        f"'{self.node_config.base_frame}' on /tf_static, dropped")])
            return
        self.pipeline.T_base_laser = T_base_sensor
        mismatch = cv.scan_angles_mismatch(msg)
        if mismatch:
            self.pipeline.counters["scan_length"] += 1
            self._after([("scan_length", f"/scan: {mismatch}, dropped")])
            return
        ranges, angles = cv.laser_scan_to_arrays(msg)
        self._after(
            self.pipeline.add_scan(cv.stamp_to_s(msg.header.stamp), ranges, angles, msg.range_min, msg.range_max)
        )

    def _after(self, problems: list[Problem]) -> None:
        now = time.monotonic()
        for key, text in problems:
            self.rejections.counts[key] += 1
            if now - self._last_log_s.get(key, -np.inf) >= self.node_config.log_throttle_s:
                self._last_log_s[key] = now
                self.get_logger().warning(f"{text} [{self.pipeline.counters[key]} {key} so far]")
        if self.pipeline.publish_due():
            self._publish()

    def _publish(self) -> None:
        m = self.pipeline.map
        self._msg_map = cv.map_to_pointcloud2(
            m.elevation,
            m.variance,
            m.x_min,
            m.y_min,
            m.resolution_m,
            cv.s_to_stamp(self.pipeline.last_fused_s),
            self.node_config.map_frame,
            self._msg_map,
        )
        self.pub_map.publish(self._msg_map)


def main(args=None):
    return spin_node(ElevationMappingNode, "elevation_mapping_node", args)


if __name__ == "__main__":
    main()
