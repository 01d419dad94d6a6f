"""The PyBullet physics core: contacts, falls, determinism, limits, standing on every world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.physics.runner import Pacer, output_schedule, resolve_world
from sim_bridge.physics.schedule import OutputSchedule, period_steps
from sim_bridge.physics.simulator import GRAVITY_M_S2, SimConfig, Simulator
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.worlds.spec import load_suite, resolve_suite_path

NO_LASER = SimConfig(laser_enabled=False)
WEIGHT_N = ANYMAL_B.total_mass_kg * GRAVITY_M_S2


def _quat_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """xyzw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])


@pytest.fixture(scope="module")
def world():
    return resolve_world("test", "")


@pytest.fixture
def sim(world):
    s = Simulator(world, NO_LASER)
    yield s
    s.close()


# ---------------------------------------------------------------------------- config and schedule
def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="time_step_s"):
        SimConfig(time_step_s=0.0)
    with pytest.raises(ValueError, match="scan_rate_hz"):
        SimConfig(scan_rate_hz=30.0)  # 400 Hz / 30 Hz is not a whole number of steps
    with pytest.raises(ValueError, match="position_gain"):
        SimConfig(position_gain=1.5)
    with pytest.raises(ValueError, match="foot_contact_damping_n_s_m"):
        SimConfig(foot_contact_stiffness_n_m=2e4, foot_contact_damping_n_s_m=0.0)
    with pytest.raises(ValueError, match="foot_contact_stiffness_n_m"):
        SimConfig(foot_contact_stiffness_n_m=-1.0)


def test_start_gate_topics_parse_and_bad_entries_are_named():
    from sim_bridge.physics.runner import SimNodeConfig, gate_topics

    assert gate_topics("") == []
    assert gate_topics(" /controller_ready, /mapper_ready,,/controller_ready ") == [
        "/controller_ready",
        "/mapper_ready",
    ]
    assert gate_topics("controller_ready,/a/mapper_ready") == ["controller_ready", "/a/mapper_ready"]  # relative too
    with pytest.raises(ValueError, match="'mapper ready' is not a topic name"):
        SimNodeConfig(start_gate_topic="/controller_ready,mapper ready")
    for bad in ("/a b", "/", "a//b", "a.b"):
        with pytest.raises(ValueError, match="start_gate_topic"):
            gate_topics(bad)


def test_schedule_chunks_hand_computed():
    assert period_steps(100.0, 0.0025, "x") == 4
    sched = OutputSchedule({"clock": 2, "state": 4, "scan": 10})
    assert sched.next_chunk(0) == (2, ("clock",))
    assert sched.next_chunk(2) == (2, ("clock", "state"))
    assert sched.next_chunk(8) == (2, ("clock", "scan"))  # step 10: 10 % 4 != 0, no state
    assert sched.next_chunk(9) == (1, ("clock", "scan"))
    assert sched.next_chunk(19) == (1, ("clock", "state", "scan"))


def test_output_schedule_rates_per_sim_second():
    cfg = SimConfig()
    sched = output_schedule(cfg)
    counts, k = {}, 0
    while k < round(1.0 / cfg.time_step_s):
        n, due = sched.next_chunk(k)
        k += n
        for name in due:
            counts[name] = counts.get(name, 0) + 1
    assert counts == {"clock": cfg.clock_rate_hz, "state": cfg.state_rate_hz, "scan": cfg.scan_rate_hz}


def test_pacer_waits_for_wall_time():
    now = [100.0]
    pacer = Pacer(2.0, clock=lambda: now[0])  # 2 sim s per wall s
    assert pacer.wait_s(1.0) == pytest.approx(0.5)
    now[0] += 0.5
    assert pacer.wait_s(1.0) == pytest.approx(0.0)
    assert Pacer(0.0).wait_s(1e6) == 0.0


