"""Rotations, quaternions and homogeneous transforms (numpy only).

Conventions used everywhere in the project:
- Quaternions are stored x, y, z, w (the order of PyBullet and of geometry_msgs/Quaternion) and
  are unit quaternions; q and -q are the same rotation (matrix_to_quat returns w >= 0).
- R_a_b maps coordinates in frame b to frame a: p_a = R_a_b @ p_b; T_a_b likewise with a 4 x 4.
- Roll-pitch-yaw is the URDF / REP-103 fixed-axis convention: roll about x, then pitch about y,
  then yaw about z, all about the *fixed* axes, i.e. R = Rz(yaw) @ Ry(pitch) @ Rx(roll).

Functions accept leading batch dimensions where that costs nothing (shapes in each docstring).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "quat_to_matrix",
    "matrix_to_quat",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "make_T",
    "invert_T",
    "transform_points",
    "yaw_from_quat",
]


def _axis_rotation(angle: np.ndarray | float, i: int, j: int) -> np.ndarray:
    """Rotation by `angle` in the (i, j) coordinate plane, shape (..., 3, 3).

    R[i, i] = R[j, j] = cos, R[i, j] = -sin, R[j, i] = +sin: a right-handed rotation about the
    remaining axis k when (i, j, k) is a cyclic permutation of (0, 1, 2).
    """
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    k = 3 - i - j
    R[..., k, k] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def rot_x(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +x by `angle` (rad), shape (..., 3, 3): y -> (0, c, s)."""
    return _axis_rotation(angle, 1, 2)


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +y by `angle` (rad), shape (..., 3, 3): z -> (s, 0, c)."""
    return _axis_rotation(angle, 2, 0)


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +z by `angle` (rad), shape (..., 3, 3): x -> (c, s, 0)."""
    return _axis_rotation(angle, 0, 1)


def quat_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    """Unit quaternion (..., 4) xyzw -> rotation matrix (..., 3, 3).

    The input is normalised first, so a slightly denormalised quaternion from a message still
    gives an orthonormal matrix. R = I + 2 w [v]x + 2 [v]x^2 with v = (x, y, z).
    """
    q = np.asarray(q_xyzw, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[..., 0, 1] = 2.0 * (x * y - z * w)
    R[..., 0, 2] = 2.0 * (x * z + y * w)
    R[..., 1, 0] = 2.0 * (x * y + z * w)
    R[..., 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[..., 1, 2] = 2.0 * (y * z - x * w)
    R[..., 2, 0] = 2.0 * (x * z - y * w)
    R[..., 2, 1] = 2.0 * (y * z + x * w)
    R[..., 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> unit quaternion (..., 4) xyzw with w >= 0.

    Shepperd's method: of the four quantities 4w^2 = 1 + tr R, 4x^2 = 1 + 2 R00 - tr R, ... the
    largest is computed from the diagonal (well conditioned) and the other three components from
    the off-diagonal sums / differences divided by it.
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    # Candidate 4 * component^2 for w, x, y, z; pick the largest per matrix.
    cand = np.stack([1.0 + tr, 1.0 + 2.0 * m00 - tr, 1.0 + 2.0 * m11 - tr, 1.0 + 2.0 * m22 - tr], -1)
    best = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, best[..., None], -1)[..., 0], 1e-300))
    # s = 4 * |largest component|.
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    s21, s02, s10 = R[..., 2, 1] + R[..., 1, 2], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 0] + R[..., 0, 1]
    # Rows: (x, y, z, w) when the largest is w, x, y, z respectively.
    options = np.stack(
        [
            np.stack([d21 / s, d02 / s, d10 / s, s / 4.0], -1),
            np.stack([s / 4.0, s10 / s, s02 / s, d21 / s], -1),
            np.stack([s10 / s, s / 4.0, s21 / s, d02 / s], -1),
            np.stack([s02 / s, s21 / s, s / 4.0, d10 / s], -1),
        ],
        -2,
    )
    q = np.take_along_axis(options, best[..., None, None], -2)[..., 0, :]
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rpy_to_matrix(roll: np.ndarray | float, pitch: np.ndarray | float, yaw: np.ndarray | float) -> np.ndarray:
    """Fixed-axis roll, pitch, yaw (rad) -> R = Rz(yaw) @ Ry(pitch) @ Rx(roll), shape (..., 3, 3)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> (roll, pitch, yaw) (..., 3), the inverse of rpy_to_matrix.

    With R = Rz(y) Ry(p) Rx(r): R20 = -sin p, R21 = cos p sin r, R22 = cos p cos r,
    R10 = sin y cos p, R00 = cos y cos p. Pitch is returned in [-pi/2, pi/2]; at the singularity
    cos p = 0 the split between roll and yaw is arbitrary (roll = atan2(-R12, R11), yaw = 0 here).
    """
    R = np.asarray(R, dtype=float)
    cp = np.hypot(R[..., 0, 0], R[..., 1, 0])
    pitch = np.arctan2(-R[..., 2, 0], cp)
    singular = cp < 1e-9
    roll = np.where(singular, np.arctan2(-R[..., 1, 2], R[..., 1, 1]), np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(singular, 0.0, np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    return np.stack([roll, pitch, yaw], -1)


def make_T(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Translation p (..., 3) and rotation R (..., 3, 3) -> homogeneous transform (..., 4, 4)."""
    p = np.asarray(p, dtype=float)
    R = np.asarray(R, dtype=float)
    batch = np.broadcast_shapes(p.shape[:-1], R.shape[:-2])
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def invert_T(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (..., 4, 4): T_b_a = [R^T, -R^T p; 0, 1] for T_a_b = [R, p; 0, 1]."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_T(-(Rt @ T[..., :3, 3:4])[..., 0], Rt)


def transform_points(T_a_b: np.ndarray, p_b: np.ndarray) -> np.ndarray:
    """Apply T_a_b (4, 4) to points p_b (..., 3) -> p_a (..., 3)."""
    T = np.asarray(T_a_b, dtype=float)
    return np.asarray(p_b, dtype=float) @ T[:3, :3].T + T[:3, 3]


def yaw_from_quat(q_xyzw: np.ndarray) -> np.ndarray | float:
    """Yaw (rad, in (-pi, pi]) of a unit quaternion (..., 4) xyzw, the rpy convention above.

    yaw = atan2(R10, R00) = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)); scale-invariant, so the
    quaternion need not be normalised.
    """
    q = np.asarray(q_xyzw, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    n2 = x * x + y * y + z * z + w * w
    yaw = np.arctan2(2.0 * (w * z + x * y), n2 - 2.0 * (y * y + z * z))
    return float(yaw) if yaw.ndim == 0 else yaw
