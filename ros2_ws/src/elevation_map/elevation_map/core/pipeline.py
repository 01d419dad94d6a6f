"""The mapper's input handling, ROS-free: poses and scans in, a map and counted problems out.

elevation_mapping_node converts messages to arrays and hands them here; this class owns the map,
the pose buffer, the scans waiting for a pose, and the bad-input rules:

- a pose or scan stamp older than the last one seen: time went backwards (a simulator restart):
  the map, the poses and the waiting scans are cleared ("time_backwards");
- a scan before any pose ("scan_before_pose"), older than the pose buffer ("scan_too_old"), or
  still newer than every pose when the poses lag it by max_pose_wait_s ("scan_pose_timeout");
  scans newer than the newest pose wait for the next pose (scan and odom rates differ);
- a ranges length that does not match the angles ("scan_length", reported by the caller);
- NaN ranges ("range_nan") and finite ranges outside [range_min, range_max] ("range_out_of_range")
  are dropped from the scan; +-inf (REP-117 no return / too close) is counted as "range_inf",
  not a problem;
- a non-finite pose ("pose_invalid").
Every rule increments counters[key]; the problems of one call are returned as (key, text) so the
caller can log them (throttled). Nothing here raises on bad input.
"""

from __future__ import annotations

from collections import Counter, deque

import numpy as np
from sim_bridge import topics as T
from sim_bridge.robot.transforms import make_T, quat_to_matrix

from .config import ElevationMapConfig, MapperNodeConfig
from .elevation_map import ElevationMap, ScanFuseResult
from .pose_buffer import PoseBuffer, PoseLookup

Problem = tuple[str, str]


