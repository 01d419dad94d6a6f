"""Rotation / quaternion / transform helpers against hand-computed answers and round trips."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sim_bridge.robot.transforms import (
    invert_T,
    make_T,
    matrix_to_quat,
    matrix_to_rpy,
    quat_to_matrix,
    rot_x,
    rot_y,
    rot_z,
    rpy_to_matrix,
    transform_points,
    yaw_from_quat,
)


def _random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.sign(q[:, 3:4])


def test_axis_rotations_by_hand():
    # 90 deg about x takes y to z; about y takes z to x; about z takes x to y.
    np.testing.assert_allclose(rot_x(np.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rot_y(np.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert rot_y(np.zeros((2, 5))).shape == (2, 5, 3, 3)


def test_quat_to_matrix_by_hand_and_against_pybullet():
    # 90 deg about z: q = (0, 0, sin 45, cos 45).
    h = np.sqrt(0.5)
    np.testing.assert_allclose(quat_to_matrix([0, 0, h, h]), rot_z(np.pi / 2), atol=1e-15)
    for q in _random_quats(np.random.default_rng(0), 20):
        R_pb = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
        np.testing.assert_allclose(quat_to_matrix(q), R_pb, atol=1e-12)
    # Not normalised: same rotation.
    np.testing.assert_allclose(quat_to_matrix([0, 0, 2 * h, 2 * h]), rot_z(np.pi / 2), atol=1e-15)


def test_matrix_to_quat_round_trip_all_branches():
    rng = np.random.default_rng(1)
    q = _random_quats(rng, 500)
    # Rotations by ~pi about each axis exercise Shepperd's x, y, z branches.
    q = np.concatenate([q, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]])
    np.testing.assert_allclose(matrix_to_quat(quat_to_matrix(q)), q, atol=1e-12)
    assert matrix_to_quat(np.eye(3)).tolist() == [0.0, 0.0, 0.0, 1.0]


def test_rpy_round_trip_and_convention():
    # Fixed-axis rpy: R = Rz(yaw) Ry(pitch) Rx(roll), PyBullet's getQuaternionFromEuler convention.
    r, p, y = 0.3, -0.4, 2.5
    R = rpy_to_matrix(r, p, y)
    np.testing.assert_allclose(R, rot_z(y) @ rot_y(p) @ rot_x(r), atol=1e-15)
    np.testing.assert_allclose(R, quat_to_matrix(pb.getQuaternionFromEuler([r, p, y])), atol=1e-12)
    np.testing.assert_allclose(matrix_to_rpy(R), [r, p, y], atol=1e-12)
    rpy = np.random.default_rng(2).uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], size=(100, 3))
    np.testing.assert_allclose(matrix_to_rpy(rpy_to_matrix(*rpy.T)), rpy, atol=1e-9)
    # Gimbal lock: pitch = pi/2 still gives a matrix that reproduces R.
    R_lock = rpy_to_matrix(0.2, np.pi / 2, 0.0)
    np.testing.assert_allclose(rpy_to_matrix(*matrix_to_rpy(R_lock)), R_lock, atol=1e-9)


def test_make_and_invert_T():
    R, p = rpy_to_matrix(0.1, 0.2, 0.3), np.array([1.0, -2.0, 0.5])
    T = make_T(p, R)
    np.testing.assert_allclose(invert_T(T) @ T, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(transform_points(T, [[0, 0, 0], [1, 0, 0]]), [p, p + R[:, 0]], atol=1e-15)
    assert make_T(np.zeros((5, 3)), np.eye(3)).shape == (5, 4, 4)


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.7, 3.1])
def test_yaw_from_quat(yaw):
    q = pb.getQuaternionFromEuler([0.2, -0.3, yaw])
    assert yaw_from_quat(q) == pytest.approx(yaw, abs=1e-12)
    assert yaw_from_quat(2.0 * np.array(q)) == pytest.approx(yaw, abs=1e-12)
