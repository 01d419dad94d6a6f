"""Leg FK / IK against hand-computed answers, round trips over the workspace, and refusals."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.robot.kinematics import (
    fk_all,
    fk_leg,
    ik_all,
    ik_leg,
    is_reachable,
    leg_length_range_m,
    nominal_foot_positions,
)
from sim_bridge.robot.model import ANYMAL_B, LEG_SIGN_X, LEG_SIGN_Y, NUM_LEGS
from sim_bridge.robot.transforms import rot_x

# Hand-computed from anymal.md §2-3 ([B-URDF]), LF leg, zero configuration:
#   HAA (0.277, 0.116, 0) + hip (0.0635, 0.041, 0) + thigh (0, 0.109, -0.25)
#   + KFE->FOOT (0.1, -0.02, -0.32125) + sphere lift (0, 0, 0.02325)
#   = (0.4405, 0.246, -0.548); the sole is 0.031 lower, so the base stands 0.579 high.
P_LF_ZERO = np.array([0.4405, 0.246, -0.548])
LEG_FLIP = np.stack([LEG_SIGN_X, LEG_SIGN_Y, np.ones(4)], axis=-1)  # (4, 3)


def _sample_q(rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = ANYMAL_B.joint_limits()
    return rng.uniform(lo, hi, size=(n, 12))


def _foot_below_haa_axis(q_leg: np.ndarray, leg: int) -> np.ndarray:
    """u_z < 0: the foot is below the HAA axis in the HAA-rotated frame (IK's preferred branch)."""
    r0 = ANYMAL_B.leg_vectors(leg)[0]
    u = np.einsum("...ji,...j->...i", rot_x(q_leg[..., 0]), fk_leg(q_leg, leg) - r0)  # Rx^T (p - r0)
    return u[..., 2] < 0.0


def test_zero_configuration_matches_hand_computation():
    p = fk_all(np.zeros(12))
    np.testing.assert_allclose(p, P_LF_ZERO * LEG_FLIP, atol=1e-12)
    assert 0.031 - p[:, 2] == pytest.approx(np.full(4, 0.579), abs=1e-12)


def test_nominal_stance_matches_hand_computation_and_reference_height():
    # Front legs: HFE = +0.4, KFE = -0.8, so the shank's absolute pitch is -0.4. With Ry(a) acting on
    # (x, z) as (c x + s z, -s x + c z):
    #   thigh (0, -0.25) -> (-0.25 s, -0.25 c); shank (0.1, -0.298) at -0.4 -> (0.1 c + 0.298 s, 0.1 s - 0.298 c)
    #   x = 0.3405 + 0.048 s + 0.1 c,  z = 0.1 s - 0.548 c   (s = sin 0.4, c = cos 0.4)
    s, c = np.sin(0.4), np.cos(0.4)
    p_lf = np.array([0.3405 + 0.048 * s + 0.1 * c, 0.246, 0.1 * s - 0.548 * c])
    p = nominal_foot_positions()
    np.testing.assert_allclose(p, p_lf * LEG_FLIP, atol=1e-12)
    # anymal.md §1/§6: base height 0.497 at the nominal stance, footprint +-0.451 x +-0.246.
    np.testing.assert_allclose(ANYMAL_B.foot_radius_m - p[:, 2], 0.497, atol=1e-3)
    np.testing.assert_allclose(np.abs(p[:, :2]), [[0.451, 0.246]] * 4, atol=1e-3)
    np.testing.assert_allclose(p, fk_all(ANYMAL_B.nominal_joint_positions()), atol=0.0)


@pytest.mark.parametrize("h, height", [(0.3, 0.525), (0.5, 0.464), (0.6, 0.427), (0.8, 0.341)])
def test_crouch_heights_match_reference_table(h, height):
    # anymal.md §6: HFE = +-h, KFE = -+2h.
    q = np.tile([0.0, h, -2 * h], 4) * np.repeat(LEG_SIGN_X, 3)
    np.testing.assert_allclose(ANYMAL_B.foot_radius_m - fk_all(q)[:, 2], height, atol=1e-3)


def test_haa_rotates_the_leg_about_plus_x():
    # q = (0.3, 0, 0) on LF: y = 0.116 + c 0.13 + s 0.548, z = s 0.13 - c 0.548 (HAA -> foot (0.1635, 0.13, -0.548)).
    s, c = np.sin(0.3), np.cos(0.3)
    expected = np.array([0.4405, 0.116 + 0.13 * c + 0.548 * s, 0.13 * s - 0.548 * c])
    np.testing.assert_allclose(fk_leg(np.array([0.3, 0.0, 0.0]), 0), expected, atol=1e-12)


def test_positive_hfe_swings_the_foot_backward():
    p0 = fk_leg(np.zeros(3), 0)
    p1 = fk_leg(np.array([0.0, 0.2, 0.0]), 0)
    assert p1[0] < p0[0]


def test_fk_is_vectorised_over_leading_dims():
    rng = np.random.default_rng(0)
    q = _sample_q(rng, 15).reshape(3, 5, 12)
    p = fk_all(q)
    assert p.shape == (3, 5, 4, 3)
    for i in range(3):
        for j in range(5):
            for leg in range(NUM_LEGS):
                np.testing.assert_allclose(p[i, j, leg], fk_leg(q[i, j, 3 * leg : 3 * leg + 3], leg), atol=0.0)


def test_ik_inverts_fk_over_random_workspace_with_x_knees():
    rng = np.random.default_rng(42)
    q = _sample_q(rng, 1000)
    checked = 0
    for leg in range(NUM_LEGS):
        q_leg = q[:, 3 * leg : 3 * leg + 3]
        below = _foot_below_haa_axis(q_leg, leg)
        p = fk_leg(q_leg, leg)
        for qi, pi, bi in zip(q_leg, p, below):
            res = ik_leg(pi, leg)
            assert res.ok, (leg, qi, res)
            assert res.reason == ""
            assert np.sign(res.q[2]) == ANYMAL_B.knee_sign(leg)
            np.testing.assert_allclose(fk_leg(res.q, leg), pi, atol=1e-9)
            if bi:  # the preferred HAA branch: the solution is unique within the limits
                np.testing.assert_allclose(res.q, qi, atol=1e-6)
                checked += 1
    assert checked > 0.5 * len(q) * NUM_LEGS  # about 63 % of uniform samples stand below the axis


def test_ik_inverts_fk_on_a_grid_including_the_limits():
    lo, hi = ANYMAL_B.joint_limits()
    for leg in range(NUM_LEGS):
        axes = [np.linspace(lo[3 * leg + j], hi[3 * leg + j], n) for j, n in enumerate((5, 9, 9))]
        q_leg = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        below = _foot_below_haa_axis(q_leg, leg)
        for qi in q_leg[below]:
            res = ik_leg(fk_leg(qi, leg), leg)
            assert res.ok, (leg, qi, res)
            np.testing.assert_allclose(res.q, qi, atol=1e-6)


def test_ik_all_at_nominal_returns_the_nominal_angles():
    q, ok, reasons = ik_all(nominal_foot_positions())
    np.testing.assert_allclose(q, ANYMAL_B.nominal_joint_positions(), atol=1e-9)
    assert ok.tolist() == [True] * 4 and reasons == [""] * 4
    # "X" knees: front KFE < 0, hind KFE > 0.
    assert q[2] < 0 and q[5] < 0 and q[8] > 0 and q[11] > 0


def test_leg_length_range_by_hand():
    # Sagittal thigh L1 = 0.25, shank L2 = |(0.1, -0.298)|, fixed angle beta = atan(0.1 / 0.298);
    # |HFE->foot|^2 = L1^2 + L2^2 + 2 L1 L2 cos(|KFE| + beta) for |KFE| in [0.05, 2.6].
    L1, L2, beta = 0.25, np.hypot(0.1, 0.298), np.arctan(0.1 / 0.298)
    length = lambda k: np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(k + beta))  # noqa: E731
    for leg in range(NUM_LEGS):
        lo, hi = leg_length_range_m(leg)
        assert lo == pytest.approx(length(2.6), abs=1e-12)
        assert hi == pytest.approx(length(0.05), abs=1e-12)