# ---------------------------------------------------------------------------- standing and contacts
def test_reset_settles_at_the_start_pose(sim, world):
    p, q = sim.base_pose()
    assert sim.time_s == 0.0
    assert p[0] == pytest.approx(world.start.x, abs=0.01)
    assert p[1] == pytest.approx(world.start.y, abs=0.01)
    assert 2.0 * math.atan2(q[2], q[3]) == pytest.approx(world.start.yaw, abs=0.01)
    # Nominal stance on flat ground: base 0.497 m above the floor (shared/reference/anymal.md §6).
    h = sim.geometry.height_at(p[0], p[1])
    assert p[2] - h == pytest.approx(0.497, abs=0.01)


def test_contact_forces_carry_the_body_weight(sim):
    sim.step(400)
    f = sim.foot_contact_forces()
    assert f.shape == (4,)
    assert f.sum() == pytest.approx(WEIGHT_N, rel=0.01)
    assert np.all(f > 0.15 * WEIGHT_N)  # each foot carries about a quarter


@pytest.mark.parametrize("stiffness", [0.0, 20000.0, 10000.0])
def test_soft_feet_sink_by_their_load_over_the_stiffness(world, stiffness):
    """Standing on flat ground, each foot sphere sinks by its normal force / stiffness: with the
    default 20 kN/m and a quarter of the weight (ANYmal-B-like, m g / 4 ~ 74 N) ~3.7 mm, with
    10 kN/m twice that; Bullet's rigid contact (0) ~0 (its penetration slop, < 1 mm)."""
    sim = Simulator(
        world, SimConfig(laser_enabled=False, foot_contact_stiffness_n_m=stiffness, foot_contact_damping_n_s_m=1000.0)
    )
    try:
        sim.step(800)
        f = sim.foot_contact_forces()
        feet = sim.foot_positions_world()
        sink = sim.geometry.height_at(feet[:, 0], feet[:, 1]) + ANYMAL_B.foot_radius_m - feet[:, 2]
        assert f.sum() == pytest.approx(WEIGHT_N, rel=0.01)
        expected = f / stiffness if stiffness > 0 else np.zeros(4)
        np.testing.assert_allclose(sink, expected, atol=0.0008)
    finally:
        sim.close()


def test_lifted_foot_has_zero_force(sim):
    q = sim.joint_targets()
    q[1] -= 0.6  # LF HFE forward
    q[2] -= 0.9  # LF KFE folds: the foot rises
    sim.set_joint_targets(q)
    sim.step(60)  # 0.15 s: the foot is up before the body tips over the RF-LH diagonal
    f = sim.foot_contact_forces()
    p_feet = sim.foot_positions_world()
    lf_clearance = p_feet[0, 2] - ANYMAL_B.foot_radius_m - sim.geometry.height_at(p_feet[0, 0], p_feet[0, 1])
    assert lf_clearance > 0.02
    assert f[0] == 0.0
    assert f[1:].sum() > 0.5 * WEIGHT_N  # the other feet hold the robot (rocking on the RF-LH diagonal)


def test_foot_positions_agree_with_base_pose_and_fk(sim):
    sim.step(100)
    T = sim.T_world_base()
    p_base_feet = fk_all(sim.joint_positions(), ANYMAL_B)
    p_world_feet = p_base_feet @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(sim.foot_positions_world(), p_world_feet, atol=1e-6)


def test_base_twist_matches_finite_difference(sim):
    q = sim.joint_targets()
    q[1::3] += 0.2 * np.sign(q[1::3])  # crouch: the base moves down and pitches a little
    q[2::3] += 0.4 * np.sign(q[2::3])
    sim.set_joint_targets(q)
    sim.step(20)
    p0, _ = sim.base_pose()
    sim.step(1)
    (p1, _), (v, _w) = sim.base_pose(), sim.base_twist()
    # Bullet integrates semi-implicitly: p1 = p0 + v1 dt with the velocity after the step.
    v_fd = (p1 - p0) / sim.config.time_step_s
    assert np.linalg.norm(v) > 0.05
    np.testing.assert_allclose(v, v_fd, atol=0.02 * np.linalg.norm(v) + 1e-3)


