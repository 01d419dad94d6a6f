"""Swing knots and timing, support-margin math, controller refusals and touchdown detection."""

import numpy as np
import pytest

from gail_footstep.gait.controller import ControllerConfig, StepController, survey_fraction, survey_pose
from gail_footstep.gait.crawl import (
    CrawlConfig,
    base_pose_for_footholds,
    lower_for_reach,
    closest_point_in_triangle,
    shrink_triangle,
    signed_edge_distance,
    support_margin_ok,
)
from gail_footstep.gait.swing import SwingConfig, SwingTrajectory, hermite_tangents, knot_times, swing_knots
from sim_bridge.robot.kinematics import fk_all, ik_leg, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B


def test_square_knots_apex_above_higher_end():
    k = swing_knots([0, 0, 0.0], [0.2, 0, 0.15], "square", 0.08)
    np.testing.assert_allclose(k, [[0, 0, 0], [0, 0, 0.23], [0.2, 0, 0.23], [0.2, 0, 0.15]])


def test_square_knots_along_a_tilted_up_direction():
    # up = (-0.6, 0, 0.8): top = 0.15 + 0.08 = 0.23; a = 0.23 / 0.8 = 0.2875 -> (-0.1725, 0, 0.23);
    # b = (0.23 - 0.15) / 0.8 = 0.1 -> (0.2 - 0.06, 0, 0.23).
    k = swing_knots([0, 0, 0.0], [0.2, 0, 0.15], "square", 0.08, up=(-0.6, 0.0, 0.8))
    np.testing.assert_allclose(k, [[0, 0, 0], [-0.1725, 0, 0.23], [0.14, 0, 0.23], [0.2, 0, 0.15]])
    with pytest.raises(ValueError, match="up"):
        swing_knots([0, 0, 0.0], [0.2, 0, 0.15], "square", 0.08, up=(1.0, 0.0, 0.0))
    # SwingTrajectory.plan with lift_along_trunk = 0 ignores the trunk axis (free gait's square).
    tr = SwingTrajectory.plan([0, 0, 0.0], [0.2, 0, 0.15], SwingConfig(height_m=0.08), z_trunk=(-0.6, 0, 0.8))
    np.testing.assert_allclose(tr.knots[1], [0, 0, 0.23])


def test_base_height_rule_above_terrain_near_the_base():
    nom = nominal_foot_positions(ANYMAL_B)
    feet = nom.copy()
    feet[:, 2] = 0.031
    cfg = CrawlConfig()
    # Level footholds: r_z = 0.031 - z_nom (0.46580) + height_offset (-0.06) = 0.43680.
    p, _ = base_pose_for_footholds(feet, nom, cfg)
    assert p[2] == pytest.approx(0.031 + 0.4657996 - 0.06, abs=1e-6)
    p_flat, _ = base_pose_for_footholds(feet, nom, cfg, height_fn=lambda x, y: np.zeros_like(x))
    assert p_flat[2] == pytest.approx(p[2])
    # A 0.3 m landing starting 3 cm ahead of the base (inside the 4 cm window): z >= 0.3 + 0.30.
    step = lambda x, y: np.where(np.asarray(x) > 0.03, 0.3, 0.0)  # noqa: E731
    p_step, _ = base_pose_for_footholds(feet, nom, cfg, height_fn=step)
    assert p_step[2] == pytest.approx(0.6)
    far = lambda x, y: np.where(np.asarray(x) > 0.05, 0.3, 0.0)  # noqa: E731  (outside the window)
    assert base_pose_for_footholds(feet, nom, cfg, height_fn=far)[0][2] == pytest.approx(p[2])



def test_fast_sampling_helpers_give_numpys_bits():
    """shank_clearance_m's samples and terrain_max_near's window are made without linspace and
    meshgrid per call (the replay's hot path); they must be the same bits, or the expert's search
    would change."""
    from gail_footstep.gait.clearance import _unit_samples
    from gail_footstep.gait.crawl import terrain_max_near

    rng = np.random.default_rng(0)
    for a in list(rng.uniform(0.0, 1.0, 2000)) + [0.0, 1.0, 0.08 / 0.3]:
        np.testing.assert_array_equal(_unit_samples(float(a), 12), np.linspace(float(a), 1.0, 12))
    seen = []

    def h(x, y):
        seen.append((np.array(x), np.array(y)))
        return np.asarray(x) * 0.1 + np.asarray(y)

    for x, y, w in ((0.3, -0.1, 0.04), (1.234567, 0.2, 0.04), (2.0, 0.0, 0.07)):
        xs, ys = np.meshgrid(x + np.linspace(-w, w, 5), y + np.linspace(-w, w, 3))
        ref = float(np.max(h(xs.ravel(), ys.ravel())))
        assert terrain_max_near(h, x, y, w) == ref
        np.testing.assert_array_equal(seen[-1][0], xs.ravel())
        np.testing.assert_array_equal(seen[-1][1], ys.ravel())

