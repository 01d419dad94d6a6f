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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.robot.kinematics import ik_leg
from sim_bridge.robot.model import ANYMAL_B, LEG_SIGN_X, LEG_SIGN_Y, RobotModel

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
    -crouch * dz / dxy; gives the hind legs reach. 0.12 left a climbing hind foot no room to pass a
    0.2 m nosing under its hip [m]."""
    descent_crouch_per_slope_m: float = 0.0
    """The same on a descent (front feet lower). 0: in a kinematic walk of test.yaml's descents
    (planner replay) a crouch of 0.08-0.12 per slope, or a raise, left the front feet stuck at the
    top edge: crouched, a front shank on the first tread down rests on the edge behind it once the
    base shifts back for the next leg; raised, the front foot is out of reach [m]."""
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
        for name in ("support_margin_m", "com_inset_m", "min_shift_duration_s", "descent_crouch_per_slope_m", "min_base_height_m", "base_height_window_m", "max_leg_length_m", "max_lift_leg_length_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        for name in ("base_speed_m_s", "base_angular_speed_rad_s", "max_tilt_rad"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("pitch_gain", "roll_gain"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be in [0, 1], got {getattr(self, name)}")


# ----------------------------------------------------------------------------- polygon math
def _ccw(poly: np.ndarray) -> np.ndarray:
    """The polygon (N, 2) with counter-clockwise vertex order."""
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return poly if area2 >= 0.0 else poly[::-1]


def signed_edge_distance(p_xy: np.ndarray, poly_xy: np.ndarray) -> float:
    """Signed distance of p (2,) to the boundary of the convex polygon (N, 2): > 0 inside.

    For a CCW edge a->b with unit direction u, the inward normal is n = (-u_y, u_x) and the
    distance of p from that edge's line is n . (p - a); the minimum over edges is the distance to
    the boundary for points inside (and a lower bound of minus the distance outside).
    """
    poly = _ccw(np.asarray(poly_xy, dtype=float))
    p = np.asarray(p_xy, dtype=float)
    a, b = poly, np.roll(poly, -1, axis=0)
    u = b - a
    length = np.linalg.norm(u, axis=1)
    u = u / np.maximum(length, 1e-12)[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    return float(np.min(np.einsum("ij,ij->i", n, p - a)))


def support_margin_ok(p_com_xy: np.ndarray, stance_xy: np.ndarray, margin_m: float) -> bool:
    """True when the CoM projection lies inside the support polygon shrunk by margin_m."""
    return signed_edge_distance(p_com_xy, stance_xy) >= margin_m


def shrink_triangle(tri_xy: np.ndarray, margin_m: float) -> np.ndarray | None:
    """The triangle (3, 2) with every edge moved inward by margin_m, or None when the margin is at
    least the inradius (nothing is left). For a triangle the inset is homothetic about the
    incentre I with ratio (r - margin) / r, r the inradius."""
    tri = _ccw(np.asarray(tri_xy, dtype=float))
    a, b, c = tri
    la, lb, lc = np.linalg.norm(b - c), np.linalg.norm(c - a), np.linalg.norm(a - b)
    perimeter = la + lb + lc
    area = 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    if perimeter <= 0.0 or area <= 0.0:
        return None
    r = 2.0 * area / perimeter
    if margin_m >= r:
        return None
    incentre = (la * a + lb * b + lc * c) / perimeter
    return incentre + (tri - incentre) * ((r - margin_m) / r)


def closest_point_in_triangle(p_xy: np.ndarray, tri_xy: np.ndarray) -> np.ndarray:
    """The point of the (closed) triangle (3, 2) nearest to p (2,)."""
    p = np.asarray(p_xy, dtype=float)
    tri = _ccw(np.asarray(tri_xy, dtype=float))
    if signed_edge_distance(p, tri) >= 0.0:
        return p.copy()
    best, best_d = None, np.inf
    for i in range(3):
        a, b = tri[i], tri[(i + 1) % 3]
        ab = b - a
        s = float(np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
        q = a + s * ab
        d = float(np.linalg.norm(p - q))
        if d < best_d:
            best, best_d = q, d
    return best


# ----------------------------------------------------------------------------- base pose
def rotation_ypr(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3)."""
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def base_orientation_for_footholds(p_world_feet: np.ndarray, config: CrawlConfig) -> tuple[float, float, float]:
    """(yaw, pitch, roll) [rad] of the base for four footholds (4, 3), leg order LF RF LH RH.

    yaw: direction of fore-mid minus hind-mid; pitch = -pitch_gain * atan(dz_fore-hind / dxy) (nose up is
    negative pitch about +y); roll = roll_gain * atan(dz_right-left / dy_left-right).
    """
    f = np.asarray(p_world_feet, dtype=float)
    fore, hind = 0.5 * (f[0] + f[1]), 0.5 * (f[2] + f[3])
    left, right = 0.5 * (f[0] + f[2]), 0.5 * (f[1] + f[3])
    d = fore - hind
    yaw = float(np.arctan2(d[1], d[0]))
    pitch = -config.pitch_gain * float(np.arctan2(d[2], np.hypot(d[0], d[1])))
    lr = left - right
    roll = config.roll_gain * float(np.arctan2(-lr[2], max(np.hypot(lr[0], lr[1]), 1e-6)))
    lim = config.max_tilt_rad
    return yaw, float(np.clip(pitch, -lim, lim)), float(np.clip(roll, -lim, lim))


