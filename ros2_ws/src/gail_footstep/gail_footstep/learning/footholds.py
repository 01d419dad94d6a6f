"""Action -> four foothold targets, and the clamp to the reachable workspace.

The policy's action is 8-D (x, z displacement per leg, odom frame: the report's action). The
lateral coordinate is not learned: every footstep consumer (fast env, physics env, policy node)
gets it from targets_from_action, which applies the scripted expert's steering rule
(gail_footstep.expert.planner, its ExpertConfig gains) without the expert's privileged width clip:
    y_ref = mean_i y_i,  dy = -clip(lateral_gain y_ref, +-max_lateral_step),
    yaw' = yaw - clip(yaw_gain yaw, +-max_yaw_step),
    y_i' = y_ref + dy + (R(yaw') p_nom_i)_y.
Arrays: feet / targets (4, 3) in `odom`, leg order LF RF LH RH, foot-sphere centres, metres.
"""

from __future__ import annotations

import numpy as np

from gail_footstep.expert.planner import ExpertConfig
from gail_footstep.gait.crawl import CrawlConfig, base_pose_for_footholds
from sim_bridge.robot.kinematics import is_reachable, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel


def lateral_targets(p_odom_feet: np.ndarray, yaw_rad: float, expert: ExpertConfig = ExpertConfig(),
                    model: RobotModel = ANYMAL_B) -> np.ndarray:
    """(4,) target y per leg by the expert's steering rule (module doc)."""
    feet = np.asarray(p_odom_feet, dtype=float)
    y_ref = float(np.mean(feet[:, 1]))
    dy = -float(np.clip(expert.lateral_gain * y_ref, -expert.max_lateral_step_m, expert.max_lateral_step_m))
    yaw_next = yaw_rad - float(np.clip(expert.yaw_gain * yaw_rad, -expert.max_yaw_step_rad, expert.max_yaw_step_rad))
    nom = nominal_foot_positions(model)[:, :2]
    # (R(yaw') p)_y = sin(yaw') p_x + cos(yaw') p_y
    return y_ref + dy + np.sin(yaw_next) * nom[:, 0] + np.cos(yaw_next) * nom[:, 1]


def targets_from_action(action: np.ndarray, p_odom_feet: np.ndarray, yaw_rad: float,
                        expert: ExpertConfig = ExpertConfig(), model: RobotModel = ANYMAL_B) -> np.ndarray:
    """(4, 3) targets: x, z = feet + action (per leg), y from lateral_targets."""
    a = np.asarray(action, dtype=float).reshape(4, 2)
    t = np.asarray(p_odom_feet, dtype=float).copy()
    t[:, 0] += a[:, 0]
    t[:, 2] += a[:, 1]
    t[:, 1] = lateral_targets(p_odom_feet, yaw_rad, expert, model)
    return t


def clamp_to_workspace(p_odom_targets: np.ndarray, p_odom_feet: np.ndarray, crawl: CrawlConfig = CrawlConfig(),
                       model: RobotModel = ANYMAL_B, max_step_m: float = 0.45, iters: int = 10) -> np.ndarray:
    """Targets (4, 3) pulled into the reachable workspace: NaN -> the current foot; steps longer
    than max_step_m shortened; then each target that the leg cannot reach from the base pose fitted
    to the targets (gait.crawl.base_pose_for_footholds, the pose the crawl ends in) is moved along
    the segment toward the foot's current position to the farthest reachable point (bisection on
    the fraction; the current foot when none is reachable)."""
    feet = np.asarray(p_odom_feet, dtype=float)
    t = np.asarray(p_odom_targets, dtype=float).copy()
    bad = ~np.isfinite(t).all(axis=1)
    t[bad] = feet[bad]
    step = t - feet
    length = np.linalg.norm(step, axis=1)
    long_ = length > max_step_m
    t[long_] = feet[long_] + step[long_] * (max_step_m / length[long_])[:, None]
    p_nom = nominal_foot_positions(model)
    p_b, R_b = base_pose_for_footholds(t, p_nom, crawl)
    out = t.copy()
    for leg in range(4):
        if is_reachable(R_b.T @ (t[leg] - p_b), leg, model):
            continue
        lo, hi = 0.0, 1.0  # fraction of feet -> target that is reachable
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            if is_reachable(R_b.T @ (feet[leg] + mid * (t[leg] - feet[leg]) - p_b), leg, model):
                lo = mid
            else:
                hi = mid
        out[leg] = feet[leg] + lo * (t[leg] - feet[leg])
    return out


def lift_to_map_surface(p_odom_targets: np.ndarray, map_elevation: np.ndarray, map_centre_xy, resolution_m: float = 0.02,
                        model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Targets (4, 3) with z raised to at least the mapped surface + foot radius where the map cell
    under (x, y) is known: z' = max(z, h_map(x, y) + r). A learned z a centimetre low would
    otherwise be refused as "inside a riser" by the controller (riser tolerance 1 cm); the map is
    the robot's own sensing, not privileged geometry."""
    t = np.asarray(p_odom_targets, dtype=float).copy()
    E = np.asarray(map_elevation, dtype=float)
    n = E.shape[0]
    x_min = float(map_centre_xy[0]) - 0.5 * n * resolution_m
    y_min = float(map_centre_xy[1]) - 0.5 * n * resolution_m
    r = np.floor((t[:, 0] - x_min) / resolution_m).astype(int)
    c = np.floor((t[:, 1] - y_min) / resolution_m).astype(int)
    inside = (r >= 0) & (r < n) & (c >= 0) & (c < n) & np.isfinite(t).all(axis=1)
    h = np.full(4, np.nan)
    h[inside] = E[r[inside], c[inside]]
    ok = np.isfinite(h)
    t[ok, 2] = np.maximum(t[ok, 2], h[ok] + model.foot_radius_m)
    return t
