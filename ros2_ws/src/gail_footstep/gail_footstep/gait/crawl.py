"""Static crawl gait: leg order, support-polygon math and the base pose that keeps the CoM safe.

A set of steps moves the four legs one at a time in CRAWL_ORDER (left hind, left front, right hind,
right front: the classic statically stable walk, each front leg follows its own side's hind leg so
that a hind foot never lands where the front foot still stands). Before a leg lifts, the base moves
so that the CoM's ground projection lies inside the triangle of the other three feet shrunk by the
support margin (0.04 m in free gait). Base orientation and height follow the footholds as free
gait's base auto-motion does (shared/reference/free_gait.md):

- yaw along the hind-to-fore midpoint direction;
- pitch (and roll) fitted to the footholds, scaled by pitch_gain (0.7 in free gait);
- position: least squares of |p_foot - (r + R_yaw p_nominal)|^2, i.e. r = mean_i(p_foot_i - R_yaw
  p_nom_i), then the horizontal part moved into the shrunk support triangle. Unlike free gait the
  fit uses the yaw-only rotation: with the pitched R the fit puts the base (and the CoM) behind the
  feet's centroid by |z_nom| sin(pitch) (about 0.2 m on a 27 deg stair), which a crawl cannot
  balance; the gravity-aligned fit keeps the CoM over the centre of the four feet;
- height: that fit plus height_offset_m, crouched per unit slope on a climb (hind-leg reach), then
  lowered until no foot is farther than max_leg_length_m from its HFE joint (lower_for_reach: the
  hind legs going down a flight), then, with a terrain height function, raised to at least
  min_base_height_m above the terrain near the base (the fall rule is 0.25 m below the base).

The CoM is taken as the base origin plus a fixed offset in the base frame (com_offset_base_m),
which on this robot is within 2 cm of the whole-body CoM for stance-like configurations.
Arrays: feet (4, 3) in leg order LF RF LH RH, world frame (`odom`), metres.

The module is just over 400 lines: the base-pose fit and its float fast path stay together so
that the two cannot drift (the support and CoM math are gait/support.py and gait/com.py).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# The scalar kinematics API: the IK core, its per-model constants and their cache, libm's hypot.
from sim_bridge.robot.kinematics import by_model, hypot
from gail_footstep.gait.com import _com_offset_xy, com_base_from_feet, com_base_from_q
from gail_footstep.gait.support import (
    _closest_point_in_triangle,
    _shrink_triangle,
    _xy_list,
    closest_point_in_triangle,
    shrink_triangle,
    signed_edge_distance,
    support_margin_ok,
)
from sim_bridge.robot.model import ANYMAL_B, RobotModel

__all__ = [  # the support and CoM math is re-exported: the crawl's public API stays one module
    "CRAWL_ORDER",
    "CrawlConfig",
    "base_orientation_for_footholds",
    "base_pose_for_footholds",
    "closest_point_in_triangle",
    "com_base_from_feet",
    "com_base_from_q",
    "com_xy",
    "lower_for_reach",
    "pre_swing_base_pose",
    "rotation_ypr",
    "shift_base_into_support",
    "shift_duration_s",
    "shrink_triangle",
    "signed_edge_distance",
    "support_margin_ok",
    "terrain_max_near",
]

# LH, LF, RH, RF as indices into LEG_NAMES = (LF, RF, LH, RH).
CRAWL_ORDER: tuple[int, ...] = (2, 0, 3, 1)


@dataclass(frozen=True)
class CrawlConfig:
    """Crawl gait / base motion parameters."""

    order: tuple[int, ...] = CRAWL_ORDER
    """Leg indices (LF=0, RF=1, LH=2, RH=3) in swing order; a permutation of 0..3."""
    support_margin_m: float = 0.04
    """The support triangle is shrunk by this much before the CoM check [m]."""
    com_inset_m: float = 0.03
    """The base is aimed this much deeper inside the shrunk triangle than required, to leave room
    for the sway of position-controlled joints when the leg lifts [m]."""
    pitch_gain: float = 1.0
    """Base pitch / roll = gain x the footholds' slope angle (free gait: 0.7). 1.0 here: with the
    gravity-aligned position fit, a base pitched less than the stairs leaves the hind legs (only
    ~7 cm from full extension at the nominal stance) out of reach on a 27 deg flight."""
    roll_gain: float = 0.0
    """Base roll = gain x the footholds' left-right slope angle. 0 on stairs (level across); the
    crawl puts one side a tread higher for half a set, which must not tilt the base [-]."""
    height_offset_m: float = -0.06
    """Added to the least-squares base height: negative crouches, leaving more reach [m]."""
    crouch_per_slope_m: float = 0.08
    """Further crouch per unit slope (tan) of the footholds on a climb (front feet higher):
    -crouch * dz / dxy; gives the hind legs reach. A deeper crouch (0.12) leaves a climbing hind
    foot no room to pass a 0.2 m nosing under its hip [m]."""
    descent_crouch_per_slope_m: float = 0.0
    """The same on a descent (front feet lower). 0: on a descent a crouch (0.08-0.12 per slope)
    or a raise leaves the front feet stuck at the top edge: crouched, a front shank on the first
    tread down rests on the edge behind it once the base shifts back for the next leg; raised, the
    front foot is out of reach [m]."""
    max_leg_length_m: float = 0.51
    """The fitted base is lowered until no foot is farther than this from its HFE joint in the
    base's x-z plane (the IK reaches 0.55; the controller searches 2-8 cm below a target and the
    base sways). Going down a flight the hind feet stand a tread or two above the front ones and
    the plain fit leaves them at full extension [m]."""
    max_lift_leg_length_m: float = 0.54
    """The same bound for the swing leg's foot where it stands during the pre-swing shift (it
    carries load until it lifts; free gait allows 0.565 for a leg about to swing on ANYmal) [m]."""
    com_offset_base_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """CoM position in the base frame used for the support check [m]."""
    base_speed_m_s: float = 0.12
    """Base shift speed [m/s] (free gait: 0.2)."""
    base_angular_speed_rad_s: float = 0.28
    """Base rotation speed [rad/s] (free gait: 0.28)."""
    min_shift_duration_s: float = 0.3
    """Lower bound of a base shift [s] (free gait: 0.1)."""
    max_tilt_rad: float = 0.55
    """Base pitch and roll are clipped to +- this (the fall threshold is 0.8 rad) [rad]."""
    min_base_height_m: float = 0.30
    """With a terrain height function, the base origin is kept at least this high above the
    highest terrain within base_height_window_m (along x and y) of it: the fall rule is 0.25 m
    above the terrain below the base, and at the top of a descent the crouched, nose-down base
    otherwise passes 0.25 m over the upper landing's edge [m]."""
    base_height_window_m: float = 0.04
    """Half-width of that window. Between two planned poses the controller's shift leads with z
    on a climb and lags with it on a descent, so a riser crossed mid-shift is passed high [m]."""

    def __post_init__(self) -> None:
        if sorted(self.order) != [0, 1, 2, 3]:
            raise ValueError(f"order: must be a permutation of 0..3, got {self.order}")
        for name in (
            "support_margin_m",
            "com_inset_m",
            "min_shift_duration_s",
            "descent_crouch_per_slope_m",
            "min_base_height_m",
            "base_height_window_m",
            "max_leg_length_m",
            "max_lift_leg_length_m",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        for name in ("base_speed_m_s", "base_angular_speed_rad_s", "max_tilt_rad"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("pitch_gain", "roll_gain"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be in [0, 1], got {getattr(self, name)}")



# ----------------------------------------------------------------------------- base pose
def _rotation_ypr(yaw: float, pitch: float, roll: float) -> tuple:
    """rotation_ypr as three row tuples."""
    cy, sy, cp, sp, cr, sr = (
        math.cos(yaw),
        math.sin(yaw),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(roll),
        math.sin(roll),
    )
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


def rotation_ypr(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3)."""
    return np.array(_rotation_ypr(yaw, pitch, roll))


def _rows(a) -> list:
    """An (N, 3) array-like (or R (3, 3)) as a list of rows of floats."""
    return np.asarray(a, dtype=float).tolist()


def _fore_minus_hind(f: list) -> tuple[float, float, float]:
    """d = fore-mid - hind-mid = (f_LF + f_RF) / 2 - (f_LH + f_RH) / 2 on four (x, y, z) rows."""
    return tuple(0.5 * (f[0][j] + f[1][j]) - 0.5 * (f[2][j] + f[3][j]) for j in range(3))


def _base_orientation(f: list, config: CrawlConfig) -> tuple[float, float, float]:
    """base_orientation_for_footholds on four (x, y, z) rows (math.atan2: libm's, as np.arctan2 on
    scalars, without numpy's per-call overhead)."""
    (f0x, f0y, f0z), (f1x, f1y, f1z), (f2x, f2y, f2z), (f3x, f3y, f3z) = f[0], f[1], f[2], f[3]
    dx, dy, dz = _fore_minus_hind(f)
    # lr = left-mid - right-mid
    lrx, lry, lrz = (
        0.5 * (f0x + f2x) - 0.5 * (f1x + f3x),
        0.5 * (f0y + f2y) - 0.5 * (f1y + f3y),
        0.5 * (f0z + f2z) - 0.5 * (f1z + f3z),
    )
    yaw = math.atan2(dy, dx)
    pitch = -config.pitch_gain * math.atan2(dz, hypot(dx, dy))
    roll = config.roll_gain * math.atan2(-lrz, max(hypot(lrx, lry), 1e-6))
    lim = config.max_tilt_rad
    return yaw, min(max(pitch, -lim), lim), min(max(roll, -lim), lim)


def base_orientation_for_footholds(p_world_feet: np.ndarray, config: CrawlConfig) -> tuple[float, float, float]:
    """(yaw, pitch, roll) [rad] of the base for four footholds (4, 3), leg order LF RF LH RH.

    yaw: direction of fore-mid minus hind-mid; pitch = -pitch_gain * atan(dz_fore-hind / dxy) (nose up is
    negative pitch about +y); roll = roll_gain * atan(dz_right-left / dy_left-right).
    """
    return _base_orientation(_rows(p_world_feet), config)


def _base_pose(f: list, p_nom: list, config: CrawlConfig, height_fn=None) -> tuple[list, tuple]:
    """base_pose_for_footholds on rows of floats: ([x, y, z], R as row tuples)."""
    yaw, pitch, roll = _base_orientation(f, config)
    R = _rotation_ypr(yaw, pitch, roll)
    # r = mean_i (p_foot_i - R_yaw p_nom_i), R_yaw p = (cos(yaw) x - sin(yaw) y, sin(yaw) x + cos(yaw) y, z)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = ry = rz = 0.0
    for (fx, fy, fz), (nx, ny, nz) in zip(f, p_nom):
        rx += fx - (cy * nx - sy * ny)
        ry += fy - (sy * nx + cy * ny)
        rz += fz - nz
    rx, ry, rz = rx / 4.0, ry / 4.0, rz / 4.0
    dx, dy, dz = _fore_minus_hind(f)  # the slope of d
    slope = abs(dz) / max(hypot(dx, dy), 1e-6)
    if dz >= 0.0:
        rz += config.height_offset_m - config.crouch_per_slope_m * min(slope, 1.0)
    else:
        rz += config.height_offset_m - config.descent_crouch_per_slope_m * min(slope, 1.0)
    r = _lower_for_reach([rx, ry, rz], R, f, config.max_leg_length_m, ANYMAL_B)
    if height_fn is not None:
        r[2] = max(
            r[2], terrain_max_near(height_fn, r[0], r[1], config.base_height_window_m) + config.min_base_height_m
        )
    return r, R


def base_pose_for_footholds(
    p_world_feet: np.ndarray, p_base_nominal: np.ndarray, config: CrawlConfig, height_fn=None
) -> tuple[np.ndarray, np.ndarray]:
    """(p_world_base (3,), R_world_base (3, 3)) fitted to four footholds: orientation from
    base_orientation_for_footholds, position r = mean_i(p_foot_i - R_yaw p_nom_i) + height offset - crouch *
    slope (crouch_per_slope_m
    on a climb, descent_crouch_per_slope_m on a descent).
    With height_fn(x, y) (terrain top surface, vectorised) the height is raised, if needed, to
    min_base_height_m above the highest terrain within base_height_window_m of (r_x, r_y)."""
    r, R = _base_pose(_rows(p_world_feet), _rows(p_base_nominal), config, height_fn)
    return np.array(r), np.array(R)


@by_model
def _hfe_positions(model: RobotModel) -> tuple:
    """Base -> HFE joint r0 + r1 per leg at q = 0 (HAA rotation ignored, as lower_for_reach does)."""
    return tuple(tuple((model.leg_vectors(i)[0] + model.leg_vectors(i)[1]).tolist()) for i in range(4))


def _lower_for_reach(p: list, R: tuple, feet: list, max_len: float, model: RobotModel) -> list:
    """lower_for_reach on floats: p [x, y, z], R row tuples, feet rows; returns a new list."""
    px, py, pz = p
    (R00, R01, R02), (R10, R11, R12), (R20, R21, R22) = R
    ez0, ez2 = R20, R22  # R^T e_z, x and z
    hfe = _hfe_positions(model)
    for _ in range(3):
        worst, excess = -1, 0.0  # excess is read only once worst >= 0
        for i, (fx, fy, fz) in enumerate(feet[:4]):
            # v = R^T (f - p) - p_HFE, L = |(v_x, v_z)|
            dx, dy, dz = fx - px, fy - py, fz - pz
            vx = dx * R00 + dy * R10 + dz * R20 - hfe[i][0]
            vz = dx * R02 + dy * R12 + dz * R22 - hfe[i][2]
            length = hypot(vx, vz)
            e = length - max_len
            if worst < 0 or e > excess or e != e:  # np.argmax: the first maximum, NaN first
                worst, excess, wx, wz, wl = i, e, vx, vz, length
                if e != e:
                    break
        if excess <= 1e-4:
            break
        # d(length)/d(p_z) = -(v_x ez_x + v_z ez_z) / length (v = R^T (f - p) - hfe).
        rate = (wx * ez0 + wz * ez2) / wl
        if rate >= -1e-3:  # raising the base would be needed (foot above the hip): leave it
            break
        pz -= excess / -rate
    return [px, py, pz]


def lower_for_reach(
    p_world_base: np.ndarray, R_world_base: np.ndarray, p_world_feet: np.ndarray, config: CrawlConfig,
    max_length_m: float | None = None, model: RobotModel = ANYMAL_B,
) -> np.ndarray:
    """The base position lowered (world z) until every foot is within max_length_m (default
    config.max_leg_length_m) of its HFE joint in the base x-z plane. For a foot at v = R^T (p_foot - p) -
    p_HFE (base frame) with
    sagittal length L = |(v_x, v_z)|, lowering the base by dz changes v by R^T (0, 0, dz), so
    dL/dz ~ -(v . R^T e_z)_xz / L; three Newton steps on the worst leg."""
    max_len = config.max_leg_length_m if max_length_m is None else float(max_length_m)
    R = tuple(tuple(row) for row in _rows(R_world_base))
    p = np.asarray(p_world_base, dtype=float).reshape(3).tolist()
    return np.array(_lower_for_reach(p, R, _rows(p_world_feet), max_len, model))


def terrain_max_near(height_fn, x: float, y: float, window_m: float) -> float:
    """Highest terrain z within +- window_m of (x, y) in x and y (5 x 3 samples)."""
    dx, dy = _window_offsets(float(window_m))
    return float(np.max(np.asarray(height_fn(x + dx, y + dy), dtype=float)))


@functools.lru_cache(maxsize=8)
def _window_offsets(window_m: float) -> tuple[np.ndarray, np.ndarray]:
    """terrain_max_near's 5 x 3 grid of offsets, raveled (the meshgrid of two linspaces), made
    once per window (read-only)."""
    dx, dy = np.meshgrid(np.linspace(-window_m, window_m, 5), np.linspace(-window_m, window_m, 3))
    dx, dy = dx.ravel(), dy.ravel()
    dx.flags.writeable = dy.flags.writeable = False
    return dx, dy


def com_xy(p_world_base: np.ndarray, R_world_base: np.ndarray, config: CrawlConfig) -> np.ndarray:
    """Horizontal CoM position (2,) for a base pose (fixed offset com_offset_base_m)."""
    return (np.asarray(p_world_base) + R_world_base @ np.asarray(config.com_offset_base_m))[:2]


def _shift_base_into_support(p: list, R: tuple, stance_xy: list, config: CrawlConfig, feet: list | None,
                             model: RobotModel) -> tuple[list, bool]:
    """shift_base_into_support on floats: p [x, y, z], R row tuples, stance [(x, y)] * 3, feet rows."""
    px, py, pz = p
    # The shrunk triangle depends on the stance only: computed once, not per pass.
    tri_t = _shrink_triangle(stance_xy, config.support_margin_m + config.com_inset_m)
    if feet is not None:  # whole-body CoM with the legs at these feet (fixed point, 2 passes)
        for _ in range(2):
            ox, oy = _com_offset_xy([px, py, pz], R, feet, model)
            cx, cy = px + ox, py + oy
            if tri_t is None:
                break
            tx, ty = _closest_point_in_triangle(cx, cy, tri_t)
            px += tx - cx
            py += ty - cy
        ox, oy = _com_offset_xy([px, py, pz], R, feet, model)
        cx, cy = px + ox, py + oy
    else:
        o0, o1, o2 = config.com_offset_base_m
        cx = px + (R[0][0] * o0 + R[0][1] * o1 + R[0][2] * o2)
        cy = py + (R[1][0] * o0 + R[1][1] * o1 + R[1][2] * o2)
    tri, ok = tri_t, True
    if tri is None:
        tri = _shrink_triangle(stance_xy, config.support_margin_m)
        ok = tri is not None
        if tri is None:  # nothing left even of the bare margin: the stance triangle's centroid
            (ax, ay), (bx, by), (qx, qy) = stance_xy
            px += (ax + bx + qx) / 3.0 - cx
            py += (ay + by + qy) / 3.0 - cy
            return [px, py, pz], False
    tx, ty = _closest_point_in_triangle(cx, cy, tri)
    return [px + (tx - cx), py + (ty - cy), pz], ok


def shift_base_into_support(
    p_world_base: np.ndarray,
    R_world_base: np.ndarray,
    stance_xy: np.ndarray,
    config: CrawlConfig,
    p_world_feet: np.ndarray | None = None,
    model: RobotModel = ANYMAL_B,
) -> tuple[np.ndarray, bool]:
    """Move the base horizontally (least distance) so the CoM projection lies in the stance triangle
    (3, 2) shrunk by support_margin + com_inset. Returns (p_world_base (3,), ok); ok is False when
    the triangle is too small for even the bare support margin (the base is then put at the
    centroid of the stance triangle). With p_world_feet (4, 3) the CoM is the whole-body CoM
    (com_base_from_feet) of the legs reaching those feet, else the base plus com_offset_base_m."""
    R = tuple(tuple(row) for row in _rows(R_world_base))
    feet = None if p_world_feet is None else _rows(p_world_feet)
    p = np.asarray(p_world_base, dtype=float).reshape(3).tolist()
    p, ok = _shift_base_into_support(p, R, _xy_list(stance_xy), config, feet, model)
    return np.array(p), ok


def shift_duration_s(dp_m: float, dangle_rad: float, config: CrawlConfig) -> float:
    """free gait's base motion duration: max(distance / v, angle / w, minimum)."""
    return max(dp_m / config.base_speed_m_s, dangle_rad / config.base_angular_speed_rad_s, config.min_shift_duration_s)


def pre_swing_base_pose(
    p_world_stance: np.ndarray,
    leg: int,
    p_world_target: np.ndarray,
    p_base_nominal: np.ndarray,
    config: CrawlConfig,
    height_fn=None,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The base pose a crawl moves to before `leg` lifts: fitted to the footholds with that leg
    already at its target, then shifted so the CoM is inside the other three feet's shrunk
    triangle (whole-body CoM, legs at the stance feet and the swing leg at its target).
    height_fn: see base_pose_for_footholds. Returns (p_world_base, R_world_base, support_ok)."""
    stance_arr = np.asarray(p_world_stance, dtype=float)
    feet_arr = stance_arr.copy()
    feet_arr[leg] = p_world_target
    stance, feet = stance_arr.tolist(), feet_arr.tolist()
    p, R = _base_pose(feet, _rows(p_base_nominal), config, height_fn)
    stance_xy = [(stance[i][0], stance[i][1]) for i in range(4) if i != leg]
    p, ok = _shift_base_into_support(p, R, stance_xy, config, feet, ANYMAL_B)
    # The shift moved the base horizontally: both rules again, and the swing leg's foot must stay
    # within reach where it stands until it lifts (it carries load through the shift): at the top
    # of a flight the pose fitted with a hind foot already on the top lifts the base 7 cm above
    # what that foot, still a tread lower, can reach, and the robot falls.
    p = _lower_for_reach(p, R, feet, config.max_leg_length_m, ANYMAL_B)
    p = _lower_for_reach(p, R, stance, config.max_lift_leg_length_m, ANYMAL_B)
    if height_fn is not None:
        p[2] = max(
            p[2], terrain_max_near(height_fn, p[0], p[1], config.base_height_window_m) + config.min_base_height_m
        )
    return np.array(p), np.array(R), ok