def base_pose_for_footholds(
    p_world_feet: np.ndarray, p_base_nominal: np.ndarray, config: CrawlConfig, height_fn=None
) -> tuple[np.ndarray, np.ndarray]:
    """(p_world_base (3,), R_world_base (3, 3)) fitted to four footholds: orientation from
    base_orientation_for_footholds, position r = mean_i(p_foot_i - R_yaw p_nom_i) + height offset - crouch * slope (crouch_per_slope_m
    on a climb, descent_crouch_per_slope_m on a descent).
    With height_fn(x, y) (terrain top surface, vectorised) the height is raised, if needed, to
    min_base_height_m above the highest terrain within base_height_window_m of (r_x, r_y)."""
    yaw, pitch, roll = base_orientation_for_footholds(p_world_feet, config)
    R = rotation_ypr(yaw, pitch, roll)
    R_yaw = rotation_ypr(yaw, 0.0, 0.0)
    r = np.mean(np.asarray(p_world_feet) - np.asarray(p_base_nominal) @ R_yaw.T, axis=0)
    f = np.asarray(p_world_feet, dtype=float)
    d = 0.5 * (f[0] + f[1]) - 0.5 * (f[2] + f[3])
    slope = abs(d[2]) / max(float(np.hypot(d[0], d[1])), 1e-6)
    if d[2] >= 0.0:
        r[2] += config.height_offset_m - config.crouch_per_slope_m * min(slope, 1.0)
    else:
        r[2] += config.height_offset_m - config.descent_crouch_per_slope_m * min(slope, 1.0)
    r = lower_for_reach(r, R, f, config)
    if height_fn is not None:
        r[2] = max(r[2], terrain_max_near(height_fn, r[0], r[1], config.base_height_window_m) + config.min_base_height_m)
    return r, R


def lower_for_reach(
    p_world_base: np.ndarray, R_world_base: np.ndarray, p_world_feet: np.ndarray, config: CrawlConfig,
    max_length_m: float | None = None, model: RobotModel = ANYMAL_B,
) -> np.ndarray:
    """The base position lowered (world z) until every foot is within max_length_m (default
    config.max_leg_length_m) of its HFE joint in the base x-z plane. For a foot at v = R^T (p_foot - p) - p_HFE (base frame) with
    sagittal length L = |(v_x, v_z)|, lowering the base by dz changes v by R^T (0, 0, dz), so
    dL/dz ~ -(v . R^T e_z)_xz / L; three Newton steps on the worst leg."""
    p = np.asarray(p_world_base, dtype=float).copy()
    feet = np.asarray(p_world_feet, dtype=float)
    max_len = config.max_leg_length_m if max_length_m is None else float(max_length_m)
    hfe = np.array([model.leg_vectors(i)[0] + model.leg_vectors(i)[1] for i in range(4)])
    ez_b = R_world_base.T @ np.array([0.0, 0.0, 1.0])
    for _ in range(3):
        v = (feet - p) @ R_world_base - hfe
        length = np.hypot(v[:, 0], v[:, 2])
        worst = int(np.argmax(length - max_len))
        excess = float(length[worst] - max_len)
        if excess <= 1e-4:
            break
        # d(length)/d(p_z) = -(v_x ez_x + v_z ez_z) / length (v = R^T (f - p) - hfe).
        rate = (v[worst, 0] * ez_b[0] + v[worst, 2] * ez_b[2]) / length[worst]
        if rate >= -1e-3:  # raising the base would be needed (foot above the hip): leave it
            break
        p[2] -= excess / -rate
    return p


def terrain_max_near(height_fn, x: float, y: float, window_m: float) -> float:
    """Highest terrain z within +- window_m of (x, y) in x and y (5 x 3 samples)."""
    xs, ys = np.meshgrid(x + np.linspace(-window_m, window_m, 5), y + np.linspace(-window_m, window_m, 3))
    return float(np.max(np.asarray(height_fn(xs.ravel(), ys.ravel()), dtype=float)))


def com_xy(p_world_base: np.ndarray, R_world_base: np.ndarray, config: CrawlConfig) -> np.ndarray:
    """Horizontal CoM position (2,) for a base pose (fixed offset com_offset_base_m)."""
    return (np.asarray(p_world_base) + R_world_base @ np.asarray(config.com_offset_base_m))[:2]