def test_lower_for_reach_hand_computed():
    nom = nominal_foot_positions(ANYMAL_B)  # (+-0.45130, +-0.246, -0.46580); HFE at (+-0.3405, +-0.157, 0)
    cfg = CrawlConfig(max_leg_length_m=0.51)
    # Nominal: sagittal length sqrt(0.11080^2 + 0.46580^2) = 0.4788 < 0.51: unchanged.
    np.testing.assert_allclose(lower_for_reach(np.zeros(3), np.eye(3), nom, cfg), np.zeros(3))
    # Hind feet 0.1 m lower: L = 0.5765; lowered by dz with sqrt(0.1108^2 + (0.5658 - dz)^2) = 0.51,
    # dz = 0.5658 - sqrt(0.51^2 - 0.1108^2) = 0.5658 - 0.49782 = 0.06798.
    feet = nom.copy()
    feet[2:, 2] -= 0.1
    p = lower_for_reach(np.zeros(3), np.eye(3), feet, cfg)
    dz = 0.1 + 0.4657996 - np.sqrt(0.51**2 - (0.4512982 - 0.3405) ** 2)
    np.testing.assert_allclose(p, [0.0, 0.0, -dz], atol=2e-4)


def test_triangle_and_trapezoid_knots():
    k = swing_knots([0, 0, 0.0], [0.2, 0, 0.0], "triangle", 0.1)
    np.testing.assert_allclose(k, [[0, 0, 0], [0.1, 0, 0.1], [0.2, 0, 0]])
    k = swing_knots([0, 0, 0.0], [1.0, 0, 0.0], "trapezoid", 0.1)
    np.testing.assert_allclose(k[1], [0.1, 0, 0.1])
    np.testing.assert_allclose(k[3], [0.9, 0, 0.1])


def test_knot_times_by_average_velocity_and_minimum():
    # square 0 -> 0.2 forward, h 0.1: segments 0.1, 0.2, 0.1 m at 0.5 m/s -> 0.2, 0.4, 0.2 s.
    k = swing_knots([0, 0, 0.0], [0.2, 0, 0.0], "square", 0.1)
    np.testing.assert_allclose(knot_times(k, 0.5, 0.45), [0, 0.2, 0.6, 0.8])
    # at 0.65 m/s the total 0.4/0.65 = 0.615 s > 0.45: unscaled.
    np.testing.assert_allclose(knot_times(k, 0.65, 0.45)[-1], 0.4 / 0.65)
    # at 2 m/s the total 0.2 s < 0.45 s: every segment scaled by 2.25.
    np.testing.assert_allclose(knot_times(k, 2.0, 0.45), [0, 0.1125, 0.3375, 0.45])


def test_catmull_rom_tangents_and_end_conditions():
    k = np.array([[0, 0, 0], [0, 0, 0.1], [0.2, 0, 0.1], [0.2, 0, 0.0]], float)
    t = np.array([0, 0.2, 0.6, 0.8])
    m = hermite_tangents(k, t, np.array([0, 0, 0.1]), np.array([0, 0, -0.2]))
    np.testing.assert_allclose(m[1], [0.2 / 0.6, 0, 0.1 / 0.6])
    np.testing.assert_allclose(m[2], [0.2 / 0.6, 0, -0.1 / 0.6])
    traj = SwingTrajectory(k, t, m)
    for i in range(4):
        np.testing.assert_allclose(traj.position(t[i]), k[i], atol=1e-12)
    np.testing.assert_allclose(traj.velocity(0.0), [0, 0, 0.1], atol=1e-12)
    np.testing.assert_allclose(traj.velocity(0.8), [0, 0, -0.2], atol=1e-9)


def test_swing_clears_a_riser():
    cfg = SwingConfig(profile="square", height_m=0.08)
    traj = SwingTrajectory.plan([0, 0, 0.031], [0.3, 0, 0.181], cfg)
    z = np.array([traj.position(s)[2] for s in np.linspace(0, traj.duration_s, 200)])
    x = np.array([traj.position(s)[0] for s in np.linspace(0, traj.duration_s, 200)])
    # the riser at x = 0.15 up to 0.15 m: the foot centre is above 0.15 + radius wherever x >= 0.15 - r.
    assert np.all(z[x >= 0.15 - 0.031] >= 0.15 + 0.031 - 1e-9)


