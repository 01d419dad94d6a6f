"""Action -> four foothold targets: the decoding of the policy's output, and nothing more.

The policy's action is 8-D (x, z displacement per leg, odom frame: the report's action).
decode_action turns it into the targets the controller executes, the same way for every footstep
consumer (fast env, physics env, policy node):
- x = foot x + the action's dx; a leg whose |dx| < keep_dx_m keeps its foot (the target is the
  foot itself: the controller does not swing it);
- y is not learned: the crawl's steering rule (gait.steering, the expert's gains), without the
  expert's privileged width clip, y_i' = y' + (R(yaw') p_nom_i)_y;
- z = the robot's own map at (x, y) (lift_to_map_surface): the controller accepts a target only in
  a window of [-1, +8] cm around the true surface, and the map knows the surface better than a
  regressed dz where it has seen it; the policy's z stands where the map does not know.
No foothold is moved in x, none is checked: that is the safety layer's job (learning.safety),
which an evaluation reports apart.
Arrays: feet / targets (4, 3) in `odom`, leg order LF RF LH RH, foot-sphere centres, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.gait.steering import SteeringConfig, steering_reference
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel

KEEP_DX_M = 0.005
"""A leg whose action moves it less than this in x keeps its foot [m] (the bins' keep bin is 0)."""


def lateral_targets(p_odom_feet: np.ndarray, yaw_rad: float, steering: SteeringConfig = SteeringConfig(),
                    model: RobotModel = ANYMAL_B) -> np.ndarray:
    """(4,) target y per leg by the steering rule (module doc)."""
    y_next, yaw_next = steering_reference(p_odom_feet, yaw_rad, steering)
    nom = nominal_foot_positions(model)[:, :2]
    # (R(yaw') p)_y = sin(yaw') p_x + cos(yaw') p_y
    return y_next + np.sin(yaw_next) * nom[:, 0] + np.cos(yaw_next) * nom[:, 1]


def targets_from_action(action: np.ndarray, p_odom_feet: np.ndarray, yaw_rad: float,
                        steering: SteeringConfig = SteeringConfig(), model: RobotModel = ANYMAL_B) -> np.ndarray:
    """(4, 3) targets: x, z = feet + action (per leg), y from lateral_targets."""
    a = np.asarray(action, dtype=float).reshape(4, 2)
    t = np.asarray(p_odom_feet, dtype=float).copy()
    t[:, 0] += a[:, 0]
    t[:, 2] += a[:, 1]
    t[:, 1] = lateral_targets(p_odom_feet, yaw_rad, steering, model)
    return t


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
    off. The start flat is never mapped and there a learned z can be several cm off for hind
    feet next to the first riser; 'the floor continues' is right there [m]."""
    shadow_ahead_m: float = 0.3
    """Unknown cell with a lower known cell within this ahead of it (the laser's shadow beyond a
    downward edge): z from that lower cell. 0 = off (the policy's z + unknown_bias there); off,
    a target beyond a downward edge lies 0.08-0.17 m above the surface, beyond the touchdown
    search, and the fast env refuses most descents as "foothold above the surface" [m]."""
    max_disagreement_m: float = float("inf")
    """A known cell whose surface (h_map + r) differs from z_policy by more than this is taken as
    unreliable and the policy's z used (cells next to a riser carry the riser face's returns). Off
    (inf) by default: where the two disagree the policy's z is the worse of the two, and with a
    finite bound (0.06 m) the BC policies go fewer sets in the fast env [m]."""

    def __post_init__(self) -> None:
        for name in ("known_margin_m", "unknown_bias_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 0.08):
                raise ValueError(f"{name}: must be in [0, 0.08] m, got {v}")
        if not (np.isfinite(self.shadow_ahead_m) and 0.0 <= self.shadow_ahead_m <= 1.0):
            raise ValueError(f"shadow_ahead_m: must be in [0, 1] m, got {self.shadow_ahead_m}")
        if not self.max_disagreement_m > 0.0:
            raise ValueError(f"max_disagreement_m: must be > 0 (inf: always the map), got {self.max_disagreement_m}")


def lift_to_map_surface(
    p_odom_targets: np.ndarray,
    map_elevation: np.ndarray,
    map_centre_xy,
    resolution_m: float = 0.02,
    model: RobotModel = ANYMAL_B,
    config: TargetHeightConfig = TargetHeightConfig(),
    p_odom_feet: np.ndarray | None = None,
) -> np.ndarray:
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


def decode_action(action: np.ndarray, p_odom_feet: np.ndarray, yaw_rad: float, map_elevation: np.ndarray,
                  map_centre_xy, resolution_m: float = 0.02, height: TargetHeightConfig = TargetHeightConfig(),
                  steering: SteeringConfig = SteeringConfig(), model: RobotModel = ANYMAL_B) -> np.ndarray:
    """The targets (4, 3) of one action (8,) (module doc): targets_from_action, z from the map
    (lift_to_map_surface), a leg with |dx| < KEEP_DX_M kept; a non-finite action keeps every foot."""
    feet = np.asarray(p_odom_feet, dtype=float)
    a = np.asarray(action, dtype=float).reshape(4, 2)
    if not np.isfinite(a).all():
        return feet.copy()
    t = lift_to_map_surface(targets_from_action(a, feet, yaw_rad, steering, model), map_elevation, map_centre_xy,
                            resolution_m, model, height, p_odom_feet=feet)
    keep = np.abs(a[:, 0]) < KEEP_DX_M
    t[keep] = feet[keep]
    return np.where(np.isfinite(t), t, feet)
