"""A Hokuyo UTM-30LX-like 2D laser scanner, cast analytically against the world's boxes.

Conventions (sensor_msgs/LaserScan, REP-103, REP-117):
- Laser frame: x along angle 0, angles counter-clockwise about +z, scan plane = laser x-y plane.
  Ray i has angle angle_min + i * angle_increment, direction (cos a, sin a, 0) in the laser frame.
- ranges[i] is the distance (m) from the laser origin to the first surface along ray i:
  * no return within range_max_m (nothing hit, or the hit is beyond range_max_m) -> +inf;
  * a hit closer than range_min_m (including an origin inside a box)             -> -inf;
  * otherwise the true distance plus Gaussian noise N(0, noise_sigma_m^2), clipped to
    [range_min_m, range_max_m] so a valid return stays valid (classification uses the true
    distance, so it does not flicker with the noise). NaN is never produced.
- The scan is instantaneous (no motion distortion), so LaserScan.time_increment = 0.

The exact part (ray_box_distances) is the slab method of Kay & Kajiya (1986) vectorised over
rays x boxes in numpy: for a box [lo, hi] and ray o + t d, per axis a the ray is inside the slab for
t between (lo_a - o_a) / d_a and (hi_a - o_a) / d_a; it hits the box iff max over axes of the near
values <= min over axes of the far values and the far value >= 0. A full 1081-ray scan of a ~30-box
world takes about 1 ms on one core, against about 5 ms for pybullet.rayTestBatch (`gail-footstep
bench --only laser` measures both; test_laser.py checks they agree to 1e-4 m). The pit floor
(geometry.floor_z) is an infinite plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..robot.model import ANYMAL_B, RobotModel
from ..worlds.geometry import TerrainGeometry


@dataclass(frozen=True)
class LaserConfig:
    """Scanner parameters (defaults: Hokuyo UTM-30LX, shared/reference/anymal.md §7)."""

    num_rays: int = 1081
    """Rays per scan (0.25 deg apart over 270 deg)."""
    angle_min: float = -3.0 * math.pi / 4.0
    """rad, angle of the first ray (laser frame, CCW about z)."""
    angle_max: float = 3.0 * math.pi / 4.0
    """rad, angle of the last ray."""
    rate_hz: float = 40.0
    """Scans per second."""
    range_min_m: float = 0.1
    """m, closer hits are reported as -inf."""
    range_max_m: float = 30.0
    """m, no return within this range is reported as +inf."""
    noise_sigma_m: float = 0.01
    """m, standard deviation of the Gaussian range noise (3 sigma = the +-30 mm spec); 0 = exact."""

    def __post_init__(self):
        if isinstance(self.num_rays, bool) or not isinstance(self.num_rays, int) or self.num_rays < 2:
            raise ValueError(f"LaserConfig.num_rays must be an int >= 2, got {self.num_rays!r}")
        if not (-math.pi <= self.angle_min < self.angle_max <= math.pi):
            raise ValueError(
                f"LaserConfig.angle_min/angle_max must satisfy -pi <= angle_min < angle_max <= pi, "
                f"got {self.angle_min}, {self.angle_max}"
            )
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"LaserConfig.rate_hz must be > 0, got {self.rate_hz}")
        if not (0 <= self.range_min_m < self.range_max_m and math.isfinite(self.range_max_m)):
            raise ValueError(
                f"LaserConfig.range_min_m/range_max_m must satisfy 0 <= min < max < inf, "
                f"got {self.range_min_m}, {self.range_max_m}"
            )
        if not (self.noise_sigma_m >= 0 and math.isfinite(self.noise_sigma_m)):
            raise ValueError(f"LaserConfig.noise_sigma_m must be >= 0, got {self.noise_sigma_m}")

    @property
    def angle_increment(self) -> float:
        """rad between consecutive rays (0.25 deg by default)."""
        return (self.angle_max - self.angle_min) / (self.num_rays - 1)

    @property
    def scan_time_s(self) -> float:
        """s between scans (LaserScan.scan_time)."""
        return 1.0 / self.rate_hz

    @property
    def time_increment_s(self) -> float:
        """s between rays (LaserScan.time_increment): 0, the simulated scan is instantaneous."""
        return 0.0

    def angles(self) -> np.ndarray:
        """(num_rays,) rad, angle of each ray."""
        return self.angle_min + self.angle_increment * np.arange(self.num_rays)

    def ray_directions(self) -> np.ndarray:
        """(num_rays, 3) unit ray directions in the laser frame: (cos a, sin a, 0)."""
        a = self.angles()
        return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)


def ray_box_distances(
    origins: np.ndarray,
    dirs: np.ndarray,
    boxes_min: np.ndarray,
    boxes_max: np.ndarray,
    max_range: float = np.inf,
) -> np.ndarray:
    """Distance along each ray to the first axis-aligned box it hits (slab method, vectorised).

    origins: (R, 3), or (3,) for one origin shared by all rays; dirs: (R, 3) unit vectors whose
    components may be 0 (boxes are closed sets: a ray parallel to a slab is in it iff its origin
    is between the planes, faces included). boxes_min/max: (B, 3).
    Returns (R,) distances in m; +inf where nothing is hit within max_range; 0 for an origin
    inside a box.
    """
    o = np.asarray(origins, dtype=float)
    d = np.atleast_2d(np.asarray(dirs, dtype=float))
    lo = np.asarray(boxes_min, dtype=float)
    hi = np.asarray(boxes_max, dtype=float)
    out = np.full(d.shape[0], np.inf)
    if lo.shape[0] == 0:
        return out
    # Rays with the same sign pattern (octant) meet the same plane of each slab first: the near
    # plane is lo_a where d_a >= 0 (hi_a where d_a < 0), so t_near = max_a (near_a - o_a) / d_a
    # and t_far = min_a (far_a - o_a) / d_a without a per-element min/max. signbit keeps -0.0
    # consistent with its 1 / -0.0 = -inf.
    neg = np.signbit(d)
    octant = neg[:, 0] * 4 + neg[:, 1] * 2 + neg[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d  # +-inf where a component is +-0
        for code in np.unique(octant):  # at most 8 groups; never a loop over rays
            idx = np.flatnonzero(octant == code)
            sign = neg[idx[0]]
            near_plane = np.where(sign, hi, lo)  # (B, 3)
            far_plane = np.where(sign, lo, hi)
            o_g = o if o.ndim == 1 else o[idx, None, :]
            rel_near = near_plane - o_g  # (B, 3) or (r, B, 3)
            rel_far = far_plane - o_g
            iv = inv[idx]
            t_near = t_far = None
            for a in range(3):
                tn = iv[:, a, None] * rel_near[..., a]  # (r, B)
                tf = iv[:, a, None] * rel_far[..., a]
                # fmax/fmin skip the NaN of 0 * inf (d_a = 0 with the origin on a face plane):
                # that axis then does not constrain t, i.e. the face belongs to the box.
                t_near = tn if t_near is None else np.fmax(t_near, tn)
                t_far = tf if t_far is None else np.fmin(t_far, tf)
            t_near[(t_near > t_far) | (t_far < 0.0)] = np.inf  # missed, or the box is behind
            out[idx] = t_near.min(axis=1)
    out = np.maximum(out, 0.0)  # an origin inside a box is blocked at once
    out[out > max_range] = np.inf
    return out


def ray_floor_distances(origins: np.ndarray, dirs: np.ndarray, floor_z: float, max_range: float = np.inf) -> np.ndarray:
    """(R,) distance along each ray to the plane z = floor_z, seen from above (+inf otherwise):
    t = (floor_z - o_z) / d_z for d_z < 0 and o_z >= floor_z."""
    o = np.asarray(origins, dtype=float)
    d = np.atleast_2d(np.asarray(dirs, dtype=float))
    oz = o[..., 2]
    dz = d[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where((dz < 0.0) & (oz >= floor_z), (floor_z - oz) / dz, np.inf)
    t = np.broadcast_to(t, (d.shape[0],)).copy()
    t[t > max_range] = np.inf
    return t


class LaserScanner:
    """Simulated scanner over one world: scan(T_world_laser) -> LaserScan ranges."""

    def __init__(self, config: LaserConfig, geometry: TerrainGeometry, seed: int = 0):
        self.config = config
        self.geometry = geometry
        self.dirs_laser = config.ray_directions()
        """(num_rays, 3) unit ray directions in the laser frame."""
        self._rng = np.random.default_rng(seed)
        self._box_centre = (geometry.boxes_min + geometry.boxes_max) / 2
        self._box_half = (geometry.boxes_max - geometry.boxes_min) / 2

    def reset(self, seed: int) -> None:
        """Restart the noise stream (same seed -> same noise sequence)."""
        self._rng = np.random.default_rng(seed)

    def scan_exact(self, T_world_laser: np.ndarray) -> np.ndarray:
        """(num_rays,) float64 true distances in m, +inf where nothing is hit within range_max_m
        (no range_min classification, no noise)."""
        T = np.asarray(T_world_laser, dtype=float)
        origin = T[:3, 3]
        dirs_world = self.dirs_laser @ T[:3, :3].T
        g = self.geometry
        rmax = self.config.range_max_m
        # Only boxes that the scan plane (through the origin, normal = laser z) cuts can be hit:
        # |n . (centre - o)| <= sum_a |n_a| half_a.
        n = T[:3, 2]
        keep = np.abs((self._box_centre - origin) @ n) <= self._box_half @ np.abs(n) + 1e-9
        t = ray_box_distances(origin, dirs_world, g.boxes_min[keep], g.boxes_max[keep], rmax)
        return np.minimum(t, ray_floor_distances(origin, dirs_world, g.floor_z, rmax))

    def scan(self, T_world_laser: np.ndarray) -> np.ndarray:
        """(num_rays,) float32 ranges in m with noise, REP-117: +inf no return, -inf too close.

        The noise is drawn for every ray on every call, so the stream depends only on the seed and
        the number of scans taken."""
        cfg = self.config
        d = self.scan_exact(T_world_laser)
        noise = self._rng.normal(0.0, 1.0, d.shape[0]) * cfg.noise_sigma_m
        valid = np.isfinite(d) & (d >= cfg.range_min_m)
        r = np.where(valid, np.clip(d + noise, cfg.range_min_m, cfg.range_max_m), np.inf)
        r[d < cfg.range_min_m] = -np.inf
        return r.astype(np.float32)

    def scan_from_base(self, T_world_base: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
        """scan() with the laser at the robot's mount: T_world_laser = T_world_base @ T_base_laser."""
        return self.scan(np.asarray(T_world_base, dtype=float) @ model.T_base_laser())