# ---------------------------------------------------------------------------- joint targets
def test_joint_targets_are_clipped_to_the_limits(sim):
    lo, hi = ANYMAL_B.joint_limits()
    assert np.array_equal(sim.set_joint_targets(hi + 1.0), hi)
    assert np.array_equal(sim.joint_targets(), hi)
    assert np.array_equal(sim.set_joint_targets(lo - 1.0), lo)
    with pytest.raises(ValueError):
        sim.set_joint_targets(np.full(12, np.nan))
    with pytest.raises(ValueError):
        sim.set_joint_targets(np.zeros(11))
    assert np.array_equal(sim.joint_targets(), lo)  # the bad calls changed nothing


def test_joints_follow_targets_within_effort(sim):
    q = sim.joint_targets()
    q[0] += 0.2  # LF HAA abducts
    sim.set_joint_targets(q)
    sim.step(200)
    assert sim.joint_positions()[0] == pytest.approx(q[0], abs=0.01)
    assert np.all(np.abs(sim.joint_efforts()) <= ANYMAL_B.effort_limit_nm + 1e-6)


# ---------------------------------------------------------------------------- falls
def test_standing_is_not_a_fall(sim):
    sim.step(40)
    assert sim.fall_status() == (False, "")


@pytest.mark.parametrize(
    "roll, pitch, fell, word",
    [(0.85, 0.0, True, "roll"), (0.0, -0.85, True, "pitch"), (0.75, 0.0, False, ""), (0.0, 0.75, False, "")],
)
def test_fall_by_tilt(sim, roll, pitch, fell, word):
    p, _ = sim.base_pose()
    sim.set_base_pose(p + [0.0, 0.0, 1.0], _quat_rpy(roll, pitch, 0.3))  # in the air: no contacts
    sim.step(1)
    status = sim.fall_status()
    assert status[0] is fell
    assert word in status[1]


@pytest.mark.parametrize("clearance_m, fell", [(0.24, True), (0.26, False)])
def test_fall_by_base_height(sim, clearance_m, fell):
    p, q = sim.base_pose()
    h = sim.geometry.height_at(p[0], p[1])
    sim.set_base_pose([p[0], p[1], h + clearance_m], q)  # no step: judged on the pose alone
    assert sim.fall_status()[0] is fell
    if fell:
        assert "above the terrain" in sim.fall_status()[1]


def test_trunk_contact_is_a_fall_and_is_latched(sim):
    p, q = sim.base_pose()
    h = sim.geometry.height_at(p[0], p[1])
    # The trunk box's bottom is 0.04 m below the base origin: at 0.03 m it touches the floor.
    sim.set_base_pose([p[0], p[1], h + 0.03], q)
    sim.step(1)
    fell, reason = sim.fall_status()
    assert fell and "trunk" in reason
    sim.set_base_pose(p + [0.0, 0.0, 1.0], q)
    sim.step(1)
    assert sim.fall_status() == (fell, reason)  # latched until reset
    sim.reset()
    assert sim.fall_status() == (False, "")


def test_collapse_is_detected(sim):
    lo, hi = ANYMAL_B.joint_limits()
    q = sim.joint_targets()
    q[2::3] = np.where(q[2::3] < 0, lo[2::3], hi[2::3])  # every knee folds fully
    sim.set_joint_targets(q)
    for _ in range(30):
        sim.step(40)
        if sim.fall_status()[0]:
            break
    assert sim.fall_status()[0]


# ---------------------------------------------------------------------------- determinism
def _run(world, seed: int, config: SimConfig = SimConfig()):
    with Simulator(world, config) as s:
        s.reset(seed=seed)
        q = s.joint_targets()
        out = []
        for k in range(20):
            q[1::3] += 0.01 * np.sign(q[1::3])
            s.set_joint_targets(q)
            s.step(10)
            out.append(np.concatenate([*s.joint_state(), s.foot_contact_forces(), *s.base_pose(), *s.base_twist()]))
        return np.array(out), s.laser_scan()