def test_swing_config_validation_names_field():
    with pytest.raises(ValueError, match="profile"):
        SwingConfig(profile="zigzag")
    with pytest.raises(ValueError, match="average_velocity_m_s"):
        SwingConfig(average_velocity_m_s=0.0)


def test_support_triangle_margin():
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert signed_edge_distance([0.25, 0.25], tri) == pytest.approx(0.25)
    assert signed_edge_distance([-0.1, 0.5], tri) == pytest.approx(-0.1)
    assert support_margin_ok([0.1, 0.1], tri, 0.04)
    assert not support_margin_ok([0.03, 0.5], tri, 0.04)
    # inradius of the right triangle (1, 1, sqrt 2): r = 2 A / P = 1 / (2 + sqrt 2) = 0.2929.
    assert shrink_triangle(tri, 0.3) is None
    inner = shrink_triangle(tri, 0.04)
    for v in inner:
        assert signed_edge_distance(v, tri) == pytest.approx(0.04, abs=1e-9)
    np.testing.assert_allclose(closest_point_in_triangle([-1.0, 0.5], tri), [0.0, 0.5])


# The controller's start-up survey (tested below) holds off the first plan: the other controller
# tests start without it.
NO_SURVEY = ControllerConfig(survey_pitch_rad=0.0)


def _standing_state():
    q = ANYMAL_B.nominal_joint_positions()
    p_base = np.array([0.0, 0.0, 0.466 + 0.031 - 0.031])
    return q, p_base, np.array([0.0, 0.0, 0.0, 1.0])


def test_controller_refuses_malformed_plans_and_holds():
    ctrl = StepController(NO_SURVEY)
    q, p, quat = _standing_state()
    q_cmd, _ = ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    np.testing.assert_allclose(q_cmd, q, atol=1e-6)
    ok, reason = ctrl.set_plan(np.zeros((3, 3)))
    assert not ok and "4 footholds" in reason
    bad = ctrl.p_world_stance.copy()
    bad[2, 0] = np.nan
    ok, reason = ctrl.set_plan(bad)
    assert not ok and "LH" in reason
    q_cmd, _ = ctrl.update(0.01, q, p, quat, np.full(4, 70.0))
    np.testing.assert_allclose(q_cmd, q, atol=1e-6)


def test_controller_shortens_out_of_reach_and_never_exceeds_limits():
    ctrl = StepController(NO_SURVEY)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    targets = ctrl.p_world_stance.copy()
    targets[2, 0] += 2.0  # LH 2 m forward: longer than max_step_length_m, then out of reach
    ok, _ = ctrl.set_plan(targets)
    assert ok
    lo, hi = ANYMAL_B.joint_limits()
    _, events = ctrl.update(0.01, q, p, quat, np.full(4, 70.0))
    reasons = [e["reason"] for e in events if e["event"] == "refused"]
    assert any("shortened" in r for r in reasons)
    assert ctrl.phase.name == "shift"
    assert np.linalg.norm(ctrl.phase.target - ctrl.p_world_stance[2]) <= ControllerConfig().max_step_length_m + 1e-9
    q_cmd, _ = ctrl.update(0.02, q, p, quat, np.full(4, 70.0))
    assert np.all(q_cmd >= lo) and np.all(q_cmd <= hi)


def test_controller_keeps_foot_for_target_inside_riser():
    ctrl = StepController(NO_SURVEY, height_fn=lambda x, y: np.where(np.asarray(x) > 0.3, 0.2, 0.0))
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    targets = ctrl.p_world_stance.copy()
    targets[2] = [-0.2, 0.25, 0.031]  # LH forward onto flat ground: fine
    targets[0] = [0.6, 0.25, 0.031]  # LF into the 0.2 m block: inside the terrain
    ctrl.set_plan(targets)
    refused = []
    for i in range(3000):
        _, ev = ctrl.update(0.01 * (i + 1), q, p, quat, np.full(4, 70.0))
        refused += [e for e in ev if e["event"] == "refused"]
        if refused:
            break
    assert refused and refused[0]["leg"] == "LF" and "inside the terrain" in refused[0]["reason"]