@pytest.mark.parametrize("leg", range(NUM_LEGS))
def test_refuses_points_out_of_reach(leg):
    r0 = ANYMAL_B.leg_vectors(leg)[0]
    k = ANYMAL_B.knee_sign(leg)
    for p in (
        r0 + [0.0, 0.0, -1.0],  # far below the hip
        r0 + [0.0, 0.05 * LEG_SIGN_Y[leg], 0.0],  # inside the lateral offset (rho < d)
        fk_leg(np.array([0.0, 0.0, k * 0.04]), leg),  # straighter than the KFE stop at |KFE| = 0.05
        fk_leg(np.array([0.0, 0.0, k * 2.65]), leg),  # more folded than the stop at |KFE| = 2.6
    ):
        res = ik_leg(p, leg)
        assert (res.ok, res.reason) == (False, "out of reach"), p
        assert np.all(np.isnan(res.q))
        assert not is_reachable(p, leg)


@pytest.mark.parametrize("leg", range(NUM_LEGS))
def test_refuses_joint_limit(leg):
    k = ANYMAL_B.knee_sign(leg)
    p = fk_leg(np.array([1.0, 0.0, k * 1.0]), leg)  # HAA 1.0 > 0.72 limit, knee fine
    res = ik_leg(p, leg)
    assert (res.ok, res.reason) == (False, "joint limit")
    np.testing.assert_allclose(res.q, [1.0, 0.0, k * 1.0], atol=1e-9)  # the violating solution
    assert not is_reachable(p, leg)
    # The boundary itself is reachable (FK at a limit round-trips).
    lo, hi = ANYMAL_B.joint_limits()
    q_edge = np.array([hi[3 * leg], 0.3, hi[3 * leg + 2] if k < 0 else lo[3 * leg + 2]])  # straight stop
    res = ik_leg(fk_leg(q_edge, leg), leg)
    assert res.ok
    np.testing.assert_allclose(res.q, q_edge, atol=1e-6)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_refuses_non_finite_input(bad):
    p = nominal_foot_positions()
    p[1, 2] = bad
    res = ik_leg(p[1], 1)
    assert (res.ok, res.reason) == (False, "nan input") and np.all(np.isnan(res.q))
    q, ok, reasons = ik_all(p)
    assert ok.tolist() == [True, False, True, True]
    assert reasons == ["", "nan input", "", ""]
    assert np.all(np.isnan(q[3:6])) and np.all(np.isfinite(np.delete(q, [3, 4, 5])))