def test_same_seed_same_run_bit_identical(world):
    a, scan_a = _run(world, 7)
    b, scan_b = _run(world, 7)
    assert np.array_equal(a, b)
    assert np.array_equal(scan_a, scan_b)
    c, scan_c = _run(world, 8)
    assert np.array_equal(a, c)  # the physics has no randomness
    assert not np.array_equal(scan_a, scan_c)  # the laser noise follows the seed


def test_reset_repeats_the_run(world):
    with Simulator(world, NO_LASER) as s:
        s.step(100)
        first = s.joint_state()[0], s.base_pose()[0]
        s.set_joint_targets(s.joint_targets() + 0.1)
        s.step(50)
        s.reset()
        s.step(100)
        assert np.array_equal(first[0], s.joint_state()[0])
        assert np.array_equal(first[1], s.base_pose()[0])


# ---------------------------------------------------------------------------- sensors, rendering
def test_laser_scan_at_the_mount(world):
    with Simulator(world, SimConfig(laser_noise_sigma_m=0.0)) as s:
        ranges = s.laser_scan()
        assert ranges.shape == (s.laser_config.num_rays,) and ranges.dtype == np.float32
        exact = s._scanner.scan_exact(s.T_world_base() @ ANYMAL_B.T_base_laser())
        finite = np.isfinite(exact) & (exact >= s.laser_config.range_min_m)
        assert finite.sum() > 100
        np.testing.assert_allclose(ranges[finite], exact[finite], atol=1e-5)
    with Simulator(world, NO_LASER) as s, pytest.raises(RuntimeError, match="laser"):
        s.laser_scan()


def test_render_rgb_headless(sim):
    img = sim.render_rgb(64, 48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5.0  # not a blank frame


# ---------------------------------------------------------------------------- 60 s on every world
def _all_worlds():
    for suite in ("train", "test"):
        for w in load_suite(resolve_suite_path(suite)).worlds:
            yield pytest.param(w, id=f"{suite}-{w.name}")


@pytest.mark.parametrize("world_spec", list(_all_worlds()))
def test_stands_60_s_on_every_start(world_spec):
    with Simulator(world_spec, NO_LASER) as s:
        p0, _ = s.base_pose()
        while s.time_s < 60.0:
            s.step(40)
            fell, reason = s.fall_status()
            assert not fell, reason
        p1, _ = s.base_pose()
        assert np.linalg.norm(p1[:2] - p0[:2]) < 0.01  # no creep
        assert s.foot_contact_forces().sum() == pytest.approx(WEIGHT_N, rel=0.01)


def test_bench_core_reports_its_figures():
    from sim_bridge.bench import bench_sim_core

    figures = bench_sim_core(sim_seconds=0.2, repeats=1)
    assert set(figures) == {"sim_rtf", "sim_rtf_cpu"}
    assert all(v > 0.0 for v in figures.values())


def test_set_robot_state_puts_base_and_joints_where_asked():
    world = load_suite(resolve_suite_path("smoke")).worlds[0]
    with Simulator(world, SimConfig(laser_enabled=False, settle_time_s=0.0)) as sim:
        q = ANYMAL_B.nominal_joint_positions() + 0.1
        p = np.array([1.2, 0.05, 0.8])
        yaw = 0.3
        quat = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
        sim.set_robot_state(p, quat, q)
        p_got, q_got = sim.base_pose()
        np.testing.assert_allclose(p_got, p, atol=1e-6)
        np.testing.assert_allclose(np.abs(q_got @ quat), 1.0, atol=1e-6)
        np.testing.assert_allclose(sim.joint_positions(), q, atol=1e-6)
        # The feet are where FK of the joint angles puts them under that base pose.
        T = sim.T_world_base()
        expected = fk_all(q) @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(sim.foot_positions_world(), expected, atol=1e-5)
        with pytest.raises(ValueError, match="q_joints"):
            sim.set_robot_state(p, quat, np.full(12, np.nan))