def test_touchdown_needs_liftoff_then_contact():
    """Drive the controller with fake contact forces: contact during the whole swing never
    completes the step until the time-out; zero then non-zero after the early phase completes it."""
    cfg = ControllerConfig(survey_pitch_rad=0.0, settle_s=0.0, support_wait_s=0.0)
    crawl = CrawlConfig(order=(2, 0, 3, 1), com_inset_m=0.0, support_margin_m=0.0)
    ctrl = StepController(cfg, SwingConfig(), crawl)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    targets = ctrl.p_world_stance.copy()
    targets[2, 0] += 0.1
    ctrl.set_plan(targets)
    t, dt = 0.0, 0.01
    # until the LH swing starts
    while ctrl.swing_leg != 2:
        t += dt
        ctrl.update(t, q, p, quat, np.full(4, 70.0))
        assert t < 10
    t_swing = t
    duration = ctrl.phase.traj.duration_s
    # a contact right after lift-off at an early phase is ignored
    forces = np.full(4, 70.0)
    forces[2] = 0.0
    t += dt
    ctrl.update(t, q, p, quat, forces)
    forces[2] = 50.0
    t += dt
    _, ev = ctrl.update(t, q, p, quat, forces)
    assert not any(e["event"] == "touchdown" for e in ev) and ctrl.stats.ignored_contacts == 1
    # zero during the swing, non-zero after the spline: touchdown
    forces[2] = 0.0
    while t < t_swing + duration:
        t += dt
        ctrl.update(t, q, p, quat, forces)
    forces[2] = 50.0
    t += dt
    _, ev = ctrl.update(t, q, p, quat, forces)
    td = [e for e in ev if e["event"] == "touchdown"]
    assert td and td[0]["leg"] == "LH" and not td[0]["timeout"]


def test_fk_consistency_of_standing_state():
    q, p, _ = _standing_state()
    feet = fk_all(q) + p
    assert np.all(np.abs(feet[:, 2] - 0.0) < 0.01)


def test_whole_body_com_at_zero_configuration_hand_computed():
    from gail_footstep.gait.crawl import com_base_from_q

    # q = 0: legs hang straight down; x and y of the legs cancel by symmetry (hind flips x, right
    # flips y); z: thigh CoM at -0.215, shank CoM at -0.25 - 0.098 below the HFE (z 0).
    total = 16.7935 + 0.21 + 4 * (1.4246 + 1.635 + 0.3474)
    x = (16.7935 * -0.0020 + 0.21 * 0.30) / total
    y = (16.7935 * -0.0014) / total
    z = (16.7935 * 0.0502 + 0.21 * 0.10 + 4 * (1.635 * -0.215 + 0.3474 * -0.348)) / total
    np.testing.assert_allclose(com_base_from_q(np.zeros(12)), [x, y, z], atol=1e-9)
    # Hind KFE +1 rad swings both hind shanks backward about their knees (z 0.25 below the HFE):
    # shank CoM x goes from -0.059 to cos(1) (-0.059) + sin(1) (-0.098).
    q = np.zeros(12)
    q[[8, 11]] = 1.0
    dx = np.cos(1.0) * -0.059 + np.sin(1.0) * -0.098 + 0.059
    assert com_base_from_q(q)[0] == pytest.approx(x + 2 * 0.3474 * dx / total, abs=1e-9)


def test_whole_body_com_haa_and_hfe_rotations_hand_computed():
    from gail_footstep.gait.crawl import com_base_from_q

    total = 16.7935 + 0.21 + 4 * (1.4246 + 1.635 + 0.3474)
    c0 = com_base_from_q(np.zeros(12))
    # LF HAA = a rotates hip, thigh and shank about +x through the HAA joint, (y, z) -> (c y - s z,
    # s y + c z). Their CoMs relative to the HAA at q = 0 (y, z): hip (-0.0038, 0), thigh
    # 0.041 + 0.054, -0.215, shank 0.041 + 0.109 - 0.011, -0.25 - 0.098.
    a = 0.3
    Y = 1.4246 * -0.0038 + 1.635 * 0.095 + 0.3474 * 0.139
    Z = 1.635 * -0.215 + 0.3474 * -0.348
    q = np.zeros(12)
    q[0] = a
    dy = ((np.cos(a) - 1.0) * Y - np.sin(a) * Z) / total
    dz = (np.sin(a) * Y + (np.cos(a) - 1.0) * Z) / total
    np.testing.assert_allclose(com_base_from_q(q) - c0, [0.0, dy, dz], atol=1e-12)
    # RH HFE = b rotates thigh and shank about +y through the HFE, (x, z) -> (c x + s z, -s x + c z).
    # Hind flips x, right flips y: CoMs relative to the HFE (x, z): thigh (+0.004, -0.215), shank
    # (-0.059, -0.25 - 0.098).
    b = 0.5
    X = 1.635 * 0.004 + 0.3474 * -0.059
    Z = 1.635 * -0.215 + 0.3474 * -0.348
    q = np.zeros(12)
    q[10] = b
    dx = ((np.cos(b) - 1.0) * X + np.sin(b) * Z) / total
    dz = (-np.sin(b) * X + (np.cos(b) - 1.0) * Z) / total
    np.testing.assert_allclose(com_base_from_q(q) - c0, [dx, 0.0, dz], atol=1e-12)


