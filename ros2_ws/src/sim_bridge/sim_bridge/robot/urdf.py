"""The project's own primitive-shape URDF of the ANYmal-B-like robot, built from `model`.

Every dimension, mass, CoM, inertia and limit comes from sim_bridge.robot.model; this module only
adds the sizes of the simple collision / visual primitives (below), which nothing else uses.

Tree (per leg <LEG> in LF RF LH RH):
    base --<LEG>_HAA (revolute, +x)--> <LEG>_HIP --<LEG>_HFE (revolute, +y)--> <LEG>_THIGH
         --<LEG>_KFE (revolute, +y)--> <LEG>_SHANK --<LEG>_FOOT_FIXED (fixed)--> <LEG>_FOOT
    base --laser_fixed (fixed, model.T_base_laser())--> laser
Each link frame sits at its joint and is parallel to the base at q = 0 (joint origins carry no
rotation), so the joint origins are exactly model.leg_vectors() and the kinematics module's FK
is this tree's FK. The FOOT link origin is the foot sphere's centre.

Mass bookkeeping: the model's lumped shank (shank + foot, model.shank_mass_kg) is split into the
SHANK link and a FOOT link of model.foot_mass_kg at the sphere centre such that the two together
have exactly the lumped mass, CoM and inertia (split_rigid_body). The laser is a payload of
model.laser_mass_kg, so the links sum to model.total_mass_kg.

Collision: the base is the model's main box; legs are thin cylinders along each segment plus the
foot sphere, so they do not snag on stair nosings; the laser has no collision shape (it would
otherwise sit in the path of its own rays and bump into risers before the trunk does).
PyBullet must load this with pybullet.URDF_USE_INERTIA_FROM_FILE, or it replaces the inertias
with ones computed from the collision shapes. Friction is set in PyBullet, not here.
"""

from __future__ import annotations

import os
from xml.sax.saxutils import quoteattr

import numpy as np

from sim_bridge.robot.model import (
    ANYMAL_B,
    JOINT_NAMES,
    JOINT_TYPES,
    LEG_NAMES,
    LEG_SIGN_X,
    LEG_SIGN_Y,
    RobotModel,
)
from sim_bridge.robot.transforms import matrix_to_rpy

__all__ = ["build_urdf", "write_urdf", "split_rigid_body"]

# Collision / visual primitive sizes (m). Assumptions in the spirit of anymal.md §3, kept thin.
HIP_DRIVE_RADIUS_M = 0.05
"""HFE drive: cylinder along y centred at the HFE joint (anymal.md: hip protector r 0.08)."""
HIP_DRIVE_LENGTH_M = 0.08
THIGH_RADIUS_M = 0.03
"""Thigh: cylinder from HFE to KFE."""
SHANK_RADIUS_M = 0.015
"""Shank: cylinder from KFE to the foot-sphere centre (anymal.md: foot tube r 0.015)."""
LASER_BOX_M = (0.06, 0.06, 0.087)
"""Laser visual box (Hokuyo UTM-30LX, anymal.md §7: about 60 x 60 x 87 mm)."""

_COLOURS = {
    "body": (0.15, 0.15, 0.15, 1.0),
    "leg": (0.85, 0.45, 0.1, 1.0),
    "foot": (0.1, 0.1, 0.1, 1.0),
    "laser": (0.1, 0.3, 0.8, 1.0),
}


def _skew_sq(d: np.ndarray) -> np.ndarray:
    """Parallel-axis matrix |d|^2 I - d d^T (inertia of a unit point mass at offset d)."""
    return float(d @ d) * np.eye(3) - np.outer(d, d)


