"""The mapper's one configuration: a frozen dataclass, SI units, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class ElevationMapConfig:
    """Parameters of the robot-centric elevation map (Fankhauser et al. 2014).

    Defaults reproduce ANYbotics/elevation_mapping's code defaults (shared/reference/
    elevation_mapping.md) on this project's grid: 200 x 200 cells of 0.02 m (a 4 m square).
    """

    resolution_m: float = 0.02
    """Edge length of one square cell [m/cell]."""
    length_cells: int = 200
    """Cells per side of the square map [cells]; rows r run along map x, columns c along map y."""

    mahalanobis_threshold: float = 2.5
    """Gate on |z - h| / sqrt(var + sigma_p^2) [-]: beyond it a point is not Kalman-fused but goes
    through the multi-height rule. Also the gate that groups one batch's points in one cell."""
    min_variance_m2: float = 9e-6
    """Lower clamp of a cell's height variance [m^2] (keeps the filter from freezing)."""
    max_variance_m2: float = 9e-4
    """A cell whose height variance exceeds this is invalidated (set unknown) [m^2]."""
    multi_height_noise_m2: float = 9e-6
    """Variance added to a cell whose batch measurement is gated out while the cell is older than
    scanning_duration_s [m^2], so that a persistent new height eventually passes the gate or
    invalidates the cell."""
    scanning_duration_s: float = 1.0
    """Window [s]: a cell updated within it keeps the higher of two disagreeing heights (the scanner
    sees the top of a step); visibility cleanup spares cells updated within it."""

    sensor_min_radius_m: float = 0.018
    """Laser noise along the beam, sigma [m] (Hokuyo UTM-30LX, Pomerleau et al. 2012)."""
    sensor_beam_angle: float = 0.0006
    """Growth of the lateral sigma with range [m/m]: sigma_lat = beam_constant + beam_angle * d."""
    sensor_beam_constant_m: float = 0.0015
    """Lateral sigma at zero range [m]."""
    range_min_m: float = 0.1
    """Returns closer than this are dropped [m] (the node also applies the scan's range_min)."""
    range_max_m: float = 30.0
    """Returns farther than this are dropped [m] (the node also applies the scan's range_max)."""

    visibility_cleanup: bool = True
    """Remove cells that a later ray passes below (h - k sigma above the ray)."""
    visibility_cleanup_sigmas: float = 3.0
    """k of the cleanup test: a cell is cleared when ray z < h - k * sqrt(var) [-]."""
    visibility_cleanup_step_m: float = 0.02
    """Spacing of the cleanup's samples along each ray, measured along the ray's dominant horizontal
    axis [m] (= resolution: one sample per row or column the ray crosses)."""
    visibility_cleanup_end_margin_m: float = 0.04
    """The last this much of each hit ray, measured horizontally, is not used for cleanup [m]: the
    ray ends on a surface, and the cell at a step edge holds the upper tread's height."""
    visibility_cleanup_ray_stride: int = 1
    """Use every k-th ray of a scan for the cleanup [-] (1 = all rays)."""

    def __post_init__(self) -> None:
        positive = (
            "resolution_m",
            "mahalanobis_threshold",
            "min_variance_m2",
            "max_variance_m2",
            "sensor_min_radius_m",
            "sensor_beam_constant_m",
            "range_max_m",
            "visibility_cleanup_sigmas",
            "visibility_cleanup_step_m",
        )
        non_negative = (
            "multi_height_noise_m2",
            "scanning_duration_s",
            "sensor_beam_angle",
            "range_min_m",
            "visibility_cleanup_end_margin_m",
        )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("float", float) and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise ValueError(f"ElevationMapConfig.{f.name}: expected a number, got {value!r}")
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"ElevationMapConfig.{f.name}: must be finite, got {value!r}")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"ElevationMapConfig.{name}: must be > 0, got {getattr(self, name)!r}")
        for name in non_negative:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"ElevationMapConfig.{name}: must be >= 0, got {getattr(self, name)!r}")
        for name in ("length_cells", "visibility_cleanup_ray_stride"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"ElevationMapConfig.{name}: must be an integer >= 1, got {value!r}")
        if self.length_cells < 2:
            raise ValueError(f"ElevationMapConfig.length_cells: must be >= 2, got {self.length_cells}")
        if not self.max_variance_m2 > self.min_variance_m2:
            raise ValueError(
                f"ElevationMapConfig.max_variance_m2: must exceed min_variance_m2 ({self.min_variance_m2}), "
                f"got {self.max_variance_m2}"
            )
        if not self.range_max_m > self.range_min_m:
            raise ValueError(
                f"ElevationMapConfig.range_max_m: must exceed range_min_m ({self.range_min_m}), got {self.range_max_m}"
            )
        if not isinstance(self.visibility_cleanup, bool):
            raise ValueError(f"ElevationMapConfig.visibility_cleanup: expected a bool, got {self.visibility_cleanup!r}")

    @property
    def length_m(self) -> float:
        """Side of the square map [m]."""
        return self.resolution_m * self.length_cells


@dataclass(frozen=True)
class MapperNodeConfig:
    """What elevation_mapping_node adds to ElevationMapConfig (times are message stamps, i.e. sim
    time when the inputs come from sim_node)."""

    publish_rate_hz: float = 5.0
    """Maps per second on /elevation_map [Hz]: after fusing a scan, the map is published when at
    least 1 / rate has passed (in scan stamps) since the last one, so it leaves right after the scan
    that completes it. 5 Hz gives several maps per set of steps (about 1 s) at 640 KB each; 0 =
    after every scan."""
    pose_buffer_s: float = 2.0
    """History of /odom poses kept for interpolation [s]; older scans are dropped."""
    max_pose_wait_s: float = 1.0
    """A scan newer than the newest pose waits for the next /odom; one still waiting after the
    poses have lagged it by this much is dropped [s]."""
    map_frame: str = "odom"
    """frame_id of the published map (the frame of /odom's poses)."""
    base_frame: str = "base"
    """The robot's base frame (/odom's child_frame_id): the scanner's pose in it comes from
    /tf_static, the chain of fixed transforms from this frame to the scan's header.frame_id."""
    log_throttle_s: float = 2.0
    """At most one warning per kind of bad input per this many seconds [s]."""
    ready_topic: str = "mapper_ready"
    """Announce "ready" here (std_msgs/String, transient local) once /scan and /odom have matched
    their publishers, for sim_node's start_gate_topic: the first map then holds the start-up
    survey's scans (without it, one graph run's map knew 0.4 % of its cells at the first set of
    steps, against 3-4 % in the others, and the robot fell on a tread never mapped). "" = do not
    announce."""

    def __post_init__(self) -> None:
        for name in ("publish_rate_hz", "log_throttle_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"MapperNodeConfig.{name}: must be a finite number >= 0, got {value!r}")
        for name in ("pose_buffer_s", "max_pose_wait_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"MapperNodeConfig.{name}: must be a finite number > 0, got {value!r}")
        if not (isinstance(self.ready_topic, str) and (self.ready_topic == "" or (
                self.ready_topic.strip("/") and not any(c.isspace() for c in self.ready_topic)))):
            raise ValueError(f"MapperNodeConfig.ready_topic: must be \"\" or a topic name, got {self.ready_topic!r}")
        for name in ("map_frame", "base_frame"):
            if not (isinstance(getattr(self, name), str) and getattr(self, name)):
                raise ValueError(f"MapperNodeConfig.{name}: must be a non-empty string, got {getattr(self, name)!r}")
