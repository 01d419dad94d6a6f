"""The whole-body CoM of the robot from its joint angles or its feet (base frame), as floats.

gait/crawl.py keeps this point over the support triangle; the controller checks it before a leg
lifts. Scalar code on Python floats: on 3-vectors numpy's per-call overhead is most of the cost.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

# The scalar kinematics API: the IK core, its per-model constants and their cache.
from sim_bridge.robot.kinematics import by_model, ik_constants, ik_leg_xyz
from sim_bridge.robot.model import ANYMAL_B, LEG_SIGN_X, LEG_SIGN_Y, RobotModel


def _rows(a) -> list:
    """An (N, 3) array-like as a list of rows of floats."""
    return np.asarray(a, dtype=float).tolist()


class _ComConstants(NamedTuple):
    """Per-model constants of com_base_from_q, as floats."""

    acc0: tuple[float, float, float]
    """m_base c_base + m_laser p_laser."""
    total_kg: float
    hip_kg: float
    thigh_kg: float
    shank_kg: float
    legs: tuple
    """Per leg (r0, r1, r2, c_hip, c_thigh, c_shank), the link CoMs flipped for that leg."""
    q_nominal: tuple[float, ...]


@by_model
def _com_constants(model: RobotModel) -> _ComConstants:
    """Cached per model (kinematics.by_model)."""
    acc0 = model.base_mass_kg * np.asarray(model.base_com_m) + model.laser_mass_kg * np.asarray(model.laser_mount_xyz_m)
    total = model.base_mass_kg + model.laser_mass_kg
    legs = []
    for leg in range(4):
        r0, r1, r2, _ = model.leg_vectors(leg)
        flip = np.array([LEG_SIGN_X[leg], LEG_SIGN_Y[leg], 1.0])
        legs.append(
            tuple(
                tuple(v.tolist())
                for v in (
                    r0,
                    r1,
                    r2,
                    np.asarray(model.hip_com_m) * flip,
                    np.asarray(model.thigh_com_m) * flip,
                    np.asarray(model.shank_com_m) * flip,
                )
            )
        )
        total += model.hip_mass_kg + model.thigh_mass_kg + model.shank_mass_kg
    return _ComConstants(tuple(acc0.tolist()), total, model.hip_mass_kg, model.thigh_mass_kg, model.shank_mass_kg,
                         tuple(legs), tuple(model.nominal_joint_positions().tolist()))


def _com_base_from_q(q, consts: _ComConstants) -> tuple[float, float, float]:
    """com_base_from_q on 12 floats. Ry(a) v = (c v_x + s v_z, v_y, -s v_x + c v_z) and
    Rx(a) v = (v_x, c v_y - s v_z, s v_y + c v_z), applied along the chain (innermost first)."""
    ax, ay, az = consts.acc0
    m_h, m_t, m_s = consts.hip_kg, consts.thigh_kg, consts.shank_kg
    for leg, ((r0x, r0y, r0z), (r1x, r1y, r1z), (r2x, r2y, r2z), (hx, hy, hz), (tx, ty, tz), (sx, sy, sz)) in enumerate(
        consts.legs
    ):
        c0, s0 = math.cos(q[3 * leg]), math.sin(q[3 * leg])
        c1, s1 = math.cos(q[3 * leg + 1]), math.sin(q[3 * leg + 1])
        c2, s2 = math.cos(q[3 * leg + 2]), math.sin(q[3 * leg + 2])
        # thigh: r1 + Ry(q1) c_t (HAA frame)
        tx1, ty1, tz1 = r1x + (c1 * tx + s1 * tz), r1y + ty, r1z + (-s1 * tx + c1 * tz)
        # shank: r1 + Ry(q1) (r2 + Ry(q2) c_s) (HAA frame)
        bx, by, bz = r2x + (c2 * sx + s2 * sz), r2y + sy, r2z + (-s2 * sx + c2 * sz)
        sx1, sy1, sz1 = r1x + (c1 * bx + s1 * bz), r1y + by, r1z + (-s1 * bx + c1 * bz)
        # r0 + Rx(q0) (.) for hip, thigh, shank, each weighted by its mass
        ax = ax + m_h * (r0x + hx) + m_t * (r0x + tx1) + m_s * (r0x + sx1)
        ay = (ay + m_h * (r0y + (c0 * hy - s0 * hz)) + m_t * (r0y + (c0 * ty1 - s0 * tz1))
              + m_s * (r0y + (c0 * sy1 - s0 * sz1)))
        az = (az + m_h * (r0z + (s0 * hy + c0 * hz)) + m_t * (r0z + (s0 * ty1 + c0 * tz1))
              + m_s * (r0z + (s0 * sy1 + c0 * sz1)))
    total = consts.total_kg
    return ax / total, ay / total, az / total


def com_base_from_q(q: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Whole-body CoM (3,) in the base frame for joint angles q (12,): base (+ laser payload) and
    every leg's hip, thigh and shank+foot masses at their CoMs. The link CoMs (model.*_com_m, given
    for the left-front leg at q = 0 relative to the link's parent joint) flip x for hind and y for
    right legs like the leg vectors; chain (as fk_leg):
        c_hip = r0 + Rx(q0) c_h,  c_thigh = r0 + Rx(q0) (r1 + Ry(q1) c_t),
        c_shank = r0 + Rx(q0) (r1 + Ry(q1) (r2 + Ry(q2) c_s)).
    On a 0.5 rad-pitched stair stance the legs (45 % of the mass) pull the CoM ~5 cm behind the
    base origin, enough to tip the robot over a diagonal when a hind leg lifts."""
    return np.array(_com_base_from_q(np.asarray(q, dtype=float).tolist(), _com_constants(model)))


def _com_base_from_feet(pf: list, model: RobotModel) -> tuple[float, float, float]:
    """com_base_from_feet on four (x, y, z) rows (base frame)."""
    consts, ik = _com_constants(model), ik_constants(model)
    q = list(consts.q_nominal)
    for leg in range(4):
        x, y, z = pf[leg]
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            q_haa, q_hfe, q_kfe, reason = ik_leg_xyz(x, y, z, ik[leg])
            if not reason:
                q[3 * leg : 3 * leg + 3] = q_haa, q_hfe, q_kfe
    return _com_base_from_q(q, consts)


def com_base_from_feet(p_base_feet: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Whole-body CoM (3,) in the base frame with the feet at p_base_feet (4, 3) (IK; a leg whose
    foot is out of reach keeps its nominal angles)."""
    return np.array(_com_base_from_feet(_rows(p_base_feet), model))


def _com_offset_xy(p: list, R: tuple, feet: list, model: RobotModel) -> tuple[float, float]:
    """(R c_base)_xy for the whole-body CoM c_base with the legs at feet (world rows): the feet in
    the base frame are R^T (p_foot - p)."""
    px, py, pz = p
    (R00, R01, R02), (R10, R11, R12), (R20, R21, R22) = R
    pf = []
    for fx, fy, fz in feet[:4]:
        dx, dy, dz = fx - px, fy - py, fz - pz
        pf.append((dx * R00 + dy * R10 + dz * R20, dx * R01 + dy * R11 + dz * R21, dx * R02 + dy * R12 + dz * R22))
    cx, cy, cz = _com_base_from_feet(pf, model)
    return R00 * cx + R01 * cy + R02 * cz, R10 * cx + R11 * cy + R12 * cz
