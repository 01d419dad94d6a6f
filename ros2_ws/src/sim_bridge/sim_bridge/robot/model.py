"""The one place for the robot's dimensions: an ANYmal-B-like quadruped.

Every number comes from shared/reference/anymal.md (ANYmal B, [B-URDF]: the 30 kg robot of the
report's 2014-2017 era) unless its comment says "assumption". Frames follow that sheet: base x
forward, y left, z up; at the zero configuration all legs hang straight down; joint axes in the base
frame are HAA = +x, HFE = +y, KFE = +y on all four legs.

Leg order everywhere in the project: LF, RF, LH, RH. Joint order: LF_HAA, LF_HFE, LF_KFE, RF_HAA,
... RH_KFE (leg-major).

The foot point used by kinematics, the swing controller and the planners is the *centre of the foot
sphere*; the contact point on flat ground is FOOT_RADIUS_M below it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_NAMES: tuple[str, ...] = ("LF", "RF", "LH", "RH")
JOINT_TYPES: tuple[str, ...] = ("HAA", "HFE", "KFE")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_TYPES)
NUM_LEGS = 4
NUM_JOINTS = 12

# Sign of each leg along x (front +1, hind -1) and y (left +1, right -1).
LEG_SIGN_X = np.array([1.0, 1.0, -1.0, -1.0])
LEG_SIGN_Y = np.array([1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class RobotModel:
    """Dimensions, masses and limits of the ANYmal-B-like robot (SI units, base frame)."""

    # --- base (trunk) ---
    base_mass_kg: float = 16.7935
    base_com_m: tuple[float, float, float] = (-0.0020, -0.0014, 0.0502)
    base_inertia_kgm2: tuple[float, float, float] = (0.2174, 0.6394, 0.6241)
    base_box_size_m: tuple[float, float, float] = (0.531, 0.27, 0.24)
    """Main collision box L x W x H; centred at base_box_centre_m (spans z -0.04 ... +0.20)."""
    base_box_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.08)

    # --- leg geometry (left-front values; other legs by LEG_SIGN_X / LEG_SIGN_Y) ---
    haa_offset_m: tuple[float, float, float] = (0.277, 0.116, 0.0)
    """Base origin -> HAA joint."""
    hip_offset_m: tuple[float, float, float] = (0.0635, 0.041, 0.0)
    """HAA -> HFE (the hip link); x flips for hind legs, y for right legs."""
    thigh_offset_m: tuple[float, float, float] = (0.0, 0.109, -0.25)
    """HFE -> KFE (the thigh); no x component, y flips for right legs."""
    shank_foot_offset_m: tuple[float, float, float] = (0.1, -0.02, -0.32125)
    """KFE -> FOOT frame of [B-URDF]; x flips for hind legs, y for right legs."""
    foot_radius_m: float = 0.031
    foot_sphere_lift_m: float = 0.02325
    """The foot sphere's centre sits this far above the FOOT frame along the FOOT frame's z axis
    ([B-URDF]: collision origin (0, 0, 0.02325); that axis is the base z axis at the zero
    configuration). This reproduces anymal.md §1/§6: base height 0.579 at zero, 0.497 at nominal,
    footprint +-0.451 x +-0.246."""

    # --- link masses (lumped, [B-URDF]) ---
    hip_mass_kg: float = 1.4246
    thigh_mass_kg: float = 1.6350
    shank_mass_kg: float = 0.3474
    hip_inertia_kgm2: tuple[float, float, float] = (0.00243, 0.00230, 0.00198)
    thigh_inertia_kgm2: tuple[float, float, float] = (0.01204, 0.01206, 0.00249)
    shank_inertia_kgm2: tuple[float, float, float] = (0.00686, 0.00770, 0.00102)
    foot_mass_kg: float = 0.05
    """Part of shank_mass_kg that the URDF puts on the FOOT link (at the sphere centre) so that
    PyBullet sees a massive foot ([LG] gives its FOOT links 0.05 kg); not added on top."""
    laser_mass_kg: float = 0.21
    """Laser scanner (Hokuyo UTM-30LX-EW without cable, anymal.md §7), a payload on the base."""
    hip_com_m: tuple[float, float, float] = (0.0645, -0.0038, 0.0)
    thigh_com_m: tuple[float, float, float] = (-0.004, 0.054, -0.215)
    shank_com_m: tuple[float, float, float] = (0.059, -0.011, -0.098)

    # --- actuators ---
    effort_limit_nm: float = 80.0
    """[B-URDF] `effort`; the 40 N m `command_effort` proved too weak for 0.20 m rises in a crawl."""
    velocity_limit_rad_s: float = 15.0
    haa_limits_rad: tuple[float, float] = (-0.72, 0.72)
    """Assumption (B has no HAA stop in its file): ANYmal C's larger HAA range, symmetric."""
    hfe_limits_rad: tuple[float, float] = (-2.0, 2.0)
    """Assumption: no stop in [B-URDF]; +-2 rad keeps the thigh out of the trunk."""
    kfe_range_rad: tuple[float, float] = (0.05, 2.6)
    """Assumption: |KFE| within this range, with the sign of the knee configuration ("X": front
    KFE < 0, hind KFE > 0), so the shank never folds through the thigh or flips the knee."""

    # --- nominal stance ([LG] default angles) ---
    nominal_hfe_rad: float = 0.4
    """Front +0.4, hind -0.4."""
    nominal_kfe_rad: float = 0.8
    """Front -0.8, hind +0.8."""

    # --- laser scanner (Hokuyo UTM-30LX-like) mount: the one constant shared by sim and mapper ---
    laser_mount_xyz_m: tuple[float, float, float] = (0.30, 0.0, 0.10)
    """Base -> laser frame origin: on top of the trunk's front edge (assumption; see anymal.md §7)."""
    laser_mount_pitch_rad: float = 0.80
    """Laser frame pitched down about base y by this much (46 deg). Steeper than the report's era so
    that lower treads are seen when descending: a ray at angle a below horizontal leaves a shadow of
    rise / tan(a) behind each step edge."""

    # --- fall detection (shared/DESIGN.md) ---
    fall_max_tilt_rad: float = 0.8
    fall_min_base_height_m: float = 0.25

    # ------------------------------------------------------------------ derived helpers
    @property
    def total_mass_kg(self) -> float:
        """Sum of every link of the URDF: base + 4 legs + laser."""
        legs = 4.0 * (self.hip_mass_kg + self.thigh_mass_kg + self.shank_mass_kg)
        return self.base_mass_kg + legs + self.laser_mass_kg

    def shank_to_foot_centre_m(self) -> np.ndarray:
        """KFE -> foot sphere centre for the left-front leg (shape (3,)): the FOOT frame lifted by
        foot_sphere_lift_m along z (all joint frames are parallel to the base at q = 0)."""
        return np.asarray(self.shank_foot_offset_m) + np.array([0.0, 0.0, self.foot_sphere_lift_m])

    def leg_vectors(self, leg: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(base->HAA, HAA->HFE, HFE->KFE, KFE->foot centre) for leg index 0..3, each shape (3,)."""
        sx, sy = LEG_SIGN_X[leg], LEG_SIGN_Y[leg]
        flip_xy = np.array([sx, sy, 1.0])
        flip_y = np.array([1.0, sy, 1.0])
        return (
            np.asarray(self.haa_offset_m) * flip_xy,
            np.asarray(self.hip_offset_m) * flip_xy,
            np.asarray(self.thigh_offset_m) * flip_y,
            self.shank_to_foot_centre_m() * flip_xy,
        )

    def knee_sign(self, leg: int) -> float:
        """Sign of KFE in the "X" knee configuration: -1 for front legs, +1 for hind legs."""
        return -1.0 if LEG_SIGN_X[leg] > 0 else 1.0

    def nominal_joint_positions(self) -> np.ndarray:
        """The 12 nominal stance angles (rad), joint order of JOINT_NAMES."""
        q = np.zeros(NUM_JOINTS)
        for leg in range(NUM_LEGS):
            s = LEG_SIGN_X[leg]
            q[3 * leg + 1] = s * self.nominal_hfe_rad
            q[3 * leg + 2] = -s * self.nominal_kfe_rad
        return q

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), shape (12,) each, in JOINT_NAMES order."""
        lo, hi = np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS)
        for leg in range(NUM_LEGS):
            lo[3 * leg], hi[3 * leg] = self.haa_limits_rad
            lo[3 * leg + 1], hi[3 * leg + 1] = self.hfe_limits_rad
            a, b = self.kfe_range_rad
            if self.knee_sign(leg) < 0:
                lo[3 * leg + 2], hi[3 * leg + 2] = -b, -a
            else:
                lo[3 * leg + 2], hi[3 * leg + 2] = a, b
        return lo, hi

    def T_base_laser(self) -> np.ndarray:
        """Homogeneous transform base <- laser (4 x 4): p_base = T @ p_laser."""
        c, s = np.cos(self.laser_mount_pitch_rad), np.sin(self.laser_mount_pitch_rad)
        T = np.eye(4)
        # Rotation about +y by +pitch tilts the laser's x axis downward (x -> (c, 0, -s)).
        T[:3, :3] = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        T[:3, 3] = self.laser_mount_xyz_m
        return T


ANYMAL_B = RobotModel()
"""The robot used everywhere."""
