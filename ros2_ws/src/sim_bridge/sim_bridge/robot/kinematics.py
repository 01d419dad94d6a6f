"""Forward and closed-form inverse kinematics of the four RRR legs (HAA, HFE, KFE), base frame.

Every dimension comes from `model` (sim_bridge.robot.model); the foot point is the centre of the
foot sphere (model.leg_vectors()), not the contact point (that is model.foot_radius_m lower).

Forward kinematics. With the zero-configuration vectors of one leg (model.leg_vectors(leg))
    r0 = base -> HAA,  r1 = HAA -> HFE,  r2 = HFE -> KFE,  r3 = KFE -> foot centre
and the axes HAA = +x, HFE = +y, KFE = +y (every joint frame is parallel to the base at q = 0):

    p_base_foot = r0 + Rx(q_haa) (r1 + Ry(q_hfe) (r2 + Ry(q_kfe) r3)).

Inverse kinematics (closed form), derivation:
1. Lateral offset. Rotations about y leave y components alone, so in the HAA-rotated frame
   u := Rx(q_haa)^T (p - r0) has u_y = r1y + r2y + r3y =: d whatever q_hfe and q_kfe are.
   With (py, pz) the y-z part of p - r0, rho = |(py, pz)| and phi = atan2(pz, py):
       u_y = cos(q_haa) py + sin(q_haa) pz = rho cos(q_haa - phi) = d
   so q_haa = phi +- acos(d / rho) (needs rho >= |d|), and then
       u_z = -sin(q_haa) py + cos(q_haa) pz = rho sin(phi - q_haa) = -+ sqrt(rho^2 - d^2).
   The "+" branch puts the foot below the HAA axis (u_z < 0): the standing leg. It is tried
   first; the "-" branch (foot above the axis, leg folded up) only if the first breaks a limit.
2. Planar 2-link problem in the sagittal (x-z) plane of the rotated frame. Write a vector's x-z
   part as the complex number w = x + i z; then Ry(q) acts as multiplication by exp(-i q). With
   w1, w2, w3 the x-z parts of r1, r2, r3 and w_u that of u:
       w_u - w1 = exp(-i q_hfe) (w2 + exp(-i q_kfe) w3).
   The thigh w2 = L1 exp(i a2) and the shank w3 = L2 exp(i a3) (its forward offset makes a3 differ
   from a2 by the fixed angle beta = a3 - a2, about +0.30 rad front, -0.30 rad hind). Taking
   squared moduli (law of cosines):
       |w_u - w1|^2 = L1^2 + L2^2 + 2 L1 L2 cos(q_kfe - beta)
   so q_kfe = beta + knee_sign * acos(C), C = (|w_u - w1|^2 - L1^2 - L2^2) / (2 L1 L2).
   knee_sign (model.knee_sign) selects the "X" configuration: knees pointing toward the body
   centre, front KFE < 0 and hind KFE > 0. Then with V = w2 + exp(-i q_kfe) w3 known,
       q_hfe = arg(V) - arg(w_u - w1).
3. Reachability. |KFE| in model.kfe_range_rad maps monotonically onto a range of HFE->foot
   distances |w_u - w1| (leg_length_range_m), so "out of reach" means: lateral offset impossible
   (rho < |d|) or HFE->foot distance outside that range; "joint limit" means reachable, but HAA or
   HFE outside model.joint_limits() on both HAA branches.
"""

from __future__ import annotations

import math
from functools import lru_cache, wraps
from typing import NamedTuple

import numpy as np

from sim_bridge.robot.model import ANYMAL_B, NUM_JOINTS, NUM_LEGS, RobotModel

__all__ = [
    "IKResult",
    "fk_leg",
    "fk_all",
    "ik_leg",
    "ik_all",
    "is_reachable",
    "leg_length_range_m",
    "nominal_foot_positions",
]

