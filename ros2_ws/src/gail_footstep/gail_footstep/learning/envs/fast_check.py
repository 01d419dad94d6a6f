"""Feasibility of one set of steps in the fast env, from exact geometry (no physics).

A set moves the legs one at a time in the crawl order (gait.crawl.CRAWL_ORDER). For each leg k,
with the stance S (earlier legs already at their footholds) and target t_k:
1. foothold: t_k on the course (0 <= x <= x_end, |y| <= width/2 - foot radius); the foot lands on
   the surface under it (z_land = h(x, y) + r) when t_k's z lies in
   [z_land - riser_tolerance, z_land + touchdown_search_depth] (the controller's touchdown search
   and its "inside a riser" refusal); at least min_edge_distance_m from every step edge.
2. step length |t_k - s_k| <= max_step_length_m (the controller's limit).
3. swing clearance: the highest terrain under the straight path (widened by the foot radius) may
   be at most max_lift_m above max(z_start, z_land) (a swing over two risers at once is refused).
4. support polygon: the pre-swing base pose (gait.crawl.pre_swing_base_pose: fitted to the
   footholds, then shifted so the CoM lies in the three stance feet's triangle shrunk by the
   support margin) must exist (support_ok).
5. reach: from that base pose, the three stance feet and the swing leg's landing point must pass
   kinematics.is_reachable (not the swing leg's start: the controller lets that foot leave the
   ground during the shift, clamping its IK toward the nominal stance).
6. fall-equivalent: that base pose's |pitch| and |roll| <= fall_max_tilt_rad and its height above
   the terrain below it >= fall_min_base_height_m (sim_bridge.robot.model).
With controller_rules (off by default; see the field) each target first goes through the step controller's own refusal /
shortening rules (FastCheckConfig.controller_rules), so what physics would fix is fixed here too.
Units: metres, radians; `odom` = world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.gait.controller import ControllerConfig, StepController
from gail_footstep.gait.crawl import CrawlConfig, pre_swing_base_pose
from sim_bridge.robot.kinematics import is_reachable, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES, RobotModel
from sim_bridge.robot.transforms import matrix_to_rpy


@dataclass(frozen=True)
class FastCheckConfig:
    """Thresholds of the fast env's feasibility check (the rest come from the gait configs)."""

    min_edge_distance_m: float = 0.04
    """A foot centre closer than this to a step edge is not a foothold (foot radius 0.031) [m]."""
    max_lift_m: float = 0.30
    """Most terrain rise under one swing above the higher of its end points [m]."""
    controller_rules: bool = False
    """Before the checks, pass each target through the step controller's own target rules
    (gait.controller.StepController._feasible_target: NaN or inside a riser -> keep the foot;
    longer than max_step_length_m -> shortened; swing leg out of reach from its pre-swing pose ->
    shortened to the longest reachable fraction, on the surface), so the fast env accepts and
    refuses what physics does instead of ending the episode on a target the controller would fix.
    Off (default): such targets are infeasible (a stricter signal). On, the scripted expert stalls
    on descents in the fast env more often than off (and than in physics): the fast env's
    kinematic base poses do not match the controller's closely enough for its rules [-]."""

    def __post_init__(self) -> None:
        if not self.min_edge_distance_m >= 0.0:
            raise ValueError(f"min_edge_distance_m: must be >= 0, got {self.min_edge_distance_m}")
        if not self.max_lift_m > 0.0:
            raise ValueError(f"max_lift_m: must be > 0, got {self.max_lift_m}")


@dataclass
class SetResult:
    """Outcome of one set: ok, the reason when not, the landed feet (4, 3) and the base poses
    [(p (3,), R (3, 3))] before each swing plus the final one fitted to the landed feet."""

    ok: bool
    reason: str
    p_world_feet: np.ndarray
    base_poses: list


def _landing(geometry, target: np.ndarray, ctrl: ControllerConfig, cfg: FastCheckConfig, model: RobotModel):
    """(landed foot (3,), '') or (None, reason) for one target (check 1)."""
    x, y, z = (float(v) for v in target)
    r = model.foot_radius_m
    if not (0.0 <= x <= geometry.x_end and abs(y) <= 0.5 * geometry.width - r):
        return None, "off the course"
    z_land = float(geometry.height_at(x, y)) + r
    if z < z_land - ctrl.riser_tolerance_m:
        return None, f"inside the terrain ({z - z_land:+.3f} m)"
    if z > z_land + ctrl.touchdown_search_depth_m:
        return None, f"above the surface by {z - z_land:.3f} m (beyond the touchdown search)"
    if float(geometry.edge_distance(x)) < cfg.min_edge_distance_m:
        return None, f"{float(geometry.edge_distance(x)):.3f} m from a step edge"
    return np.array([x, y, z_land]), ""


