"""Shank clearance: does a leg's shank (knee -> foot centre) stay above the terrain?

The "X" knees point toward the body centre, so a hind shank leans forward from its foot and a
front shank backward. On stairs a hind foot close to the riser ahead (or a front foot close to the
riser behind, going down) rests its shank on the nosing and carries no load: the step is lost.

Knee position (same chain as sim_bridge.robot.kinematics.fk_leg, one link shorter):
    p_base_knee = r0 + Rx(q_haa) (r1 + Ry(q_hfe) r2).
"""

from __future__ import annotations

import functools

import numpy as np

from sim_bridge.robot.kinematics import ik_leg
from sim_bridge.robot.model import ANYMAL_B, RobotModel


def knee_position_base(q_leg: np.ndarray, leg: int, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """KFE joint position (3,) in the base frame for leg joint angles q_leg (3,)."""
    r0, r1, r2, _ = model.leg_vectors(leg)
    c1, s1 = np.cos(q_leg[0]), np.sin(q_leg[0])
    c2, s2 = np.cos(q_leg[1]), np.sin(q_leg[1])
    b = r1 + np.array([c2 * r2[0] + s2 * r2[2], r2[1], -s2 * r2[0] + c2 * r2[2]])
    return r0 + np.array([b[0], c1 * b[1] - s1 * b[2], s1 * b[1] + c1 * b[2]])


def shank_clearance_m(
    p_world_foot: np.ndarray,
    leg: int,
    p_world_base: np.ndarray,
    R_world_base: np.ndarray,
    height_fn,
    model: RobotModel = ANYMAL_B,
    skip_near_foot_m: float = 0.08,
    samples: int = 12,
) -> float:
    """Smallest height of the shank axis above the terrain (minus the shank radius 0.015 m) along
    knee -> foot, ignoring the last skip_near_foot_m at the foot; -inf when the foot is out of
    reach from this base pose."""
    p_base_foot = R_world_base.T @ (np.asarray(p_world_foot, dtype=float) - p_world_base)
    res = ik_leg(p_base_foot, leg, model)
    if not res.ok:
        return -np.inf
    knee = p_world_base + R_world_base @ knee_position_base(res.q, leg, model)
    foot = np.asarray(p_world_foot, dtype=float)
    length = float(np.linalg.norm(knee - foot))
    s = _unit_samples(min(skip_near_foot_m / max(length, 1e-6), 1.0), samples)
    pts = foot + s[:, None] * (knee - foot)
    h = np.asarray(height_fn(pts[:, 0], pts[:, 1]), dtype=float)
    return float(np.min(pts[:, 2] - h)) - 0.015


@functools.lru_cache(maxsize=8)
def _arange(samples: int) -> np.ndarray:
    ar = np.arange(samples, dtype=float)
    ar.flags.writeable = False
    return ar


def _unit_samples(start: float, samples: int) -> np.ndarray:
    """np.linspace(start, 1.0, samples), bit for bit (the same operations: arange * step + start,
    the last set to 1.0), without its overhead: shank_clearance_m runs ~10^5 times a set search."""
    if samples < 2:
        return np.linspace(start, 1.0, samples)
    ar = _arange(samples)
    delta = 1.0 - start
    step = delta / (samples - 1)
    y = ar / (samples - 1) * delta if step == 0.0 else ar * step  # linspace's denormal branch
    y += start
    y[-1] = 1.0
    return y
