"""Laser noise model (elevation_map.core.noise) against hand-computed variances."""

from __future__ import annotations

import numpy as np
import pytest
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import rot_z

from elevation_map.core import ElevationMapConfig, beam_directions, point_height_variance

CFG = ElevationMapConfig()  # min_radius 0.018, beam_angle 0.0006, beam_constant 0.0015


def test_beam_directions_follow_rep117_and_the_mount():
    R = ANYMAL_B.T_base_laser()[:3, :3]
    c, s = np.cos(ANYMAL_B.laser_mount_pitch_rad), np.sin(ANYMAL_B.laser_mount_pitch_rad)
    u = beam_directions(np.array([0.0, np.pi / 2]), R)
    np.testing.assert_allclose(u, [[c, 0.0, -s], [0.0, 1.0, 0.0]], atol=1e-12)
    u = beam_directions(np.array([0.0]), rot_z(np.pi / 2))  # laser yawed left: angle 0 looks along +y
    np.testing.assert_allclose(u, [[0.0, 1.0, 0.0]], atol=1e-12)


def test_vertical_beam_carries_the_along_beam_noise():
    # u = (0, 0, -1): sigma_p^2 = min_radius^2 = 3.24e-4, whatever the range.
    var = point_height_variance(np.array([0.5, 2.0]), np.array([[0.0, 0.0, -1.0]] * 2), CFG)
    np.testing.assert_allclose(var, [3.24e-4, 3.24e-4])


def test_horizontal_beam_carries_the_lateral_noise_growing_with_range():
    # u = (1, 0, 0): sigma_p = 0.0015 + 0.0006 d -> d = 0: 2.25e-6, d = 2: 0.0027^2 = 7.29e-6.
    var = point_height_variance(np.array([0.0, 2.0]), np.array([[1.0, 0.0, 0.0]] * 2), CFG)
    np.testing.assert_allclose(var, [2.25e-6, 7.29e-6])


def test_inclined_beam_mixes_both():
    # 45 deg down, d = 2: 0.5 * 3.24e-4 + 0.5 * 7.29e-6
    u = np.array([[np.sqrt(0.5), 0.0, -np.sqrt(0.5)]])
    assert point_height_variance(np.array([2.0]), u, CFG)[0] == pytest.approx(1.65645e-4)


def test_pose_covariance_terms():
    # Beam along +x, d = 2: v = (2, 0, 0), j_q = (v_y, -v_x, 0) = (0, -2, 0): a pitch variance of 1e-4
    # adds 4e-4; a yaw or roll variance adds nothing; sigma_z^2 of the position adds itself.
    u = np.array([[1.0, 0.0, 0.0]])
    d = np.array([2.0])
    base = point_height_variance(d, u, CFG)[0]
    S = np.zeros((6, 6))
    S[4, 4] = 1e-4
    assert point_height_variance(d, u, CFG, S)[0] == pytest.approx(base + 4e-4)
    S = np.zeros((6, 6))
    S[3, 3] = S[5, 5] = 1e-4
    S[2, 2] = 2e-5
    assert point_height_variance(d, u, CFG, S)[0] == pytest.approx(base + 2e-5)
    # Beam along +y, roll variance: v = (0, 2, 0), j_q = (2, 0, 0): + 4 * Sigma_q[0, 0]
    S = np.zeros((6, 6))
    S[3, 3] = 1e-4
    u = np.array([[0.0, 1.0, 0.0]])
    assert point_height_variance(d, u, CFG, S)[0] == pytest.approx(base + 4e-4)
    # Zero covariance == no covariance (the ground-truth odometry of this project).
    assert point_height_variance(d, u, CFG, np.zeros((6, 6)))[0] == base
