"""Joint mode (issue 7): 4-frame stacking and Delta q targets from a hand-built bag, FK of the
executed output against the robot model, the smoothness / drift metrics against hand-computed
values, the joint physics env under the checker, and a tiny joint-mode training run."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

import synthetic_bags as sb
from gail_footstep.learning.joint_space import (
    JointExecutor, JointModeConfig, JointStack, clamp_to_workspace, interpolate_targets,
)
from gail_footstep.learning.observation import ViewConfig
from sim_bridge.robot.kinematics import fk_all, fk_leg, is_reachable, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B

torch.set_num_threads(1)
Q = np.asarray(ANYMAL_B.nominal_joint_positions(), dtype=float)
SMOKE = os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", "worlds", "smoke.yaml")


def _joint_odom_bag(path):
    """q(t) = Q + A t at 100 Hz for 1 s; base p(t) = (0.1 t, 0, 0.5) pitched 0.1 rad; feet loaded
    except LF off contact for 0.45 <= t < 0.65; maps of z = 0 at 0.05 s and
    z = 0.2 at 0.55 s, centred on (0, 0)."""
    bag = sb.SyntheticBag()
    for i in range(101):
        t = i / 100.0
        bag.joint_state(t, Q + sb.A_JOINTS * t)
        bag.odom(t, (0.1 * t, 0.0, 0.5), (0.0, np.sin(0.05), 0.0, np.cos(0.05)))  # pitch 0.1 rad
        for leg in sb.LEG_NAMES:  # the recorder always writes them (read_bag requires them)
            swing = leg == "LF" and 0.45 <= t + 1e-9 < 0.65
            bag.contact(t, leg, 0.0 if swing else sb.STANCE_N)
    bag.map(0.05, (0.0, 0.0), 0.0, 0.001)
    bag.map(0.55, (0.0, 0.0), 0.2, 0.002)
    bag.write(path)


def test_stacking_and_delta_q_from_a_hand_built_bag(tmp_path):
    from gail_footstep.learning.storage.joint_demos import (
        concat_episodes,
        joint_demo_arrays,
        load_joint_demos,
        view_arrays,
    )

    path = tmp_path / "j.mcap"
    _joint_odom_bag(path)
    a = joint_demo_arrays(path)
    t = np.array([0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9])  # first state once 4 frames exist; last with q(t + 0.1)
    np.testing.assert_allclose(a["t_s"], t, atol=1e-9)
    # joints[i, k] = q(t_i - 0.3 + 0.1 k), oldest first; action = q(t + 0.1) - q(t) = 0.1 A.
    expected = Q + sb.A_JOINTS * (t[:, None, None] + np.array([-0.3, -0.2, -0.1, 0.0])[None, :, None])
    np.testing.assert_allclose(a["joints"], expected, atol=1e-5)
    np.testing.assert_allclose(a["action"], np.tile(0.1 * sb.A_JOINTS, (7, 1)), atol=1e-5)
    np.testing.assert_allclose(a["base_pose"][:, 0], 0.1 * t, atol=1e-6)
    np.testing.assert_allclose(a["base_pose"][:, 2], 0.5, atol=1e-6)
    np.savez(tmp_path / "arrays.npz", **concat_episodes([a]))
    demos = load_joint_demos(str(tmp_path / "arrays.npz"), ViewConfig())
    assert demos.obs["feet"].shape == (7, 48) and demos.actions.shape == (7, 12)
    # The flattened stack is frame-major: entries 12 k .. 12 k + 11 are frame k.
    np.testing.assert_allclose(demos.obs["feet"][2].numpy().reshape(4, 12), expected[2], atol=1e-5)
    # Map heights relative to the base z 0.5: -0.5 before 0.55 s (map 0), -0.3 after (map 1), known cells.
    heights = demos.obs["map"][:, 0].numpy()
    known = demos.obs["map"][:, 1].numpy() > 0.99
    assert known[0].mean() > 0.5
    np.testing.assert_allclose(heights[0][known[0]], -0.5, atol=1e-5)
    np.testing.assert_allclose(heights[4][known[4]], -0.3, atol=1e-5)
    v = view_arrays(concat_episodes([a]))
    assert v["view_feet"].shape == (7, 48)
    # The better stack: per frame contact flags LF RF LH RH and (roll, pitch). State t = 0.6 has
    # frames at 0.3, 0.4, 0.5, 0.6: LF flags 1, 1, 0, 0; the other feet always 1; pitch 0.1 rad.
    assert a["extras"].shape == (7, 4, 6)
    np.testing.assert_array_equal(a["extras"][3, :, 0], [1, 1, 0, 0])
    np.testing.assert_array_equal(a["extras"][0, :, 0], [1, 1, 1, 1])
    np.testing.assert_array_equal(a["extras"][:, :, 1:4], 1.0)
    np.testing.assert_allclose(a["extras"][..., 4], 0.0, atol=1e-6)
    np.testing.assert_allclose(a["extras"][..., 5], 0.1, atol=1e-6)
    vp = view_arrays(concat_episodes([a]), stack="q+contact+attitude")
    assert vp["view_feet"].shape == (7, 72)
    np.testing.assert_allclose(vp["view_feet"][3].reshape(4, 18)[:, 12], [1, 1, 0, 0])
    np.savez(tmp_path / "plus.npz", **vp)
    with pytest.raises(ValueError, match="72"):
        load_joint_demos(str(tmp_path / "plus.npz"), ViewConfig(), stack="q")


def test_joint_stack_pads_then_slides():
    s = JointStack(4)
    s.reset(np.zeros(12))
    s.push(np.ones(12))
    v = s.vector().reshape(4, 12)
    np.testing.assert_array_equal(v[:, 0], [0, 0, 0, 1])  # padded with the oldest frame
    for k in (2, 3, 4):
        s.push(np.full(12, float(k)))
    np.testing.assert_array_equal(s.vector().reshape(4, 12)[:, 0], [1, 2, 3, 4])
    with pytest.raises(ValueError):
        s.push(np.full(12, np.nan))


def test_executed_output_is_the_fk_of_each_leg():
    ex = JointExecutor(JointModeConfig())
    ex.reset(Q)
    dq = np.tile([0.02, -0.05, 0.08], 4)
    q_t = ex.target(Q, dq)
    # A reachable Delta q round-trips: FK -> IK gives q + dq, and the feet are the robot model's FK.
    np.testing.assert_allclose(q_t, Q + dq, atol=1e-6)
    for leg in range(4):
        np.testing.assert_allclose(
            ex.last_p_base_feet[leg], fk_leg((Q + dq)[3 * leg : 3 * leg + 3], leg, ANYMAL_B), atol=1e-9
        )
    np.testing.assert_allclose(fk_all(q_t, ANYMAL_B), ex.last_p_base_feet, atol=1e-6)
    # A leg stretched out of reach is pulled toward the nominal foot onto the workspace, within limits.
    q_far = Q.copy()
    q_far[2] = 0.0  # LF knee straight (KFE range starts at 0.05 rad): unreachable
    q_c, p = clamp_to_workspace(q_far, ex.controller)
    lo, hi = ANYMAL_B.joint_limits()
    assert np.all(q_c >= lo - 1e-9) and np.all(q_c <= hi + 1e-9)
    assert is_reachable(fk_leg(q_c[:3], 0, ANYMAL_B), 0, ANYMAL_B)
    nom = nominal_foot_positions(ANYMAL_B)[0]
    d = fk_leg(q_c[:3], 0, ANYMAL_B) - nom
    u = (p[0] - nom) / np.linalg.norm(p[0] - nom)
    assert np.linalg.norm(d - np.dot(d, u) * u) < 1e-6  # on the segment nominal -> wanted point
    np.testing.assert_allclose(q_c[3:], q_far[3:], atol=1e-6)  # other legs untouched


def test_smoothing_anchor_and_interpolation():
    ex = JointExecutor(JointModeConfig(smoothing=0.5, anchor="command", max_abs_delta_rad=0.1))
    ex.reset(Q)
    dq = np.full(12, 0.04)
    q1 = ex.target(Q + 1.0, dq)  # measured q ignored with anchor "command"
    np.testing.assert_allclose(q1, Q + 0.02, atol=1e-6)  # 0.5 * 0.04 + 0.5 * 0
    q2 = ex.target(Q, np.full(12, 1.0))  # clipped to 0.1, then 0.5 * 0.1 + 0.5 * 0.02 = 0.06
    np.testing.assert_allclose(q2, Q + 0.08, atol=1e-6)
    np.testing.assert_allclose(ex.target(Q, np.full(12, np.nan)), q2)  # NaN holds
    steps = interpolate_targets(np.zeros(12), np.full(12, 1.0), 10)
    np.testing.assert_allclose(steps[:, 0], np.arange(1, 11) / 10)


def test_jerk_and_drift_metrics_hand_computed():
    from gail_footstep.evaluation.metrics import EpisodeMonitor, summarize
    from sim_bridge.worlds.geometry import TerrainGeometry
    from sim_bridge.worlds.spec import load_suite

    mon = EpisodeMonitor(TerrainGeometry.from_spec(load_suite(SMOKE).worlds[0]))
    # q_cmd(t) = t^3 on joint 0 (others 0), fed at 100 Hz: the 0.1 s grid keeps t = 0, 0.1, ..., 0.5;
    # the third difference of t^3 on a grid of step T is 6 T^3, so jerk = 6 on joint 0 and 0 on the
    # other 11: RMS over 12 joints = sqrt(36 / 12) = sqrt(3).
    for i in range(51):
        t = i / 100.0
        q = np.zeros(12)
        q[0] = t ** 3
        mon.command(t, q)
    feet = np.zeros((4, 3))
    mon.sample(0.0, np.array([1.0, 0.2, 0.5]), np.array([0, 0, 0, 1.0]), feet, np.zeros(4), False)
    mon.sample(1.0, np.array([1.5, 0.35, 0.5]), np.array([0, 0, 0, 1.0]), feet, np.zeros(4), False)
    r = mon.record(0.0)
    assert r["joint_jerk_rms_rad_s3"] == pytest.approx(np.sqrt(3.0), rel=1e-3)
    assert r["lateral_drift_m"] == pytest.approx(0.15, abs=1e-6)
    assert r["forward_progress_m"] == pytest.approx(0.5, abs=1e-6)
    assert r["lateral_drift_m_per_m"] == pytest.approx(0.3, abs=1e-6)
    # Existing keys unchanged; summary medians added.
    for k in ("name", "traversed", "fell", "stalled", "touchdowns", "sim_time_s"):
        assert k in r
    s = summarize([r, {**r, "joint_jerk_rms_rad_s3": 3.0, "lateral_drift_m_per_m": 0.1}], [])
    assert s["joint_jerk_rms_rad_s3_median"] == pytest.approx((np.sqrt(3.0) + 3.0) / 2, rel=1e-3)
    assert s["lateral_drift_m_per_m_median"] == pytest.approx(0.2)
    # Too few commands: no jerk figure.
    m2 = EpisodeMonitor(mon.geometry)
    m2.command(0.0, np.zeros(12))
    assert m2.smoothness_drift()["joint_jerk_rms_rad_s3"] is None


def test_contact_touchdowns_need_a_swing_of_min_swing_s():
    from gail_footstep.evaluation.metrics import ContactTouchdowns

    td = ContactTouchdowns(threshold_n=2.0, min_swing_s=0.25)
    # 100 Hz: LF off (1 N < 2 N) for 0.10 <= t < 0.40 (0.30 s), RF off for 0.10 <= t < 0.20 (0.10 s).
    down = {}
    for k in range(60):
        t = k / 100.0
        f = np.full(4, 50.0)
        f[0] = 1.0 if 0.10 <= t < 0.40 - 1e-9 else 50.0
        f[1] = 1.0 if 0.10 <= t < 0.20 - 1e-9 else 50.0
        for leg in td.update(t, f):
            down.setdefault(leg, []).append(round(t, 2))
    assert down == {0: [0.4]}  # LF after 0.30 s off; RF's 0.10 s dip is no step


@pytest.fixture(scope="module")
def joint_env():
    from gail_footstep.learning.envs.joint_physics import JointEnvConfig, JointPhysicsEnv

    env = JointPhysicsEnv(JointEnvConfig(suite_path=SMOKE, max_decisions=3))
    yield env
    env.close()


def test_joint_physics_env_passes_the_checker(joint_env):
    from gail_footstep.learning.envs.checker import check_env

    check_env(joint_env, n_steps=3)
    obs, info = joint_env.reset(seed=1)
    assert obs["feet"].shape == (48,) and obs["map"].shape == (2, 100, 10)
    # Standing still (dq = 0) for a decision: commanded target = the measured angles + 0, within limits.
    obs2, r, term, trunc, info = joint_env.step(np.zeros(12, dtype=np.float32))
    assert not term and np.isfinite(r)
    np.testing.assert_allclose(obs2["feet"][:36], obs["feet"][12:], atol=1e-6)  # the stack slid by one frame


def _tiny_view_npz(path, n=64, seed=0):
    rng = np.random.default_rng(seed)
    view = ViewConfig()
    q = np.tile(Q, (n, 4)) + 0.01 * rng.standard_normal((n, 48))
    np.savez(path, view_map=np.zeros((n, *view.map_shape), np.float32), view_feet=q.astype(np.float32),
             action=(0.01 * rng.standard_normal((n, 12))).astype(np.float32), episode=np.arange(n) // 16)


def test_tiny_joint_mode_training_run(tmp_path):
    from gail_footstep.cli import main
    from gail_footstep.learning.joint_policy import JointPolicy, policy_mode
    from gail_footstep.learning.runners import load_policy

    _tiny_view_npz(tmp_path / "demos.npz")
    out = tmp_path / "run"
    rc = main(["train", "--bags", str(tmp_path / "demos.npz"), "--action", "joint", "--algo", "gail", "--out", str(out),
               "--iterations", "1", "--num-steps", "6", "--bc-epochs", "2", "--worlds", SMOKE, "--no-tensorboard",
               "--joint-smoothing", "0.3"])
    assert rc == 0
    payload = load_policy(str(out / "policy.pt"))
    assert policy_mode(payload) == "joint" and payload["joint_mode"]["smoothing"] == 0.3
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["action"] == "joint"
    metrics = json.loads((out / "metrics.json").read_text())
    assert "dq_error_rms_rad" in metrics
    pol = JointPolicy(payload)
    a = pol.action({"map": np.zeros((2, 100, 10), np.float32), "feet": np.tile(Q, 4).astype(np.float32)})
    assert a.shape == (12,) and np.isfinite(a).all()
    # --resume after the end: nothing left to do, same policy.
    assert (
        main(
            [
                "train",
                "--bags",
                str(tmp_path / "demos.npz"),
                "--action",
                "joint",
                "--algo",
                "gail",
                "--out",
                str(out),
                "--iterations",
                "1",
                "--num-steps",
                "6",
                "--bc-epochs",
                "2",
                "--worlds",
                SMOKE,
                "--no-tensorboard",
                "--joint-smoothing",
                "0.3",
                "--resume",
            ]
        )
        == 0
    )


def test_joint_commander_decides_at_10_hz_and_interpolates():
    from gail_footstep.learning.joint_policy import JointCommander

    class _Const:  # a policy stub: always Delta q = 0.01 rad on every joint
        joint, view = JointModeConfig(), ViewConfig()

        def action(self, obs):
            assert obs["feet"].shape == (48,) and obs["map"].shape == (2, 100, 10)
            return np.full(12, 0.01)

    c = JointCommander(_Const())
    E = np.zeros((200, 200))
    cmds = [c.update(k / 100.0, Q, E, (0.0, 0.0), np.array([0.0, 0.0, 0.5])) for k in range(21)]
    assert c.decisions == 2  # at t = 0.1 and 0.2 (t = 0 only starts the clock)
    np.testing.assert_allclose(cmds[9], Q, atol=1e-9)
    np.testing.assert_allclose(cmds[10], Q + 0.001, atol=1e-6)  # first tick after the decision: 1/10 of the way
    np.testing.assert_allclose(cmds[19], Q + 0.01, atol=1e-6)  # target reached after 100 ms
    # No map: no decision, the command is held.
    c2 = JointCommander(_Const())
    assert (
        all(np.allclose(c2.update(k / 100.0, Q, None, None, np.zeros(3)), Q) for k in range(15)) and c2.decisions == 0
    )


def test_better_stack_env_passes_the_checker():
    from gail_footstep.learning.envs.checker import check_env
    from gail_footstep.learning.envs.joint_physics import JointEnvConfig, JointPhysicsEnv

    env = JointPhysicsEnv(
        JointEnvConfig(suite_path=SMOKE, max_decisions=2, joint=JointModeConfig(stack="q+contact+attitude"))
    )
    try:
        check_env(env, n_steps=2)
        obs, _ = env.reset(seed=0)
        frames = obs["feet"].reshape(4, 18)
        np.testing.assert_array_equal(frames[:, 12:16], 1.0)  # standing: all four feet loaded
        assert np.all(np.abs(frames[:, 16:18]) < 0.1)  # level base
    finally:
        env.close()


def test_expert_lead_hands_over_from_the_expert_state():
    from gail_footstep.learning.envs.joint_physics import JointEnvConfig, JointPhysicsEnv

    with pytest.raises(ValueError, match="expert_lead_s"):
        JointEnvConfig(expert_lead_s=-1.0)
    env = JointPhysicsEnv(JointEnvConfig(suite_path=SMOKE, max_decisions=1, expert_lead_s=1.0))
    try:
        obs, _ = env.reset(seed=0)
        assert env.sim.time_s == pytest.approx(1.0, abs=0.011)
        # The executor continues from the expert's last command, not from the spawn pose.
        np.testing.assert_allclose(env.executor.q_cmd, env.sim.joint_targets(), atol=1e-9)
        assert not np.allclose(env.executor.q_cmd, ANYMAL_B.nominal_joint_positions(), atol=1e-3)
    finally:
        env.close()


def test_policy_node_runs_a_joint_checkpoint_alone(tmp_path):
    """footstep_policy_node given a joint policy.pt: /joint_commands on every /joint_states tick
    (decision at 10 Hz), no /footstep_plan. The adapter in-process, its publishers captured."""
    import rclpy
    from sensor_msgs.msg import JointState

    from gail_footstep.cli import main
    from gail_footstep.nodes.footstep_policy_node import FootstepPolicyNode
    from sim_bridge.robot.model import JOINT_NAMES

    _tiny_view_npz(tmp_path / "demos.npz")
    assert main(["train", "--bags", str(tmp_path / "demos.npz"), "--action", "joint", "--algo", "bc", "--out",
                 str(tmp_path / "run"), "--bc-epochs", "1", "--no-tensorboard"]) == 0
    # joint targets are not (x, z) pairs: the joint command's BC loss is the squared error
    assert json.loads((tmp_path / "run" / "config.json").read_text())["bc"]["loss"] == "mse"
    rclpy.init(args=["--ros-args", "-p", f"policy:={tmp_path / 'run' / 'policy.pt'}", "-p", f"suite:={SMOKE}"])
    try:
        node = FootstepPolicyNode()
        sent, plans = [], []
        node.pub_cmd.publish = sent.append
        node.pub_plan.publish = plans.append
        node.p_base, node.q_base = np.array([0.9, 0.0, 0.45]), np.array([0.0, 0.0, 0.0, 1.0])
        node.map = (np.zeros((200, 200)), (0.9, 0.0), 0.0)
        for k in range(12):
            msg = JointState()
            msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k * 10_000_000
            msg.name, msg.position = list(JOINT_NAMES), [float(v) for v in Q]
            node._on_joints(msg)
        assert len(sent) == 12 and not plans
        assert node.joint.decisions == 1  # t = 0.1 s
        q_cmd = np.array(sent[-1].position)
        assert np.all(np.isfinite(q_cmd)) and list(sent[-1].name) == list(JOINT_NAMES)
        np.testing.assert_allclose(np.array(sent[5].position), Q, atol=1e-9)  # before the first decision: hold
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
