"""Laser noise model: the height variance of each measured point, in the map frame.

Fankhauser et al. 2014, Sec. III-A, for a planar laser (LaserSensorProcessor). In a beam-aligned
frame {u (along the beam), l1, l2 (lateral)} the point's covariance is
S = diag(sigma_along^2, sigma_lat^2, sigma_lat^2) with

    sigma_along = min_radius                       (range noise)
    sigma_lat   = beam_constant + beam_angle * d   (beam divergence, grows with range d)

Rotated into the map frame, Sigma_s = J_s S J_s^T = sigma_along^2 u u^T + sigma_lat^2 (I - u u^T),
and its z-z element is the sensor term of the point's height variance:

    sigma_p^2 = sigma_along^2 u_z^2 + sigma_lat^2 (1 - u_z^2)  +  j_q Sigma_q j_q^T  +  Sigma_t[z, z]

where u is the unit beam direction in the map frame. This models the along-beam noise along the
actual beam; the reference puts it on the sensor's z axis (a depth-camera convention), which for a
planar laser is a lateral direction.

The pose terms: p_map = R p_laser + t. A small rotation d_theta (map frame) moves the point by
d_theta x (R p_laser) = -[v]x d_theta with v = R p_laser = d u, whose z row is j_q = (v_y, -v_x, 0).
In this project the pose comes from the simulator's ground-truth odometry, so Sigma_q = Sigma_t = 0
and both terms vanish; they are kept so a real robot's odometry covariance can be plugged in.
"""

from __future__ import annotations

import numpy as np

from .config import ElevationMapConfig


def beam_directions(angles_rad: np.ndarray, R_map_laser: np.ndarray) -> np.ndarray:
    """Unit beam directions in the map frame, shape (n, 3), for scan angles (n,) [rad].

    REP-117 / LaserScan: the beam at angle a points along (cos a, sin a, 0) in the laser frame.
    """
    a = np.asarray(angles_rad, dtype=float)
    # R @ (cos a, sin a, 0) = cos a * R[:, 0] + sin a * R[:, 1]
    return np.outer(np.cos(a), R_map_laser[:, 0]) + np.outer(np.sin(a), R_map_laser[:, 1])


def point_height_variance(
    ranges_m: np.ndarray,
    u_map: np.ndarray,
    config: ElevationMapConfig,
    Sigma_pose: np.ndarray | None = None,
) -> np.ndarray:
    """Height variance sigma_p^2 [m^2] of laser points, shape (n,).

    ranges_m (n,) [m], u_map (n, 3) unit beam directions in the map frame. Sigma_pose (6, 6) is
    the covariance of the sensor pose in the map frame, ordered (x, y, z, rotation vector about x,
    y, z) [m^2, rad^2]; None means a perfectly known pose (this project's ground-truth odometry).
    """
    d = np.asarray(ranges_m, dtype=float)
    uz2 = u_map[:, 2] * u_map[:, 2]
    sigma_lat = config.sensor_beam_constant_m + config.sensor_beam_angle * d
    var = config.sensor_min_radius_m**2 * uz2 + sigma_lat * sigma_lat * (1.0 - uz2)
    if Sigma_pose is not None:
        Sigma_pose = np.asarray(Sigma_pose, dtype=float)
        # Rotation term: j_q = (v_y, -v_x, 0) with v = d u;  j_q Sigma_q j_q^T.
        vx, vy = d * u_map[:, 0], d * u_map[:, 1]
        Sq = Sigma_pose[3:, 3:]
        var = var + vy * vy * Sq[0, 0] - 2.0 * vx * vy * Sq[0, 1] + vx * vx * Sq[1, 1]
        # Translation term: the sensor's own height uncertainty.
        var = var + Sigma_pose[2, 2]
    return var