def test_shift_check_names_stance_feet_left_out_of_reach():
    """Standing at the nominal pose (feet 0.466 m below the base, x = +-0.451 m), a base shift of
    0.25 m forward leaves each hind foot 0.451 + 0.25 - 0.3405 = 0.3605 m behind its HFE and
    0.466 m below: |(0.3605, 0.466)| = 0.589 m > 0.555 m (the leg's reach), while a front foot is
    0.451 - 0.25 - 0.3405 = -0.1395 m from its HFE: 0.487 m, reachable. A 0.05 m shift keeps all."""
    ctrl = StepController(NO_SURVEY)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    R = np.eye(3)
    assert ctrl._shift_unreachable(0, p + [0.25, 0.0, 0.0], R) == "LH,RH"
    assert ctrl._shift_unreachable(2, p + [0.25, 0.0, 0.0], R) == "RH"  # the swing leg is not checked
    assert ctrl._shift_unreachable(0, p + [0.05, 0.0, 0.0], R) == ""


def test_step_shorter_than_min_step_length_is_not_swung():
    """A kept foot comes back at its planned position; 1.5 cm of slip (< min_step_length_m = 2 cm)
    must not start a shift and swing: the set completes after settle_s (0.15 s) of standing with
    no touchdown (not at once: a planner that keeps the feet is asked again every 0.15 s)."""
    ctrl = StepController(NO_SURVEY)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    targets = ctrl.p_world_stance.copy()
    targets[2, 0] += 0.015
    ok, _ = ctrl.set_plan(targets)
    assert ok
    done = []
    for i in range(1, 30):
        _, events = ctrl.update(0.01 * i, q, p, quat, np.full(4, 70.0))
        assert ctrl.swing_leg == -1 and ctrl.phase.name in ("settle", "idle")
        done += [0.01 * i for e in events if e["event"] == "set_complete"]
    assert done and done[0] == pytest.approx(0.01 + 0.15, abs=0.011)
    assert ctrl.stats.touchdowns == 0 and not ctrl.busy


def test_unloaded_stance_foot_is_pressed_down_until_contact():
    """stance_search: with RF reading no contact for 0.2 s at 0.05 m/s its held position goes
    0.01 m lower (the IK target of RF's foot moves 0.01 m down in the base frame: the base is
    level, so RF's joint command is the IK of that point); it stops at stance_search_depth_m (0.03 m after
    0.6 s, still 0.03 m at 1 s); it holds
    while RF reads contact again; the leg a shift is for (LH here) is not pressed; re-anchoring
    at the measured feet resets it."""
    ctrl = StepController(
        ControllerConfig(survey_pitch_rad=0.0, stance_search_speed_m_s=0.05, stance_search_depth_m=0.03)
    )
    q, p, quat = _standing_state()
    loaded = np.full(4, 70.0)
    ctrl.update(0.0, q, p, quat, loaded)
    no_rf = loaded.copy()
    no_rf[1] = 0.0
    t = 0.0
    for _ in range(20):  # 0.2 s
        t += 0.01
        ctrl.update(t, q, p, quat, no_rf)
    assert ctrl.stance_search_m[1] == pytest.approx(0.01, abs=1e-9)
    want = ik_leg(ctrl.R_des.T @ (ctrl.p_world_stance[1] - np.array([0.0, 0.0, 0.01]) - ctrl.p_des), 1)
    assert want.ok
    np.testing.assert_allclose(ctrl.q_cmd[3:6], want.q, atol=1e-6)
    for _ in range(80):  # to 1.0 s: capped
        t += 0.01
        ctrl.update(t, q, p, quat, no_rf)
    assert ctrl.stance_search_m[1] == pytest.approx(0.03)
    assert np.all(ctrl.stance_search_m[[0, 2, 3]] == 0.0)
    for _ in range(10):  # contact again: held
        t += 0.01
        ctrl.update(t, q, p, quat, loaded)
    assert ctrl.stance_search_m[1] == pytest.approx(0.03)
    ctrl._reanchor(ctrl._p_world_feet, np.ones(4, dtype=bool))
    assert np.all(ctrl.stance_search_m == 0.0)
    # the leg a shift is for unloads by design: no press
    targets = ctrl.p_world_stance.copy()
    targets[2, 0] += 0.1
    ctrl.set_plan(targets)
    no_lh = loaded.copy()
    no_lh[2] = 0.0
    while ctrl.phase.name != "shift":
        t += 0.01
        ctrl.update(t, q, p, quat, loaded)
    for _ in range(10):
        t += 0.01
        ctrl.update(t, q, p, quat, no_lh)
    assert ctrl.phase.leg == 2 and ctrl.stance_search_m[2] == 0.0