def _max_terrain(geometry, p0: np.ndarray, p1: np.ndarray, r: float) -> float:
    s = np.linspace(0.0, 1.0, 25)
    xs = p0[0] + s * (p1[0] - p0[0])
    ys = p0[1] + s * (p1[1] - p0[1])
    d = np.sign(p1[0] - p0[0]) * r
    return float(max(np.max(geometry.height_at(xs + k * d, ys)) for k in (-1.0, 0.0, 1.0))) + r


def check_set(
    geometry,
    p_world_feet: np.ndarray,
    p_world_targets: np.ndarray,
    config: FastCheckConfig = FastCheckConfig(),
    crawl: CrawlConfig = CrawlConfig(),
    controller: ControllerConfig = ControllerConfig(),
    model: RobotModel = ANYMAL_B,
) -> SetResult:
    """Run checks 1-6 (module doc) leg by leg in crawl order; stops at the first failure."""
    feet = np.asarray(p_world_feet, dtype=float).copy()
    targets = np.asarray(p_world_targets, dtype=float).copy()
    p_nom = nominal_foot_positions(model)
    poses: list = []
    ctrl = None
    if config.controller_rules:
        ctrl = StepController(controller, crawl=crawl, model=model, height_fn=geometry.height_at)
        ctrl._events = []  # update() creates it per tick; the rules below report refusals into it
    elif not np.isfinite(targets).all():
        return SetResult(False, "non-finite target", feet, poses)
    for leg in crawl.order:
        name = LEG_NAMES[leg]
        if ctrl is not None:  # the controller's own rules, from the stance the set has reached
            ctrl.p_world_stance = feet.copy()
            targets[leg] = ctrl._feasible_target(leg, targets[leg])[0]
            if np.linalg.norm(targets[leg] - feet[leg]) < controller.min_step_length_m:
                # Kept (or too short to swing): the foot stays; the base still shifts for it.
                p_b, R_b, _ = pre_swing_base_pose(feet, leg, feet[leg], p_nom, crawl)
                poses.append((p_b, R_b))
                continue
        land, why = _landing(geometry, targets[leg], controller, config, model)
        if land is None:
            return SetResult(False, f"{name}: foothold {why}", feet, poses)
        start = feet[leg].copy()
        if np.linalg.norm(land - start) > controller.max_step_length_m:
            return SetResult(False, f"{name}: step longer than {controller.max_step_length_m} m", feet, poses)
        if _max_terrain(geometry, start, land, model.foot_radius_m) - max(start[2], land[2]) > config.max_lift_m:
            return SetResult(False, f"{name}: swing cannot clear the risers", feet, poses)
        p_b, R_b, support_ok = pre_swing_base_pose(feet, leg, land, p_nom, crawl)
        if not support_ok:
            return SetResult(False, f"{name}: CoM outside the support triangle", feet, poses)
        poses.append((p_b, R_b))
        reason = _fall_reason(geometry, p_b, R_b, model)
        if reason:
            return SetResult(False, f"{name}: fall-equivalent ({reason})", feet, poses)
        for i in range(4):
            p = land if i == leg else feet[i]
            if not is_reachable(R_b.T @ (p - p_b), i, model):
                return SetResult(False, f"{name}: {LEG_NAMES[i]} out of reach", feet, poses)
        feet[leg] = land
    return SetResult(True, "", feet, poses)


def _fall_reason(geometry, p_b: np.ndarray, R_b: np.ndarray, model: RobotModel) -> str:
    roll, pitch, _ = matrix_to_rpy(R_b)
    if max(abs(roll), abs(pitch)) > model.fall_max_tilt_rad:
        return f"tilt {max(abs(roll), abs(pitch)):.2f} rad"
    clearance = float(p_b[2]) - float(geometry.height_at(p_b[0], p_b[1]))
    if clearance < model.fall_min_base_height_m:
        return f"base {clearance:.3f} m above the terrain"
    return ""
