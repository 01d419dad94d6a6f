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

from dataclasses import dataclass

import numpy as np

from gail_footstep.expert.planner import ExpertConfig
from gail_footstep.gait.crawl import CrawlConfig, base_pose_for_footholds, pre_swing_base_pose
from sim_bridge.robot.kinematics import is_reachable, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel
from gail_footstep.learning.map_profile import map_row_profile, profile_edges
from gail_footstep.learning.stance_guard import StanceGuardConfig, guard_footholds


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


@dataclass(frozen=True)
class TargetHeightConfig:
    """How a learned target's z is set from the robot's own map (lift_to_map_surface).

    The step controller accepts a target whose sphere bottom lies at most riser_tolerance_m (1 cm)
    below the surface (else "inside a riser": the foot is kept) and up to touchdown_search_depth_m
    (8 cm) above it (the foot searches down to the contact), so the window is [-1 cm, +8 cm]
    around the true surface: errs high, never low."""

    known_margin_m: float = 0.01
    """Where the map cell under the target is known: z = h_map + r + this (map noise stays inside
    the window) [m]."""
    unknown_bias_m: float = 0.03
    """Where it is unknown (the start flat is never under the scan line; occlusions) or
    unreliable (below): z = z_policy + this, near the window's centre (+3.5 cm) [m]."""
    hold_behind_m: float = 0.4
    """Unknown cell: use the nearest known height behind it (map or stance foot) within this; 0 =
    off. The start flat is never mapped and there the learned z was off by up to 12 cm for hind
    feet next to the first riser; 'the floor continues' is right there [m]."""
    shadow_ahead_m: float = 0.3
    """Unknown cell with a lower known cell within this ahead of it (the laser's shadow beyond a
    downward edge): z from that lower cell. 0 = off (the policy's z + unknown_bias there); with it
    off the fast env refused most descents of worlds/test.yaml as "foothold above the surface by
    0.08-0.17 m (beyond the touchdown search)" [m]."""
    max_disagreement_m: float = float("inf")
    """A known cell whose surface (h_map + r) differs from z_policy by more than this is taken as
    unreliable and the policy's z used (cells next to a riser carry the riser face's returns). Off
    (inf) by default: at 0.06 m the BC policies went fewer sets on worlds/test.yaml in the fast env
    (mean 4.75 vs 6.1), the policy's z being the worse of the two where they disagree [m]."""

    def __post_init__(self) -> None:
        for name in ("known_margin_m", "unknown_bias_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 0.08):
                raise ValueError(f"{name}: must be in [0, 0.08] m, got {v}")
        if not (np.isfinite(self.shadow_ahead_m) and 0.0 <= self.shadow_ahead_m <= 1.0):
            raise ValueError(f"shadow_ahead_m: must be in [0, 1] m, got {self.shadow_ahead_m}")
        if not self.max_disagreement_m > 0.0:
            raise ValueError(f"max_disagreement_m: must be > 0 (inf: always the map), got {self.max_disagreement_m}")


def lift_to_map_surface(p_odom_targets: np.ndarray, map_elevation: np.ndarray, map_centre_xy, resolution_m: float = 0.02,
                        model: RobotModel = ANYMAL_B, config: TargetHeightConfig = TargetHeightConfig(),
                        p_odom_feet: np.ndarray | None = None) -> np.ndarray:
    """Targets (4, 3) with z from the robot's map (TargetHeightConfig): where the map cell under
    (x, y) is known and |h_map + r - z| <= max_disagreement, z' = h_map(x, y) + r + known_margin;
    else, with feet given and a known height behind the target within hold_behind_m (a map cell or
    a stance foot), z' = that height + r + known_margin; else z' = z + unknown_bias. A
    learned z a centimetre low would otherwise be refused as "inside a riser" by the controller;
    the map is the robot's own sensing, not privileged geometry."""
    t = np.asarray(p_odom_targets, dtype=float).copy()
    E = np.asarray(map_elevation, dtype=float)
    n = E.shape[0]
    x_min = float(map_centre_xy[0]) - 0.5 * n * resolution_m
    y_min = float(map_centre_xy[1]) - 0.5 * n * resolution_m
    finite = np.isfinite(t).all(axis=1)
    r = np.floor((np.where(finite, t[:, 0], x_min) - x_min) / resolution_m).astype(int)
    c = np.floor((np.where(finite, t[:, 1], y_min) - y_min) / resolution_m).astype(int)
    inside = (r >= 0) & (r < n) & (c >= 0) & (c < n) & finite
    h = np.full(4, np.nan)
    h[inside] = E[r[inside], c[inside]]
    ok = np.isfinite(h)
    ok[ok] = np.abs(h[ok] + model.foot_radius_m - t[ok, 2]) <= config.max_disagreement_m
    t[ok, 2] = h[ok] + model.foot_radius_m + config.known_margin_m
    rest = ~ok & finite
    if p_odom_feet is not None and config.hold_behind_m > 0.0:
        # Unknown cell: the terrain is taken to continue from the nearest known height behind the
        # target (a map cell or a stance foot's contact) within hold_behind_m, when there is one.
        feet = np.asarray(p_odom_feet, dtype=float)
        for leg in np.nonzero(rest)[0]:
            hb = _height_behind(E, x_min, y_min, resolution_m, t[leg], feet, config.hold_behind_m, model.foot_radius_m,
                                config.shadow_ahead_m)
            if np.isfinite(hb):
                t[leg, 2] = hb + model.foot_radius_m + config.known_margin_m
                rest[leg] = False
    t[rest, 2] += config.unknown_bias_m
    return t


def _height_behind(E, x_min, y_min, res, target, feet, reach_m, foot_radius_m, shadow_ahead_m: float = 0.0) -> float:
    """The known height nearest behind target (3,) along its map row within reach_m: a map cell or
    a stance foot's contact (z - r) at most 0.2 m aside; in the shadow of a downward edge (a lower
    known cell within reach_m ahead) that lower cell's height when it lies within shadow_ahead_m,
    else NaN; NaN when nothing is known behind."""
    n = E.shape[0]
    c = int(np.floor((target[1] - y_min) / res))
    r1 = int(np.floor((target[0] - x_min) / res))
    r0 = max(int(np.floor((target[0] - reach_m - x_min) / res)), 0)
    best_x, best_h = -np.inf, np.nan
    if 0 <= c < n and r1 > r0:
        col = E[r0:min(r1, n), c]
        k = np.nonzero(np.isfinite(col))[0]
        if k.size:
            best_x, best_h = x_min + (r0 + k[-1] + 0.5) * res, float(col[k[-1]])
    for f in feet:
        if target[0] - reach_m <= f[0] <= target[0] and abs(f[1] - target[1]) < 0.2 and f[0] > best_x:
            best_x, best_h = float(f[0]), float(f[2]) - foot_radius_m
    # A lower known cell ahead (within reach_m) means the target is in the laser's shadow
    # beyond a downward edge: the floor does not continue there. The shadow lies below the ray
    # that grazed the edge, and on a staircase it is the near part of the tread whose far part is
    # that first visible lower cell (shadow ~ rise / tan(beam angle) ~ 0.2 m < a tread), so the
    # shadow takes that cell's height. Without such a cell: NaN (the caller uses the policy's z).
    if np.isfinite(best_h) and 0 <= c < n:
        ahead = E[max(r1, 0):min(r1 + int(reach_m / res) + 1, n), c]
        k = np.nonzero(np.isfinite(ahead))[0]
        if k.size and float(ahead[k[0]]) < best_h - 0.04:
            return float(ahead[k[0]]) if k[0] * res <= shadow_ahead_m else np.nan
    return best_h


@dataclass(frozen=True)
class EdgeAvoidConfig:
    """Map-based foothold refinement (avoid_map_edges): keep learned footholds off the step edges
    that the robot's own map shows (the report's footholds "extremely close to step edges").
    The feasibility check refuses foot centres < 4 cm from an edge (the sphere, r = 3.1 cm, would
    touch the riser or hang over the nosing); map edges are located to about one cell (2 cm)."""

    enabled: bool = True
    """Apply the refinement (off: the raw learned x, for ablations) [-]."""
    margin_m: float = 0.08
    """Least distance of a foot centre from a detected edge (4 cm check + 1 cell + noise + the
    riser's smear in the map). Fast env, a BC policy on the bags: 0.06 -> 0/12 test, 4/36 train
    traversed; 0.08 -> 3/12, 10/36; 0.10 -> 3/12, 4/36 [m]."""
    step_threshold_m: float = 0.04
    """Height jump between neighbouring map cells (along x) that marks an edge [m]."""
    window_m: float = 0.16
    """x is moved within +- this of the learned x [m]."""
    context_m: float = 0.25
    """Edges are looked for within window_m + margin_m + this of the x: a height jump is seen
    only between two known rows, and the lower one is often just the stance foot's contact
    behind the window (with 0 a target 3 cm past the first riser's edge on test.yaml up06 was
    left there: the foot at 0.27 m behind it was outside the search) [m]."""

    def __post_init__(self) -> None:
        for name in ("margin_m", "step_threshold_m", "window_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {v}")
        if not (np.isfinite(self.context_m) and self.context_m >= 0.0):
            raise ValueError(f"context_m: must be finite and >= 0, got {self.context_m}")
        if self.margin_m >= self.window_m:
            raise ValueError(f"margin_m: must be < window_m ({self.window_m}), got {self.margin_m}")


def map_edges_x(map_elevation: np.ndarray, map_centre_xy, x_m: float, y_m: float, half_width_m: float,
                step_threshold_m: float, resolution_m: float = 0.02, p_odom_feet: np.ndarray | None = None,
                foot_radius_m: float = ANYMAL_B.foot_radius_m) -> np.ndarray:
    """x [m] of the step edges within +- half_width_m of x_m seen in the map row through y_m
    (map_row_profile, then profile_edges); (K,) possibly empty."""
    x_rows, h = map_row_profile(map_elevation, map_centre_xy, x_m - half_width_m, x_m + half_width_m, y_m,
                                resolution_m, p_odom_feet, foot_radius_m)
    if h.size < 2:
        return np.zeros(0)
    return profile_edges(x_rows, h, step_threshold_m)


def _clear_of(edges: np.ndarray, x: float, margin_m: float) -> bool:
    """x is at least margin_m from every edge x in `edges` (none: True)."""
    return edges.size == 0 or float(np.min(np.abs(edges - x))) >= margin_m


def avoid_map_edges(p_odom_targets: np.ndarray, map_elevation: np.ndarray, map_centre_xy, resolution_m: float = 0.02,
                    config: EdgeAvoidConfig = EdgeAvoidConfig(), p_odom_feet: np.ndarray | None = None) -> np.ndarray:
    """Targets (4, 3) whose x lies closer than margin_m to an edge of the map (map_edges_x) moved
    to the nearest x (1 cm grid, within the window) at least margin_m from every detected edge;
    unchanged when no edge is near, when none such x exists, or when disabled. z is not changed
    (lift_to_map_surface after this sets it for the new x)."""
    t = np.asarray(p_odom_targets, dtype=float).copy()
    if not config.enabled:
        return t
    for leg in range(t.shape[0]):
        x, y = float(t[leg, 0]), float(t[leg, 1])
        if not (np.isfinite(x) and np.isfinite(y)):
            continue
        edges = map_edges_x(map_elevation, map_centre_xy, x, y, config.window_m + config.margin_m + config.context_m,
                            config.step_threshold_m, resolution_m, p_odom_feet)
        if _clear_of(edges, x, config.margin_m):
            continue
        shifts = np.arange(-config.window_m, config.window_m + 1e-9, 0.01)
        cand = x + shifts[np.argsort(np.round(np.abs(shifts), 9), kind="stable")]  # ties: backward first
        ok = np.min(np.abs(cand[:, None] - edges[None, :]), axis=1) >= config.margin_m - 1e-9  # float grid
        if ok.any():
            t[leg, 0] = cand[int(np.argmax(ok))]
    return t


def clamp_to_crawl_reach(p_odom_targets: np.ndarray, p_odom_feet: np.ndarray, crawl: CrawlConfig = CrawlConfig(),
                         model: RobotModel = ANYMAL_B, iters: int = 8, landing_drop_m: float = 0.01,
                         backoff: float = 0.15, edge_ok=None, edge_step: float = 0.05) -> np.ndarray:
    """Targets (4, 3) that the crawl can execute leg after leg: in crawl order, each leg's step is
    shortened (bisection on the fraction s of start -> target, `iters` halvings, then `backoff`
    less; s = 0 keeps the foot) until the pre-swing base pose (gait.crawl.pre_swing_base_pose: fitted to the footholds,
    shifted over the support triangle) exists and every foot, the three stance feet and the
    landing, is within reach from it (after the last leg, also from the next set's first pre-swing
    pose with that leg still standing). clamp_to_workspace checks the targets against the pose the
    set ends in; a set can pass that and still strand a stance foot at an intermediate pose (the
    fast env's "LH: RF out of reach"). edge_ok(leg, target) -> bool, when given, is asked of a
    shortened step: the fraction then goes down by edge_step more until it says yes (0 at worst),
    so that shortening does not put a foot back next to a mapped edge (refine_on_map passes the
    EdgeAvoidConfig margin test; a step shortened to 1-3 cm past an edge was the commonest
    failure of the DAgger policies in the fast env). Robot model and footholds only, nothing
    privileged."""
    feet = np.asarray(p_odom_feet, dtype=float).copy()
    out = np.asarray(p_odom_targets, dtype=float).copy()
    p_nom = nominal_foot_positions(model)

    def reachable_from_pre_swing(stance: np.ndarray, leg: int, land: np.ndarray) -> bool:
        p_b, R_b, support_ok = pre_swing_base_pose(stance, leg, land, p_nom, crawl)
        if not support_ok:
            return False
        # every foot in the base frame, R^T (p_foot - p_b), in scalars (3-vector numpy is slow)
        (px, py, pz), R = p_b.tolist(), R_b.tolist()
        for i, (fx, fy, fz) in enumerate(stance.tolist()):
            if i == leg:
                fx, fy, fz = land.tolist()
            dx, dy, dz = fx - px, fy - py, fz - pz
            v = [R[0][k] * dx + R[1][k] * dy + R[2][k] * dz for k in range(3)]
            if not is_reachable(v, i, model):
                return False
        return True

    def executable(leg: int, target: np.ndarray) -> bool:
        # The foot lands where the surface is, landing_drop_m (TargetHeightConfig.known_margin_m)
        # below a target lifted from a known map cell: check the pose it will really stand in.
        land = target - np.array([0.0, 0.0, landing_drop_m])
        if not reachable_from_pre_swing(feet, leg, land):
            return False
        if leg != crawl.order[-1]:
            return True
        # The set's last step must also leave a stance from which the next set's first leg can
        # shift the base (else that set starts with a stranded foot).
        after = feet.copy()
        after[leg] = land
        first = crawl.order[0]
        return reachable_from_pre_swing(after, first, after[first])

    for leg in crawl.order:
        start, t = feet[leg].copy(), out[leg].copy()
        if np.isfinite(t).all() and not executable(leg, t):
            lo, hi = 0.0, 1.0
            for _ in range(iters):
                mid = 0.5 * (lo + hi)
                if executable(leg, start + mid * (t - start)):
                    lo = mid
                else:
                    hi = mid
            # a step back from the boundary: the true landing height differs from the target's by
            # the map's noise, and at the boundary a centimetre decides
            lo = max(0.0, lo - backoff)
            while edge_ok is not None and lo > 0.0 and not edge_ok(leg, start + lo * (t - start)):
                lo = max(0.0, lo - edge_step)
            out[leg] = start + lo * (t - start)
        feet[leg] = out[leg] if np.isfinite(out[leg]).all() else start
    return out


def refine_on_map(p_odom_targets: np.ndarray, p_odom_feet: np.ndarray, map_elevation: np.ndarray, map_centre_xy,
                  resolution_m: float = 0.02, edge: EdgeAvoidConfig = EdgeAvoidConfig(),
                  height: TargetHeightConfig = TargetHeightConfig(), crawl_reach: bool = True,
                  guard: StanceGuardConfig = StanceGuardConfig(), stats: dict | None = None) -> np.ndarray:
    """The one post-processing of learned targets (4, 3), used by FootstepPolicy (the node, the
    physics env) and the fast env alike: avoid_map_edges (x off the mapped edges) ->
    clamp_to_workspace (reach, step length, NaN) -> lift_to_map_surface (z from the map at the
    final x) -> clamp_to_crawl_reach (every intermediate crawl pose keeps all feet in reach; z
    lifted again where a step was shortened, and kept margin_m off the mapped edges) ->
    stance_guard.guard_footholds (the expert's crawl replay and stance rules on a staircase fitted
    to the map; `guard`, its outcome counted in `stats`; a target it moved gets z from the map
    lift again, a foot it kept stays the foot). Everything here reads the robot's own map and
    model, nothing privileged."""
    t = avoid_map_edges(p_odom_targets, map_elevation, map_centre_xy, resolution_m, edge, p_odom_feet)
    t = clamp_to_workspace(t, p_odom_feet)
    t = lift_to_map_surface(t, map_elevation, map_centre_xy, resolution_m, config=height, p_odom_feet=p_odom_feet)
    if not crawl_reach:
        return t
    def edge_ok(leg: int, target: np.ndarray) -> bool:
        if not edge.enabled:
            return True
        e = map_edges_x(map_elevation, map_centre_xy, float(target[0]), float(target[1]),
                        edge.margin_m + edge.context_m, edge.step_threshold_m, resolution_m, p_odom_feet)
        return _clear_of(e, float(target[0]), edge.margin_m - 1e-9)

    shortened = clamp_to_crawl_reach(t, p_odom_feet, edge_ok=edge_ok)
    moved = np.any(np.abs(shortened - t) > 1e-9, axis=1)
    if moved.any():  # z again from the map at the shortened x
        lifted = lift_to_map_surface(shortened, map_elevation, map_centre_xy, resolution_m, config=height, p_odom_feet=p_odom_feet)
        shortened[moved] = lifted[moved]
    guarded = guard_footholds(shortened, p_odom_feet, map_elevation, map_centre_xy, resolution_m, guard,
                              height.known_margin_m, stats=stats)
    feet = np.asarray(p_odom_feet, dtype=float)
    moved = np.any(np.abs(guarded - shortened) > 1e-9, axis=1) & ~np.all(guarded == feet, axis=1)
    if moved.any():  # z from the map at the guard's x, as for every other target
        lifted = lift_to_map_surface(guarded, map_elevation, map_centre_xy, resolution_m, config=height, p_odom_feet=feet)
        guarded[moved] = lifted[moved]
    return guarded