_LIMIT_TOL_RAD = 1e-9
"""Slack on joint limits so that FK(q at a limit) round-trips through IK."""
_LENGTH_TOL_M = 1e-9
"""Slack on the leg-length range, for the same reason."""


class IKResult(NamedTuple):
    """Result of ik_leg.

    q: (3,) joint angles HAA, HFE, KFE (rad). NaN when no solution exists ('out of reach',
       'nan input'); the limit-violating solution when reason is 'joint limit'.
    ok: True when q reaches the point within every joint limit.
    reason: '' when ok, else 'out of reach', 'joint limit' or 'nan input'.
    """

    q: np.ndarray
    ok: bool
    reason: str


def _ry_xz(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and z of Ry(q) v for a constant vector v (3,): (c vx + s vz, -s vx + c vz)."""
    c, s = np.cos(q), np.sin(q)
    return c * v[0] + s * v[2], -s * v[0] + c * v[2]


def fk_leg(q_leg: np.ndarray, leg: int, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Foot-sphere centre in the base frame, p_base_foot (..., 3), of leg 0..3 (LF RF LH RH).

    q_leg: (..., 3) HAA, HFE, KFE (rad); any leading batch shape.
    """
    q = np.asarray(q_leg, dtype=float)
    r0, r1, r2, r3 = model.leg_vectors(leg)
    # a = r2 + Ry(q_kfe) r3 (y unchanged by rotations about y)
    ax, az = _ry_xz(q[..., 2], r3)
    ax, az = ax + r2[0], az + r2[2]
    # b = r1 + Ry(q_hfe) a
    c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    bx = r1[0] + c2 * ax + s2 * az
    bz = r1[2] - s2 * ax + c2 * az
    by = r1[1] + r2[1] + r3[1]
    # p = r0 + Rx(q_haa) b
    c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
    return np.stack([r0[0] + bx, r0[1] + c1 * by - s1 * bz, r0[2] + s1 * by + c1 * bz], axis=-1)


def fk_all(q: np.ndarray, model: RobotModel = ANYMAL_B) -> np.ndarray:
    """All four feet, (..., 4, 3) in LF RF LH RH order, from q (..., 12) in JOINT_NAMES order."""
    q = np.asarray(q, dtype=float)
    return np.stack([fk_leg(q[..., 3 * leg : 3 * leg + 3], leg, model) for leg in range(NUM_LEGS)], axis=-2)


def _planar_links(leg: int, model: RobotModel) -> tuple[complex, complex, complex, float]:
    """(w1, w2, w3, d): x + i z parts of r1, r2, r3 and the lateral offset d = r1y + r2y + r3y."""
    _, r1, r2, r3 = model.leg_vectors(leg)
    return complex(r1[0], r1[2]), complex(r2[0], r2[2]), complex(r3[0], r3[2]), float(r1[1] + r2[1] + r3[1])


def _kfe_range_signed(leg: int, model: RobotModel) -> tuple[float, float]:
    lo, hi = model.joint_limits()
    return float(lo[3 * leg + 2]), float(hi[3 * leg + 2])


def leg_length_range_m(leg: int, model: RobotModel = ANYMAL_B) -> tuple[float, float]:
    """(min, max) HFE -> foot-centre distance in the sagittal plane allowed by the KFE limits (m).

    |w_u - w1|^2 = L1^2 + L2^2 + 2 L1 L2 cos(q_kfe - beta) is monotonic in q_kfe over the limits as
    long as q_kfe - beta keeps one sign and stays within (-pi, pi), which is checked here.
    """
    _, w2, w3, _ = _planar_links(leg, model)
    beta = np.angle(w3) - np.angle(w2)
    lo, hi = _kfe_range_signed(leg, model)
    k = model.knee_sign(leg)
    if not (0.0 < k * (lo - beta) < np.pi and 0.0 < k * (hi - beta) < np.pi):
        raise ValueError(f"kfe_range_rad: KFE limits of leg {leg} cross the straight-leg angle {beta:.3f} rad")
    lengths = [abs(w2 + np.exp(-1j * q) * w3) for q in (lo, hi)]
    return min(lengths), max(lengths)


class _LegIK(NamedTuple):
    """Per-leg constants of the closed form (see the module docstring), as Python floats: the IK
    runs on scalars (numpy's per-call overhead on 3-vectors was most of its cost)."""

    r0: tuple[float, float, float]
    w1: complex
    w2: complex
    w3: complex
    d: float
    beta: float
    min_len: float
    max_len: float
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    L1: float
    """|w2|, thigh length in the sagittal plane."""
    L2: float
    """|w3|, shank length in the sagittal plane."""
    k: float
    """model.knee_sign(leg)."""


@lru_cache(maxsize=64)
def _leg_ik_constants(leg: int, model: RobotModel) -> _LegIK:
    """Cached per (leg, model); RobotModel is a frozen, hashable dataclass."""
    w1, w2, w3, d = _planar_links(leg, model)
    lo, hi = model.joint_limits()
    sl = slice(3 * leg, 3 * leg + 3)
    r0 = model.leg_vectors(leg)[0]
    return _LegIK(tuple(r0.tolist()), w1, w2, w3, d, float(np.angle(w3) - np.angle(w2)),
                  *leg_length_range_m(leg, model), tuple((lo[sl] - _LIMIT_TOL_RAD).tolist()),
                  tuple((hi[sl] + _LIMIT_TOL_RAD).tolist()), abs(w2), abs(w3), model.knee_sign(leg))


def by_model(fn):
    """Memoise fn(model) on the model's identity first, then (lru_cache) on its value. RobotModel
    is a frozen, hashable dataclass, but hashing its ~40 fields takes ~2.5 us, more than the
    scalar IK; the stored reference keeps id(model) from being reused while it is cached."""
    by_value = lru_cache(maxsize=16)(fn)
    by_id: dict[int, tuple] = {}

    @wraps(fn)
    def get(model):
        hit = by_id.get(id(model))
        if hit is None or hit[0] is not model:
            if len(by_id) >= 64:
                by_id.clear()
            hit = by_id[id(model)] = (model, by_value(model))
        return hit[1]

    return get


@by_model
def ik_constants(model: RobotModel) -> tuple[_LegIK, ...]:
    """_leg_ik_constants of the four legs."""
    return tuple(_leg_ik_constants(leg, model) for leg in range(NUM_LEGS))


def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) on floats by libm's hypot (abs of a complex calls it, as np.hypot does, so
    the result is np.hypot's bit for bit, without numpy's per-call overhead)."""
    try:
        return abs(complex(x, y))
    except OverflowError:
        return math.inf


def _wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]: pi - ((pi - a) mod 2 pi) (Python's % is numpy's mod)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def ik_leg_xyz(x: float, y: float, z: float, consts: _LegIK) -> tuple[float, float, float, str]:
    """ik_leg on a finite foot-centre position given as floats (consts: ik_constants(model)[leg]): (q_haa,
    q_hfe, q_kfe, reason), q NaN
    when reason is 'out of reach'. Scalar code on Python floats: math.atan2 and math.acos (libm's,
    the functions numpy's scalar np.arctan2 / np.arccos call, without their ~1.5 us per-call
    overhead: 84 solves per FootstepPolicy.act), hypot libm's too (abs of a complex)."""
    w1, w2, w3, d = consts.w1, consts.w2, consts.w3, consts.d
    px, py, pz = x - consts.r0[0], y - consts.r0[1], z - consts.r0[2]
    # Step 1: HAA from the y-z projection (u_y = d).
    rho = hypot(py, pz)
    if rho < abs(d) or rho == 0.0:
        return math.nan, math.nan, math.nan, "out of reach"
    phi = math.atan2(pz, py)
    delta = math.acos(min(max(d / rho, -1.0), 1.0))
    uz_down = -math.sqrt(max(rho * rho - d * d, 0.0))
    # Step 2, per HAA branch (standing one first): the planar 2-link problem in the rotated frame.
    L1, L2, k = consts.L1, consts.L2, consts.k
    lo0, lo1, lo2 = consts.lo
    hi0, hi1, hi2 = consts.hi
    first: tuple[float, float, float] | None = None
    for q_haa, u_z in ((phi + delta, uz_down), (phi - delta, -uz_down)):
        e = complex(px, u_z) - w1  # HFE -> foot, x + i z, in the HAA-rotated frame
        length = abs(e)
        if not (consts.min_len - _LENGTH_TOL_M <= length <= consts.max_len + _LENGTH_TOL_M):
            continue
        C = (length * length - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        q_kfe = consts.beta + k * math.acos(min(max(C, -1.0), 1.0))
        # V = w2 + exp(-i q_kfe) w3;  q_hfe = arg(V) - arg(w_u - w1)
        v = w2 + complex(math.cos(q_kfe), -math.sin(q_kfe)) * w3
        q_hfe = _wrap(math.atan2(v.imag, v.real) - math.atan2(e.imag, e.real))
        q_haa = _wrap(q_haa)
        if lo0 <= q_haa <= hi0 and lo1 <= q_hfe <= hi1 and lo2 <= q_kfe <= hi2:
            return q_haa, q_hfe, q_kfe, ""
        if first is None:
            first = (q_haa, q_hfe, q_kfe)
    if first is None:
        return math.nan, math.nan, math.nan, "out of reach"
    return first[0], first[1], first[2], "joint limit"


def ik_leg(p_base_foot: np.ndarray, leg: int, model: RobotModel = ANYMAL_B) -> IKResult:
    """Closed-form IK of leg 0..3: joint angles that put the foot-sphere centre at p_base_foot (3,).

    "X" knees (model.knee_sign): front KFE < 0, hind KFE > 0. See the module docstring for the
    derivation and for what 'out of reach' and 'joint limit' mean.
    """
    x, y, z = np.asarray(p_base_foot, dtype=float).reshape(3).tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return IKResult(np.full(3, np.nan), False, "nan input")
    q_haa, q_hfe, q_kfe, reason = ik_leg_xyz(x, y, z, ik_constants(model)[leg])
    return IKResult(np.array([q_haa, q_hfe, q_kfe]), not reason, reason)


def ik_all(p_base_feet: np.ndarray, model: RobotModel = ANYMAL_B) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """IK of all four legs: p_base_feet (4, 3) LF RF LH RH -> (q (12,), ok (4,) bool, reasons)."""
    p = np.asarray(p_base_feet, dtype=float).reshape(NUM_LEGS, 3)
    q = np.empty(NUM_JOINTS)
    ok = np.zeros(NUM_LEGS, dtype=bool)
    reasons: list[str] = []
    for leg in range(NUM_LEGS):
        res = ik_leg(p[leg], leg, model)
        q[3 * leg : 3 * leg + 3] = res.q
        ok[leg] = res.ok
        reasons.append(res.reason)
    return q, ok, reasons


def is_reachable(p_base_foot: np.ndarray, leg: int, model: RobotModel = ANYMAL_B) -> bool:
    """True when ik_leg finds angles within every joint limit for this foot-centre position."""
    x, y, z = np.asarray(p_base_foot, dtype=float).reshape(3).tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return False
    return not ik_leg_xyz(x, y, z, ik_constants(model)[leg])[3]


@by_model
def _nominal_foot_positions(model: RobotModel) -> np.ndarray:
    p = fk_all(model.nominal_joint_positions(), model)
    p.flags.writeable = False
    return p


def nominal_foot_positions(model: RobotModel = ANYMAL_B) -> np.ndarray:
    """Foot-sphere centres (4, 3) in the base frame at model.nominal_joint_positions() (a fresh
    copy of a per-model cache: FK took ~0.15 ms and the footstep clamps ask for it each step)."""
    return _nominal_foot_positions(model).copy()