class MappingPipeline:
    """Scans fused at their interpolated pose into a robot-centric ElevationMap (module doc)."""

    def __init__(self, config: ElevationMapConfig, node_config: MapperNodeConfig, T_base_laser: np.ndarray):
        self.config = config
        self.node_config = node_config
        self.T_base_laser = np.asarray(T_base_laser, dtype=float)
        self.map = ElevationMap(config)
        self.poses = PoseBuffer(node_config.pose_buffer_s)
        self.counters: Counter[str] = Counter()
        self.last_result: ScanFuseResult | None = None
        self.last_fused_s: float | None = None
        """Stamp of the last fused scan [s] (the stamp a published map carries)."""
        self._last_scan_s: float | None = None
        self._last_publish_s: float | None = None
        self._pending: deque[tuple[float, np.ndarray, np.ndarray, float, float]] = deque(maxlen=16)

    def reset(self) -> None:
        """Forget map, poses and waiting scans (time went backwards)."""
        self.map.clear()
        self.poses.clear()
        self._pending.clear()
        self._last_scan_s = self._last_publish_s = self.last_fused_s = None

    def _time_check(self, stamp_s: float, newest_s: float | None, what: str) -> list[Problem]:
        if newest_s is not None and stamp_s < newest_s:
            self.counters["time_backwards"] += 1
            self.reset()
            return [
                (
                    "time_backwards",
                    f"{what} stamp {stamp_s:.3f} s is before {newest_s:.3f} s: time went back, map cleared",
                )
            ]
        return []

    def add_pose(self, stamp_s: float, p_odom_base: np.ndarray, q_odom_base: np.ndarray) -> list[Problem]:
        """A base pose in the map frame (p (3,) [m], q (4,) xyzw) at stamp_s [s]; fuses waiting scans."""
        problems = self._time_check(stamp_s, self.poses.newest_s, T.ODOM.name)
        if not self.poses.add(stamp_s, p_odom_base, q_odom_base):
            self.counters["pose_invalid"] += 1
            problems.append(("pose_invalid", f"/odom: non-finite pose or stamp at {stamp_s} s, dropped"))
        return problems + self._drain()

    def add_scan(
        self, stamp_s: float, ranges_m: np.ndarray, angles_rad: np.ndarray, range_min_m: float, range_max_m: float
    ) -> list[Problem]:
        """A laser scan (ranges (n,) [m], angles (n,) [rad], the scan's own range limits) at stamp_s."""
        ranges_m, angles_rad = np.asarray(ranges_m), np.asarray(angles_rad)
        if ranges_m.shape != angles_rad.shape:
            self.counters["scan_length"] += 1
            return [("scan_length", f"/scan: {ranges_m.shape[0]} ranges but {angles_rad.shape[0]} angles, dropped")]
        if not np.isfinite(stamp_s):
            self.counters["scan_stamp"] += 1
            return [("scan_stamp", f"/scan: stamp {stamp_s} is not finite, dropped")]
        problems = self._time_check(stamp_s, self._last_scan_s, T.SCAN.name)
        self._last_scan_s = stamp_s
        if len(self._pending) == self._pending.maxlen:
            self.counters["scan_pose_timeout"] += 1
            problems.append(("scan_pose_timeout", "/scan: too many scans waiting for a pose, oldest dropped"))
        r_min = (
            max(self.config.range_min_m, float(range_min_m)) if np.isfinite(range_min_m) else self.config.range_min_m
        )
        r_max = (
            min(self.config.range_max_m, float(range_max_m)) if np.isfinite(range_max_m) else self.config.range_max_m
        )
        self._pending.append((float(stamp_s), ranges_m, angles_rad, r_min, r_max))
        return problems + self._drain()

    def _drain(self) -> list[Problem]:
        problems: list[Problem] = []
        while self._pending:
            stamp_s, ranges, angles, r_min, r_max = self._pending[0]
            status, p, q = self.poses.lookup(stamp_s)
            if status is PoseLookup.TOO_NEW:
                newest = self.poses.newest_s
                if (
                    self._last_scan_s is not None
                    and newest is not None
                    and self._last_scan_s - newest <= self.node_config.max_pose_wait_s
                ):
                    break  # the next pose will cover it
                self.counters["scan_pose_timeout"] += 1
                problems.append(
                    (
                        "scan_pose_timeout",
                        f"/scan at {stamp_s:.3f} s: no pose after {newest} s arrived in time, dropped",
                    )
                )
                self._pending.popleft()
                continue
            self._pending.popleft()
            if status is PoseLookup.EMPTY:
                self.counters["scan_before_pose"] += 1
                problems.append(("scan_before_pose", f"/scan at {stamp_s:.3f} s: no /odom pose received yet, dropped"))
            elif status is PoseLookup.TOO_OLD:
                self.counters["scan_too_old"] += 1
                problems.append(
                    (
                        "scan_too_old",
                        f"/scan at {stamp_s:.3f} s: older than the pose buffer (from {self.poses.oldest_s} s), dropped",
                    )
                )
            else:
                problems += self._fuse(stamp_s, ranges, angles, r_min, r_max, p, q)
        return problems

    def _fuse(self, stamp_s, ranges, angles, r_min, r_max, p, q) -> list[Problem]:
        T_odom_base = make_T(p, quat_to_matrix(q))
        self.map.move_to(p[0], p[1])
        res = self.map.fuse_scan(ranges, angles, T_odom_base @ self.T_base_laser, stamp_s, r_min, r_max)
        self.last_result, self.last_fused_s = res, stamp_s
        self.counters["scans_fused"] += 1
        self.counters["range_inf"] += res.n_inf
        problems: list[Problem] = []
        if res.n_nan:
            self.counters["range_nan"] += res.n_nan
            problems.append(("range_nan", f"/scan at {stamp_s:.3f} s: {res.n_nan} NaN ranges dropped"))
        if res.n_out_of_range:
            self.counters["range_out_of_range"] += res.n_out_of_range
            problems.append(
                (
                    "range_out_of_range",
                    f"/scan at {stamp_s:.3f} s: {res.n_out_of_range} ranges outside [{r_min}, {r_max}] m dropped",
                )
            )
        return problems

    def publish_due(self) -> bool:
        """True (once) when a map should go out: a scan was fused since the last publish and at
        least 1 / publish_rate_hz has passed in scan stamps (every fused scan when the rate is 0)."""
        t = self.last_fused_s
        if t is None or t == self._last_publish_s:
            return False
        rate = self.node_config.publish_rate_hz
        if self._last_publish_s is not None and rate > 0.0 and t - self._last_publish_s < 1.0 / rate - 1e-9:
            return False
        self._last_publish_s = t
        return True