def test_stance_search_presses_relative_to_the_other_stance_feet():
    """stance_search_relative: every foot unloaded for 0.2 s at 0.05 m/s presses none of them
    (0.01 m each, minus the least, 0.01 m); LF and RF unloaded for 0.2 s and then all four for
    0.2 s leave LF and RF at 0.01 m and the hind feet at 0. Without it each foot is at 0.02 m
    (front) and 0.01 m (hind)."""
    for relative, want_front, want_hind in ((True, 0.01, 0.0), (False, 0.02, 0.01)):
        ctrl = StepController(
            ControllerConfig(survey_pitch_rad=0.0, stance_search_speed_m_s=0.05, stance_search_relative=relative)
        )
        q, p, quat = _standing_state()
        ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
        t = 0.0
        front_off = np.array([0.0, 0.0, 70.0, 70.0])
        for forces in [front_off] * 20 + [np.zeros(4)] * 20:
            t += 0.01
            ctrl.update(t, q, p, quat, forces)
        np.testing.assert_allclose(ctrl.stance_search_m, [want_front, want_front, want_hind, want_hind], atol=1e-9)
    ctrl = StepController(ControllerConfig(survey_pitch_rad=0.0, stance_search_speed_m_s=0.05))
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    for i in range(20):
        ctrl.update(0.01 * (i + 1), q, p, quat, np.zeros(4))
    np.testing.assert_allclose(ctrl.stance_search_m, 0.0, atol=1e-12)


def test_reanchoring_a_pressed_foot_keeps_the_joint_commands():
    """All four feet pressed d = 0.01 m (relative search off); the robot, unable to push its feet
    into the ground, stands d higher with the commanded angles, so the measured feet are at the
    held points h_i. Re-anchoring (held := measured - press) moves the desired base by
    h_i - press - (h_i - d) = d - press = +0.005 m and the joint commands do not change (dropping
    the press instead would move it by -press = -0.005 m: the base would drop 1 cm in one tick)."""
    cfg = ControllerConfig(survey_pitch_rad=0.0, stance_search_speed_m_s=0.05, stance_search_relative=False)
    ctrl = StepController(cfg)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    for i in range(20):
        ctrl.update(0.01 * (i + 1), q, p, quat, np.zeros(4))
    np.testing.assert_allclose(ctrl.stance_search_m, 0.01, atol=1e-9)
    q_pressed, p_des0 = ctrl.q_cmd.copy(), ctrl.p_des.copy()
    p_up = p_des0 + np.array([0.0, 0.0, 0.01])
    ctrl.update(0.21, q_pressed, p_up, quat, np.full(4, 70.0))
    np.testing.assert_allclose(ctrl._p_world_feet, ctrl.p_world_stance, atol=1e-9)  # measured = held
    ctrl._reanchor(ctrl._p_world_feet, np.ones(4, dtype=bool))
    q_after, _ = ctrl.update(0.22, q_pressed, p_up, quat, np.full(4, 70.0))
    assert ctrl.p_des[2] - p_des0[2] == pytest.approx(0.01 - cfg.stance_press_m, abs=1e-9)
    np.testing.assert_allclose(q_after, q_pressed, atol=1e-9)
    np.testing.assert_allclose(ctrl.stance_search_m, 0.0, atol=1e-12)