def com_base_from_q(q: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Whole-body CoM (3,) in the base frame for joint angles q (12,): base (+ laser payload) and
    every leg's hip, thigh and shank+foot masses at their CoMs. The link CoMs (model.*_com_m, given
    for the left-front leg at q = 0 relative to the link's parent joint) flip x for hind and y for
    right legs like the leg vectors; chain (as fk_leg):
        c_hip = r0 + Rx(q0) c_h,  c_thigh = r0 + Rx(q0) (r1 + Ry(q1) c_t),
        c_shank = r0 + Rx(q0) (r1 + Ry(q1) (r2 + Ry(q2) c_s)).
    On a 0.5 rad-pitched stair stance the legs (45 % of the mass) pull the CoM ~5 cm behind the
    base origin, enough to tip the robot over a diagonal when a hind leg lifts."""
    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    q = np.asarray(q, dtype=float)
    m_base = model.base_mass_kg + model.laser_mass_kg
    acc = model.base_mass_kg * np.asarray(model.base_com_m) + model.laser_mass_kg * np.asarray(model.laser_mount_xyz_m)
    total = m_base
    for leg in range(4):
        r0, r1, r2, _ = model.leg_vectors(leg)
        flip = np.array([LEG_SIGN_X[leg], LEG_SIGN_Y[leg], 1.0])
        A = rx(q[3 * leg])
        B = A @ ry(q[3 * leg + 1])
        C = B @ ry(q[3 * leg + 2])
        c_hip = r0 + A @ (np.asarray(model.hip_com_m) * flip)
        c_thigh = r0 + A @ r1 + B @ (np.asarray(model.thigh_com_m) * flip)
        c_shank = r0 + A @ r1 + B @ r2 + C @ (np.asarray(model.shank_com_m) * flip)
        acc = acc + model.hip_mass_kg * c_hip + model.thigh_mass_kg * c_thigh + model.shank_mass_kg * c_shank
        total += model.hip_mass_kg + model.thigh_mass_kg + model.shank_mass_kg
    return acc / total


def com_base_from_feet(p_base_feet: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Whole-body CoM (3,) in the base frame with the feet at p_base_feet (4, 3) (IK; a leg whose
    foot is out of reach keeps its nominal angles)."""
    q = model.nominal_joint_positions().copy()
    for leg in range(4):
        res = ik_leg(np.asarray(p_base_feet[leg], dtype=float), leg, model)
        if res.ok:
            q[3 * leg : 3 * leg + 3] = res.q
    return com_base_from_q(q, model)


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
    incentre, the safest point there is). With p_world_feet (4, 3) the CoM is the whole-body CoM
    (com_base_from_feet) of the legs reaching those feet, else the base plus com_offset_base_m."""
    p = np.asarray(p_world_base, dtype=float).copy()
    c = com_xy(p, R_world_base, config)
    if p_world_feet is not None:  # whole-body CoM with the legs at these feet (fixed point, 2 passes)
        for _ in range(2):
            off = R_world_base @ com_base_from_feet((np.asarray(p_world_feet) - p) @ R_world_base, model)
            c = p[:2] + off[:2]
            tri_t = shrink_triangle(stance_xy, config.support_margin_m + config.com_inset_m)
            if tri_t is None:
                break
            p[:2] += closest_point_in_triangle(c, tri_t) - c
        c = p[:2] + (R_world_base @ com_base_from_feet((np.asarray(p_world_feet) - p) @ R_world_base, model))[:2]
    tri = shrink_triangle(stance_xy, config.support_margin_m + config.com_inset_m)
    ok = True
    if tri is None:
        tri = shrink_triangle(stance_xy, config.support_margin_m)
        ok = tri is not None
        if tri is None:
            tri = np.asarray(stance_xy, dtype=float)
            target = tri.mean(axis=0)
            p[:2] += target - c
            return p, False
    target = closest_point_in_triangle(c, tri)
    p[:2] += target - c
    return p, ok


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
    feet = np.asarray(p_world_stance, dtype=float).copy()
    feet[leg] = p_world_target
    p, R = base_pose_for_footholds(feet, p_base_nominal, config, height_fn)
    stance = [i for i in range(4) if i != leg]
    p, ok = shift_base_into_support(p, R, np.asarray(p_world_stance, dtype=float)[stance, :2], config, feet)
    # The shift moved the base horizontally: both rules again, and the swing leg's foot must stay
    # within reach where it stands until it lifts (it carries load through the shift): at the top
    # of a flight the pose fitted with a hind foot already on the top lifts the base 7 cm above
    # what that foot, still a tread lower, can reach (a fall on train.yaml up00_r196t338s3).
    p = lower_for_reach(p, R, feet, config)
    p = lower_for_reach(p, R, np.asarray(p_world_stance, dtype=float), config, config.max_lift_leg_length_m)
    if height_fn is not None:
        p[2] = max(p[2], terrain_max_near(height_fn, p[0], p[1], config.base_height_window_m) + config.min_base_height_m)
    return p, R, ok