def split_rigid_body(
    mass_kg: float,
    com_m: np.ndarray,
    inertia_kgm2: np.ndarray,
    part_mass_kg: float,
    part_com_m: np.ndarray,
    part_inertia_kgm2: np.ndarray,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Remove a part from a lumped rigid body; returns the rest (mass, CoM (3,), inertia (3, 3)).

    All in one frame, inertias about each body's own CoM. The rest has m' = m - m_p,
    c' = (m c - m_p c_p) / m', and from the parallel-axis theorem about the lumped CoM c,
        I = I' + m' P(c' - c) + I_p + m_p P(c_p - c),  P(d) = |d|^2 I - d d^T,
    so I' = I - m' P(c' - c) - I_p - m_p P(c_p - c). Raises ValueError when the rest would not be
    a physical body (non-positive mass or an inertia that is not positive definite).
    """
    com, part_com = np.asarray(com_m, float), np.asarray(part_com_m, float)
    inertia, part_inertia = np.asarray(inertia_kgm2, float), np.asarray(part_inertia_kgm2, float)
    rest_mass = mass_kg - part_mass_kg
    if rest_mass <= 0.0:
        raise ValueError(f"part_mass_kg: {part_mass_kg} is not less than the body's mass {mass_kg}")
    rest_com = (mass_kg * com - part_mass_kg * part_com) / rest_mass
    rest_inertia = (inertia - rest_mass * _skew_sq(rest_com - com) - part_inertia
                    - part_mass_kg * _skew_sq(part_com - com))
    eig = np.linalg.eigvalsh(rest_inertia)
    if eig[0] <= 0.0 or 2.0 * eig.max() > eig.sum():
        raise ValueError(f"part_mass_kg: removing {part_mass_kg} kg leaves a non-physical inertia {eig}")
    return rest_mass, rest_com, rest_inertia


def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'


def _inertial(mass_kg: float, com_m, inertia_kgm2: np.ndarray) -> str:
    I = np.asarray(inertia_kgm2, float)
    if I.ndim == 1:
        I = np.diag(I)
    return (
        f"<inertial>{_origin(com_m)}<mass value=\"{_f(mass_kg)}\"/>"
        f'<inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" '
        f'iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/></inertial>'
    )


def _shape(geometry: str, colour: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), collide: bool = True) -> str:
    """A visual (and, if collide, an identical collision) element for one primitive."""
    vis = (f"<visual>{_origin(xyz, rpy)}<geometry>{geometry}</geometry>"
           f'<material name="{colour}"><color rgba="{_vec(_COLOURS[colour])}"/></material></visual>')
    col = f"<collision>{_origin(xyz, rpy)}<geometry>{geometry}</geometry></collision>" if collide else ""
    return vis + col


def _cylinder_along(v: np.ndarray, radius_m: float, colour: str) -> str:
    """Cylinder from the link origin to v (3,). URDF cylinders lie along their local z; with
    R = Ry(pitch) Rx(roll), R e_z = (cos r sin p, -sin r, cos r cos p) = v / |v| gives
    roll = atan2(-v_y, hypot(v_x, v_z)), pitch = atan2(v_x, v_z)."""
    v = np.asarray(v, float)
    length = float(np.linalg.norm(v))
    rpy = (np.arctan2(-v[1], np.hypot(v[0], v[2])), np.arctan2(v[0], v[2]), 0.0)
    return _shape(f'<cylinder radius="{_f(radius_m)}" length="{_f(length)}"/>', colour, v / 2.0, rpy)


def _link(name: str, inertial: str, shapes: str) -> str:
    return f"  <link name={quoteattr(name)}>{inertial}{shapes}</link>\n"


def _joint(name: str, kind: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0), axis=None,
           limit=None) -> str:
    s = (f"  <joint name={quoteattr(name)} type=\"{kind}\">"
         f"<parent link={quoteattr(parent)}/><child link={quoteattr(child)}/>{_origin(xyz, rpy)}")
    if axis is not None:
        s += f'<axis xyz="{_vec(axis)}"/>'
    if limit is not None:
        lower, upper, effort, velocity = limit
        s += f'<limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" velocity="{_f(velocity)}"/>'
    return s + "</joint>\n"


_AXES = {"HAA": (1.0, 0.0, 0.0), "HFE": (0.0, 1.0, 0.0), "KFE": (0.0, 1.0, 0.0)}


def _leg_links(model: RobotModel, leg: int) -> dict[str, str]:
    """The HIP, THIGH, SHANK and FOOT <link> elements of one leg."""
    _, r1, r2, r3 = model.leg_vectors(leg)
    mirror = np.array([LEG_SIGN_X[leg], LEG_SIGN_Y[leg], 1.0])  # as in leg_vectors; keeps diagonal inertias
    foot_inertia = np.eye(3) * 0.4 * model.foot_mass_kg * model.foot_radius_m**2  # solid sphere: 2/5 m r^2
    shank_mass, shank_com, shank_inertia = split_rigid_body(
        model.shank_mass_kg, np.asarray(model.shank_com_m) * mirror, np.diag(model.shank_inertia_kgm2),
        model.foot_mass_kg, r3, foot_inertia,
    )
    hip_drive = f'<cylinder radius="{_f(HIP_DRIVE_RADIUS_M)}" length="{_f(HIP_DRIVE_LENGTH_M)}"/>'
    name = LEG_NAMES[leg]
    return {
        "HIP": _link(f"{name}_HIP",
                     _inertial(model.hip_mass_kg, np.asarray(model.hip_com_m) * mirror, model.hip_inertia_kgm2),
                     _shape(hip_drive, "leg", r1, (np.pi / 2.0, 0.0, 0.0))),  # roll 90 deg: cylinder z -> y
        "THIGH": _link(f"{name}_THIGH",
                       _inertial(model.thigh_mass_kg, np.asarray(model.thigh_com_m) * mirror,
                                 model.thigh_inertia_kgm2),
                       _cylinder_along(r2, THIGH_RADIUS_M, "leg")),
        "SHANK": _link(f"{name}_SHANK", _inertial(shank_mass, shank_com, shank_inertia),
                       _cylinder_along(r3, SHANK_RADIUS_M, "leg")),
        "FOOT": _link(f"{name}_FOOT", _inertial(model.foot_mass_kg, (0.0, 0.0, 0.0), foot_inertia),
                      _shape(f'<sphere radius="{_f(model.foot_radius_m)}"/>', "foot")),
    }


# Each revolute joint: (parent link suffix or "base", child link suffix, index into leg_vectors).
_JOINT_TREE = {"HAA": ("base", "HIP", 0), "HFE": ("HIP", "THIGH", 1), "KFE": ("THIGH", "SHANK", 2)}


def build_urdf(model: RobotModel = ANYMAL_B) -> str:
    """The robot as a URDF string (see the module docstring for the tree and the conventions)."""
    lo, hi = model.joint_limits()
    base_box = f'<box size="{_vec(model.base_box_size_m)}"/>'
    parts = ['<?xml version="1.0"?>\n<robot name="anymal_b_like">\n',
             _link("base", _inertial(model.base_mass_kg, model.base_com_m, model.base_inertia_kgm2),
                   _shape(base_box, "body", model.base_box_centre_m))]
    for leg, name in enumerate(LEG_NAMES):
        vectors = model.leg_vectors(leg)
        links = _leg_links(model, leg)
        for j, joint_type in enumerate(JOINT_TYPES):
            index = 3 * leg + j
            parent, child, v = _JOINT_TREE[joint_type]
            parts.append(links[child])
            parts.append(_joint(
                JOINT_NAMES[index], "revolute", parent if parent == "base" else f"{name}_{parent}",
                f"{name}_{child}", vectors[v], axis=_AXES[joint_type],
                limit=(lo[index], hi[index], model.effort_limit_nm, model.velocity_limit_rad_s),
            ))
        parts.append(links["FOOT"])
        parts.append(_joint(f"{name}_FOOT_FIXED", "fixed", f"{name}_SHANK", f"{name}_FOOT", vectors[3]))
    box = np.asarray(LASER_BOX_M)
    laser_inertia = model.laser_mass_kg / 12.0 * (box @ box - box**2)  # solid box: I_xx = m (b^2 + c^2) / 12
    parts.append(_link("laser", _inertial(model.laser_mass_kg, (0.0, 0.0, 0.0), laser_inertia),
                       _shape(f'<box size="{_vec(box)}"/>', "laser", collide=False)))
    T = model.T_base_laser()
    parts.append(_joint("laser_fixed", "fixed", "base", "laser", T[:3, 3], matrix_to_rpy(T[:3, :3])))
    parts.append("</robot>\n")
    return "".join(parts)


def write_urdf(path: str | os.PathLike, model: RobotModel = ANYMAL_B) -> str:
    """Write build_urdf(model) to path (parent folders created); returns the path as a str."""
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(build_urdf(model))
    return path