def test_reanchoring_does_not_fit_a_whole_body_yaw_slip():
    """The robot (rigid, the commanded angles) yawed 0.05 rad about its base on slipping feet: the
    measured feet are the held points rotated by Rz(0.05) about the base. Re-anchoring moves the
    held feet to where they are and the base by their mean slip, but keeps the desired yaw at 0:
    the stance legs are then commanded to turn the body back (the commands change)."""
    ctrl = StepController(ControllerConfig(survey_pitch_rad=0.0))
    q, p, quat = _standing_state()
    q0, _ = ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    theta = 0.05
    q_yawed = np.array([0.0, 0.0, np.sin(theta / 2), np.cos(theta / 2)])
    ctrl.update(0.01, q0, p, q_yawed, np.full(4, 70.0))
    ctrl._reanchor(ctrl._p_world_feet, np.ones(4, dtype=bool))
    q1, _ = ctrl.update(0.02, q0, p, q_yawed, np.full(4, 70.0))
    assert float(np.arctan2(ctrl.R_des[1, 0], ctrl.R_des[0, 0])) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(ctrl.p_world_stance, ctrl._p_world_feet - [0.0, 0.0, ctrl.config.stance_press_m])
    assert np.max(np.abs(q1 - q0)) > 0.01


def test_next_leg_waits_for_every_foot_to_read_contact():
    """After a touchdown the next leg starts only when all four feet read contact: with RF
    reading none, the settle phase lasts settle_s + settle_contact_wait_s (0.15 + 0.5 s) and the
    wait is counted; with all four loaded it lasts settle_s."""
    for rf_force, want_s, expired in ((0.0, 0.65, 1), (70.0, 0.15, 0)):
        ctrl = StepController(ControllerConfig(survey_pitch_rad=0.0, settle_contact_wait_s=0.5))
        q, p, quat = _standing_state()
        ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
        ctrl.phase = type(ctrl.phase)("settle", leg=2, t0=0.0, duration=ctrl.config.settle_s)
        forces = np.array([70.0, rf_force, 70.0, 70.0])
        t, left = 0.0, None
        while t < 2.0 and left is None:
            t += 0.01
            ctrl.update(t, q, p, quat, forces)
            if ctrl.phase.name != "settle" or ctrl.phase.t0 > 0.0:  # next phase (or a new settle)
                left = t
        assert left == pytest.approx(want_s, abs=0.011)
        assert ctrl.stats.settle_waits_expired == expired


def _run_set(ctrl, q, p, quat, ticks=3000):
    events = []
    for i in range(ticks):
        _, ev = ctrl.update(0.01 * (i + 1), q, p, quat, np.full(4, 70.0))
        events += ev
        if any(e["event"] == "set_complete" for e in ev):
            break
    return events


@pytest.mark.parametrize("cut", [True, False])
def test_a_refused_step_ends_the_set_so_the_planner_replans(cut):
    """LH (first in the crawl order) is sent into a 0.2 m block: refused, foot kept. With
    end_set_on_refusal the legs after it (LF, RH, RF), planned for a stance with LH moved, are
    dropped and the set completes at once; without it the next leg in the order shifts."""
    # Ground one foot radius below the standing state's foot centres; a 0.2 m block behind.
    height = lambda x, y: np.where(np.asarray(x) < -0.5, 0.2, -ANYMAL_B.foot_radius_m)  # noqa: E731
    ctrl = StepController(ControllerConfig(survey_pitch_rad=0.0, end_set_on_refusal=cut), height_fn=height)
    q, p, quat = _standing_state()
    ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    targets = ctrl.p_world_stance.copy()
    targets[2] = [-0.6, 0.25, 0.031]  # LH back into the block
    targets[:2, 0] += 0.05  # LF, RF forward on flat ground
    targets[3, 0] += 0.05  # RH too
    assert ctrl.set_plan(targets, index=0)[0]
    if cut:
        events = _run_set(ctrl, q, p, quat)
        kinds = [e["event"] for e in events]
        assert kinds[0] == "refused" and events[0]["leg"] == "LH"
        assert {"event": "set_cut", "set": 0, "legs_dropped": ["LF", "RH", "RF"]} in events
        assert "swing" not in kinds and kinds[-1] == "set_complete"
        assert ctrl.stats.cut_sets == 1 and not ctrl.busy
    else:
        _, events = ctrl.update(0.01, q, p, quat, np.full(4, 70.0))
        assert [e["event"] for e in events] == ["refused"]
        assert ctrl.phase.name == "shift" and ctrl.phase.leg == 0  # LF goes on
        assert ctrl.stats.cut_sets == 0


def test_survey_fraction_is_a_raised_cosine():
    """(1 - cos 2 pi u) / 2: 0, 1/2, 1, 1/2, 0 at u = 0, 1/4, 1/2, 3/4, 1; clamped outside."""
    for u, s in ((0.0, 0.0), (0.25, 0.5), (0.5, 1.0), (0.75, 0.5), (1.0, 0.0), (-1.0, 0.0), (2.0, 0.0)):
        assert survey_fraction(u) == pytest.approx(s, abs=1e-12)


def test_survey_pose_pitches_nose_down_and_lowers_hand_computed():
    """theta = 0.25, d = 0.05 from the standing state (base at the origin's height 0.466, no yaw):
    R_to's x column = (cos 0.25, 0, -sin 0.25) = (0.968912, 0, -0.247404), p_to = p - (0, 0, 0.05);
    every foot reachable there, so nothing is halved."""
    q, p, _ = _standing_state()
    feet = p + fk_all(q, ANYMAL_B)
    p_to, R_to, theta = survey_pose(p, np.eye(3), feet, ControllerConfig())
    assert theta == pytest.approx(0.25)
    np.testing.assert_allclose(R_to[:, 0], [0.968912, 0.0, -0.247404], atol=1e-6)
    np.testing.assert_allclose(p_to, p - [0.0, 0.0, 0.05], atol=1e-12)
    # Under a yaw of 0.5 rad the pitch is about the trunk's own y axis: its x column keeps the yaw.
    c, s = np.cos(0.5), np.sin(0.5)
    R_yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    _, R_to, theta = survey_pose(p, R_yaw, p + fk_all(q, ANYMAL_B) @ R_yaw.T, ControllerConfig())
    np.testing.assert_allclose(R_to[:, 0], [0.968912 * c, 0.968912 * s, -0.247404], atol=1e-6)
    assert survey_pose(p, np.eye(3), feet, ControllerConfig(survey_pitch_rad=0.0))[2] == 0.0


def test_survey_pose_halves_the_pitch_until_the_hind_feet_are_in_reach():
    """Nose-down by 0.6 rad (no lowering) lifts the hind hips 0.45 sin 0.6 = 0.25 m: past reach, and
    0.3 rad (+0.13 m) too; 0.15 rad (+0.07 m) is in reach. Feet 1 m below the base: none."""
    q, p, _ = _standing_state()
    feet = p + fk_all(q, ANYMAL_B)
    cfg = ControllerConfig(survey_pitch_rad=0.6, survey_lower_m=0.0)
    assert survey_pose(p, np.eye(3), feet, cfg)[2] == pytest.approx(0.15)
    p_to, R_to, theta = survey_pose(p, np.eye(3), feet - [0.0, 0.0, 1.0], cfg)
    assert theta == 0.0 and np.array_equal(p_to, p) and np.array_equal(R_to, np.eye(3))


def test_controller_surveys_before_it_takes_the_first_plan():
    """From the first state: busy, plans refused naming the survey, the desired pitch at +0.25 rad
    at half of survey_duration_s (3 s), back to the start pose exactly at the end, then a plan is
    taken. Stance feet stay where they were: the commands are the IK of the feet under the
    pitched base."""
    ctrl = StepController()
    q, p, quat = _standing_state()
    _, events = ctrl.update(0.0, q, p, quat, np.full(4, 70.0))
    assert ctrl.busy and ctrl.phase.name == "survey" and events[0]["event"] == "survey"
    ok, reason = ctrl.set_plan(ctrl.p_world_stance.copy())
    assert not ok and "survey" in reason
    ctrl.update(1.5, q, p, quat, np.full(4, 70.0))
    assert ctrl.base_rpy()[1] == pytest.approx(0.25, abs=1e-9)
    np.testing.assert_allclose(ctrl.p_des, p - [0.0, 0.0, 0.05], atol=1e-12)
    q_cmd = ctrl.q_cmd
    feet = p + fk_all(q, ANYMAL_B)
    np.testing.assert_allclose(ctrl.p_des + fk_all(q_cmd, ANYMAL_B) @ ctrl.R_des.T, feet, atol=1e-6)
    _, events = ctrl.update(3.0, q, p, quat, np.full(4, 70.0))
    assert [e["event"] for e in events] == ["survey_done"] and not ctrl.busy
    np.testing.assert_allclose(ctrl.p_des, p, atol=1e-12)
    assert ctrl.stats.survey_pitch_rad == pytest.approx(0.25)
    ok, _ = ctrl.set_plan(ctrl.p_world_stance.copy())
    assert ok
