"""Learning core: hand-computed losses, GAE closed form, the policy view, envs under the checker,
determinism, checkpoints / resume, and GAIL against its no-demonstration control."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from gail_footstep.learning.algorithms.gail import discriminator_loss, gail_reward, gradient_penalty
from gail_footstep.learning.models.distributions import gaussian_kl
from gail_footstep.learning.envs.checker import check_env
from gail_footstep.learning.envs.toy import EXPERT_A, EXPERT_B, LinearExpertEnv
from gail_footstep.learning.observation import ViewConfig, policy_view
from gail_footstep.learning.runners import (
    CheckpointError,
    Runner,
    TrainConfig,
    load_checkpoint,
    load_policy,
    save_atomic,
)
from gail_footstep.learning.algorithms import GAILConfig, PPOConfig, BCConfig
from gail_footstep.learning.storage import DemoSet, compute_gae
from gail_footstep.learning.utils import collect_expert_pairs

torch.set_num_threads(1)


# ----------------------------------------------------------------------------- hand-computed losses
def test_discriminator_loss_matches_hand_values():
    # f_E = (0, ln 3): softplus(-0) = ln 2, softplus(-ln 3) = ln(1 + 1/3); f_pi = (0,): softplus(0) = ln 2.
    loss = discriminator_loss(torch.tensor([0.0, math.log(3.0)]), torch.tensor([0.0]))
    assert float(loss) == pytest.approx(0.5 * (math.log(2) + math.log(4 / 3)) + math.log(2), abs=1e-6)
    # Expert label 1: a confident, correct D has a small loss; swapping the classes makes it large.
    good = discriminator_loss(torch.tensor([5.0]), torch.tensor([-5.0]))
    bad = discriminator_loss(torch.tensor([-5.0]), torch.tensor([5.0]))
    assert float(good) == pytest.approx(2 * math.log1p(math.exp(-5)), abs=1e-6) and float(bad) > 9.9



class _Norm:
    """The one part of an ActorCritic that mean_loss uses: the action normaliser."""

    def __init__(self, mean, std):
        from gail_footstep.learning.models.normalizer import Normalizer

        self.act_norm = Normalizer(len(mean))
        self.act_norm.mean.copy_(torch.tensor(mean))
        self.act_norm.std.copy_(torch.tensor(std))


def test_bc_losses_match_hand_values():
    from gail_footstep.learning.algorithms.bc import mean_loss as imitation_loss

    ac = _Norm([0.1, 0.0, 0.2, -0.1], [0.1, 0.05, 0.2, 0.1])
    # mu_u = (1, 2, 0, -1) -> a_pi = mean + std u = (0.2, 0.1, 0.2, -0.2) [m]; expert (0.23, 0.06, 0.2, -0.2):
    # leg 0 off by (-3, 4) cm -> 5 cm, leg 1 by 0 -> 0.01 cm (eps = 0.01 cm); the mean over legs 2.505 cm.
    mu_u = torch.tensor([[1.0, 2.0, 0.0, -1.0]])
    a_e = torch.tensor([[0.23, 0.06, 0.2, -0.2]])
    assert float(imitation_loss(ac, mu_u, a_e, "distance")) == pytest.approx(0.5 * (5.0 + 0.01), abs=1e-4)
    # mse in normalised units: u_E = ((0.23 - 0.1) / 0.1, 0.06 / 0.05, 0, -1) = (1.3, 1.2, 0, -1);
    # (1 - 1.3)^2 + (2 - 1.2)^2 = 0.09 + 0.64
    assert float(imitation_loss(ac, mu_u, a_e, "mse")) == pytest.approx(0.73, abs=1e-5)
    with pytest.raises(ValueError, match="loss"):
        imitation_loss(ac, mu_u, a_e, "l3")
    with pytest.raises(ValueError, match="loss"):
        BCConfig(loss="huber")


def test_bc_distance_loss_fits_the_median_foothold_where_mse_fits_the_mean():
    # One state, three expert labels for one leg: the foot kept twice (0, 0) and stepped 0.3 m once.
    # The distance loss's minimiser is the median, (0, 0); mse's the mean, (0.1, 0), 10 cm from
    # both kinds of label. This is why BC on the recorded sets (the expert keeps a foot in ~40 %
    # of them) regresses with the distance loss.
    from gail_footstep.learning.algorithms.bc import check_loss
    from gail_footstep.learning.algorithms.bc import mean_loss as imitation_loss

    ac = _Norm([0.0, 0.0], [1.0, 1.0])
    a_e = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.3, 0.0]])
    fits = {}
    for loss in ("distance", "mse"):
        mu = torch.zeros(1, 2, requires_grad=True)
        with torch.no_grad():
            mu[0, 0] = 0.15
        opt = torch.optim.Adam([mu], lr=3e-3)
        for _ in range(2000):
            opt.zero_grad()
            imitation_loss(ac, mu.expand(3, 2), a_e, loss).backward()
            opt.step()
        fits[loss] = mu.detach()[0].numpy()
    assert abs(fits["distance"][0]) < 0.005 and abs(fits["mse"][0] - 0.1) < 0.005
    with pytest.raises(ValueError, match="pairs"):
        check_loss("distance", 3)

def test_gradient_penalty_matches_hand_values():
    w, v = torch.tensor([1.0, -2.0]), torch.tensor([3.0])
    x, a = torch.randn(5, 2), torch.randn(5, 1)
    # Linear f = w.x + v.a: grad = (w, v) for every sample -> ||w||^2 + ||v||^2 = 1 + 4 + 9.
    gp = gradient_penalty(lambda x_, a_: x_ @ w + a_ @ v, [x, a])
    assert float(gp) == pytest.approx(14.0, abs=1e-5)
    # Quadratic f = sum x^2: grad 2x -> mean_i 4 ||x_i||^2 (penalty taken at the given, expert, inputs).
    gp2 = gradient_penalty(lambda x_: (x_**2).sum(-1), [x])
    assert float(gp2.detach()) == pytest.approx(float((4 * (x**2).sum(-1)).mean()), rel=1e-5)


def test_gail_reward_is_bounded_minus_log_one_minus_D():
    r = gail_reward(torch.tensor([0.0, -20.0, 20.0]), reward_eps=0.01)
    assert float(r[0]) == pytest.approx(math.log(2), abs=1e-6)  # D = 1/2 -> -log(1/2)
    assert 0.0 <= float(r[1]) < 1e-6  # policy-like -> 0
    assert float(r[2]) == pytest.approx(-math.log(0.01), abs=1e-5)  # clipped at r_max


def test_gaussian_kl_hand_value():
    # KL(N(0,1) || N(1,2)) = log 2 + (1 + 1) / 8 - 1/2 per dimension.
    kl = gaussian_kl(torch.zeros(1, 1), torch.ones(1, 1), torch.ones(1, 1), 2 * torch.ones(1, 1))
    assert float(kl) == pytest.approx(math.log(2) + 0.25 - 0.5, abs=1e-6)


# ----------------------------------------------------------------------------- GAE
def test_gae_closed_form_constant_reward():
    T, g, lam = 6, 0.9, 0.8
    z = torch.zeros(T)
    adv, ret = compute_gae(torch.ones(T), z, z, z, z, torch.tensor(0.0), g, lam)
    # delta_t = 1, A_t = sum_{k < T - t} (g lam)^k = (1 - (g lam)^(T - t)) / (1 - g lam)
    expected = [(1 - (g * lam) ** (T - t)) / (1 - g * lam) for t in range(T)]
    assert np.allclose(adv.numpy(), expected, atol=1e-6) and torch.equal(adv, ret)


def test_gae_termination_and_truncation_bootstrap():
    g, lam = 0.5, 1.0
    values = torch.tensor([1.0, 2.0, 4.0])
    rewards = torch.tensor([1.0, 1.0, 1.0])
    term, trunc = torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 1.0, 0.0])
    boot = torch.tensor([0.0, 10.0, 0.0])
    adv, _ = compute_gae(rewards, values, term, trunc, boot, torch.tensor(8.0), g, lam)
    # t=0 terminated: A = 1 - 1 = 0. t=1 truncated: A = 1 + 0.5*10 - 2 = 4 (no flow from t=2).
    # t=2: A = 1 + 0.5*8 - 4 = 1.
    assert adv.tolist() == pytest.approx([0.0, 4.0, 1.0])


# ----------------------------------------------------------------------------- the policy view
def _ramp_map(cx: float, cy: float, n: int = 200, res: float = 0.02):
    x_min = cx - 0.5 * n * res
    xs = x_min + (np.arange(n) + 0.5) * res
    return np.repeat(xs[:, None], n, axis=1).astype(np.float32)  # h(x, y) = x


def test_policy_view_interpolates_a_ramp_exactly_and_masks_unknown():
    cfg = ViewConfig()
    E = _ramp_map(1.0, 0.0)
    E[:, :100] = np.nan  # y < 0 unknown
    p_base = np.array([1.013, 0.0, 1.213])
    v = policy_view(E, (1.0, 0.0), p_base, np.zeros(8), cfg)
    assert v["map"].shape == (2, 100, 10) and v["map"].dtype == np.float32
    # Row i centre x_i = 1.013 - 0.8 + (i + 0.5) 0.02; height = x_i - 1.213 (linear interpolation is exact).
    xi = 1.013 - 0.8 + (np.arange(100) + 0.5) * 0.02
    assert np.allclose(v["map"][0, :, 5:], (xi - 1.213)[:, None], atol=1e-5)
    assert np.all(v["map"][1, :, 5:] == 1.0) and np.all(v["map"][1, :, :5] == 0.0)
    assert np.all(v["map"][0, :, :5] == 0.0)
    with pytest.raises(ValueError):
        policy_view(E, (1.0, 0.0), np.array([np.nan, 0, 0]), np.zeros(8), cfg)


def _step_map(profile) -> np.ndarray:
    """(200, 200) map centred on (1, 0) (x_min = -1), height profile(x of the row centre) per row."""
    xs = -1.0 + (np.arange(200) + 0.5) * 0.02
    return np.repeat(np.asarray([profile(x) for x in xs], dtype=float)[:, None], 200, axis=1)


def test_lift_to_map_surface_known_and_unknown_cells():
    from gail_footstep.learning.footholds import TargetHeightConfig, lift_to_map_surface

    E = _step_map(lambda x: 0.2 if x < 1.5 else np.nan)
    t = np.array([[1.0, 0.0, 0.28], [1.2, 0.0, 0.19], [1.6, 0.0, 0.1], [1.4, 0.0, 0.1]])
    cfg = TargetHeightConfig(known_margin_m=0.01, unknown_bias_m=0.03, max_disagreement_m=0.06)
    out = lift_to_map_surface(t, E, (1.0, 0.0), config=cfg)
    # known and within 6 cm of the map surface 0.231: z = 0.2 + r (0.031) + 0.01, high or low z
    # alike; unknown (x 1.6): z + 0.03; known but 13 cm off (x 1.4, unreliable): z + 0.03.
    assert np.allclose(out[:, 2], [0.241, 0.241, 0.13, 0.13]) and np.array_equal(out[:, :2], t[:, :2])
    nan = lift_to_map_surface(np.array([[np.nan, 0.0, 0.1]] * 4), E, (1.0, 0.0), config=cfg)
    assert np.isnan(nan[:, 0]).all() and np.all(nan[:, 2] == 0.1)  # non-finite rows untouched


def test_lift_to_map_surface_takes_the_lower_tread_in_a_downward_shadow():
    from gail_footstep.learning.footholds import TargetHeightConfig, lift_to_map_surface

    # Going down: known 0.15 up to 1.30 (the upper tread), the laser's shadow 1.30-1.50, the lower
    # tread seen from 1.50 on at 0.0. A target at 1.40 (in the shadow) with the policy's z 0.30:
    # shadow rule on -> z = 0.0 + r (0.031) + 0.01 = 0.041; off -> the policy's z + 0.03 = 0.33.
    E = _step_map(lambda x: 0.15 if x < 1.30 else (np.nan if x < 1.50 else 0.0))
    feet = np.array([[1.10, 0.1, 0.181], [1.10, -0.1, 0.181], [0.6, 0.1, 0.181], [0.6, -0.1, 0.181]])
    t = np.array([[1.40, 0.0, 0.30]] * 4)
    on = lift_to_map_surface(t, E, (1.0, 0.0), config=TargetHeightConfig(shadow_ahead_m=0.3), p_odom_feet=feet)
    off = lift_to_map_surface(t, E, (1.0, 0.0), config=TargetHeightConfig(shadow_ahead_m=0.0), p_odom_feet=feet)
    assert np.allclose(on[:, 2], 0.041) and np.allclose(off[:, 2], 0.33)
    # The lower cell 0.10 m ahead of 1.40 is beyond a 0.05 m shadow window: the policy's z again.
    near = lift_to_map_surface(t, E, (1.0, 0.0), config=TargetHeightConfig(shadow_ahead_m=0.05), p_odom_feet=feet)
    assert np.allclose(near[:, 2], 0.33)
    # An unknown cell with the floor continuing (nothing lower ahead): the height behind (0.15).
    E2 = _step_map(lambda x: 0.15 if x < 1.30 else np.nan)
    cont = lift_to_map_surface(t, E2, (1.0, 0.0), config=TargetHeightConfig(), p_odom_feet=feet)
    assert np.allclose(cont[:, 2], 0.15 + 0.031 + 0.01)
    with pytest.raises(ValueError, match="shadow_ahead_m"):
        TargetHeightConfig(shadow_ahead_m=-0.1)


# ----------------------------------------------------------------------------- envs
def test_toy_env_passes_checker():
    check_env(LinearExpertEnv())


@pytest.fixture(scope="module")
def fast_env():
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv

    from gail_footstep.learning.envs.fast_check import FastCheckConfig

    # Raw targets, strict checks (no controller fix-ups), so a riser target is infeasible.
    return FastFootstepEnv(FastEnvConfig(suite_path="worlds/smoke.yaml", max_sets=8,
                                         check=FastCheckConfig(controller_rules=False)))


def test_fast_env_passes_checker(fast_env):
    check_env(fast_env, n_steps=4)


def test_fast_env_expert_step_is_feasible_and_a_riser_step_is_not(fast_env):
    obs, _ = fast_env.reset(seed=0)
    a = fast_env.expert_action()
    _, r, term, _, info = fast_env.step(a)
    assert not term and info["reason"] == "" and r > 0.05  # the base advanced
    # Put LF 5 cm below the surface under its target (raw targets, not decoded onto the map):
    # inside the terrain -> infeasible, terminated.
    from gail_footstep.learning.footholds import targets_from_action

    bad = np.zeros(8, dtype=np.float32)
    bad[0], bad[1] = 0.1, -0.05
    _, r, term, trunc, info = fast_env.step_targets(targets_from_action(bad, fast_env.feet, fast_env.yaw_rad))
    assert term and not trunc and "inside the terrain" in info["reason"] and r == 0.0


def test_fast_env_controller_rules_keep_a_riser_target_like_physics():
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.envs.fast_check import FastCheckConfig

    from gail_footstep.learning.footholds import targets_from_action

    env = FastFootstepEnv(FastEnvConfig(suite_path="worlds/smoke.yaml", max_sets=8,
                                        check=FastCheckConfig(controller_rules=True)))
    env.reset(seed=0)
    feet0 = env.feet.copy()
    bad = env.expert_action()
    bad[1] = -0.05  # LF 5 cm below the surface: the controller keeps that foot, the others step
    _, r, term, _, info = env.step_targets(targets_from_action(bad, env.feet, env.yaw_rad))
    assert not term and info["reason"] == ""
    assert np.array_equal(env.feet[0], feet0[0]) and np.all(env.feet[1:, 0] > feet0[1:, 0])


@pytest.mark.parametrize("survey_pitch", [0.0, 0.25])
def test_fast_env_reset_scans_the_controllers_start_up_survey(survey_pitch):
    """test.yaml down04: LF starts 0.17 m before the first downward edge (x = 1.71). Standing, the
    scan line lies ~0.4 m ahead of the front feet and the map knows nothing of the floor ahead of
    LF nor of the first lower tread's near half; the survey's pitch-down (0.25 rad) sweeps them:
    the floor (0.0 m) 0.10 m ahead of LF and the first tread (-0.138 m) at x = 1.85."""
    from gail_footstep.gait.controller import ControllerConfig
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv

    env = FastFootstepEnv(FastEnvConfig(suite_path="worlds/test.yaml"),
                          controller=ControllerConfig(survey_pitch_rad=survey_pitch))
    env.reset(seed=0, options={"world": "down04_r138t341s6"})
    x_lf, y = float(env.feet[0, 0]), float(env.p_base[1])
    assert 1.71 - x_lf == pytest.approx(0.17, abs=0.01)
    z_floor, z_tread = float(env.map.height_at(x_lf + 0.10, y)), float(env.map.height_at(1.85, y))
    if survey_pitch == 0.0:
        assert np.isnan(z_floor) and np.isnan(z_tread)
    else:
        assert z_floor == pytest.approx(0.0, abs=0.02) and z_tread == pytest.approx(-0.138, abs=0.02)


def test_fast_eval_expert_record_has_the_physics_keys(fast_env):
    from gail_footstep.learning import fast_eval

    rec, mon = fast_eval.run_episode_fast(fast_env, "smoke_updown", fast_eval.expert_planner, max_sim_time_s=30.0)
    # The physics path's record keys (EpisodeMonitor.record) plus why it ended and how many sets.
    assert set(mon.record(0.0)) | {"reason", "sets"} == set(rec)
    assert rec["sets"] == len(mon.touchdowns) // 4 and rec["touchdowns"] == len(mon.touchdowns) > 0
    assert not rec["fell"] and rec["min_edge_distance_m"] >= 0.04  # the expert keeps 7.5 cm


@pytest.mark.slow
def test_physics_env_passes_checker():
    from gail_footstep.learning.envs.physics import PhysicsEnvConfig, PhysicsFootstepEnv

    env = PhysicsFootstepEnv(PhysicsEnvConfig(suite_path="worlds/smoke.yaml", warm_up_s=0.05, max_sets=2))
    try:
        check_env(env, n_steps=1)
    finally:
        env.close()


@pytest.mark.slow
def test_physics_env_on_the_map_gives_the_controller_the_maps_staircase_not_the_world():
    """controller_terrain "map" (the graph's way): at each set the controller's height_fn is the
    staircase fitted to the env's own map (no world geometry); "world" keeps the exact geometry."""
    from gail_footstep.evaluation.inproc import EpisodeConfig
    from gail_footstep.learning.envs.physics import PhysicsEnvConfig, PhysicsFootstepEnv

    env = PhysicsFootstepEnv(PhysicsEnvConfig(suite_path="worlds/smoke.yaml", controller_terrain="map"))
    try:
        env.reset(seed=0)
        for _ in range(3):
            env.step_targets(env.planner.plan(env.feet, env.p_base, env.yaw_rad))
        fn = env.ctrl.height_fn
        assert fn is not None and getattr(fn, "__self__", None) is not env.geometry and env.terrain.fits >= 3
        # under the feet the fitted surface is the world's within the map's noise
        x, y = np.array([float(np.mean(env.feet[:, 0]))]), np.zeros(1)
        z_world = float(np.asarray(env.geometry.height_at(x, y)).reshape(-1)[0])
        assert abs(float(np.asarray(fn(x, y)).reshape(-1)[0]) - z_world) < 0.02
    finally:
        env.close()
    world = PhysicsFootstepEnv(PhysicsEnvConfig(suite_path="worlds/smoke.yaml", warm_up_s=0.05))
    try:
        world.reset(seed=0)
        assert world.ctrl.height_fn.__self__ is world.geometry and world.terrain is None
    finally:
        world.close()
    with pytest.raises(ValueError, match="controller_terrain"):
        EpisodeConfig(controller_terrain="exact")


# ----------------------------------------------------------------------------- runner
def _toy_demos(control: bool = False, episodes: int = 32) -> DemoSet:
    d = collect_expert_pairs(LinearExpertEnv(), episodes, seed=100)
    if control:
        d["action"] = np.random.default_rng(1).uniform(-1, 1, d["action"].shape).astype(np.float32)
    return DemoSet({"feet": torch.as_tensor(d["view_feet"])}, torch.as_tensor(d["action"]), d["episode"])


def _toy_cfg(**kw) -> TrainConfig:
    base = dict(seed=0, iterations=3, num_steps=64, bc_warm_start=True, init_log_std=-0.5, hidden=16,
                holdout_fraction=0.2, checkpoint_every=1, bc=BCConfig(epochs=2, batch_size=64),
                ppo=PPOConfig(gamma=0.5, learning_rate=1e-3, entropy_coef=0.0, epochs=2, num_minibatches=2),
                gail=GAILConfig(grad_penalty=1.0, d_epochs=1, d_minibatches=2))
    base.update(kw)
    return TrainConfig(**base)


def _params(runner) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1) for p in runner.ac.parameters()])


def test_same_seed_same_result(tmp_path):
    a = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), str(tmp_path / "a"), tensorboard=False, progress=False)
    b = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), str(tmp_path / "b"), tensorboard=False, progress=False)
    a.train(), b.train()
    assert torch.equal(_params(a), _params(b))
    c = Runner(
        _toy_cfg(seed=1), _toy_demos(), LinearExpertEnv(), str(tmp_path / "c"), tensorboard=False, progress=False
    )
    c.train()
    assert not torch.equal(_params(a), _params(c))


def test_resume_after_kill_equals_uninterrupted_run(tmp_path):
    full = Runner(
        _toy_cfg(), _toy_demos(), LinearExpertEnv(), str(tmp_path / "full"), tensorboard=False, progress=False
    )
    full.train()
    out = str(tmp_path / "killed")
    first = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    assert first.train(stop_after=3) == {"stopped_at": 3}  # 2 BC epochs + 1 GAIL iteration
    again = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    again.train(resume=True)
    assert torch.equal(_params(full), _params(again))
    # The final policy loads with weights_only=True; the checkpoint of another config is refused.
    payload = torch.load(f"{out}/policy.pt", weights_only=True)
    assert payload["format"] == "gail_footstep.policy" and load_policy(f"{out}/policy.pt")["algo"] == "gail"
    other = Runner(_toy_cfg(iterations=5), _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    with pytest.raises(CheckpointError, match="different configuration"):
        other.train(resume=True)


def test_corrupt_or_foreign_checkpoint_gives_clear_error(tmp_path):
    p = tmp_path / "bad.pt"
    p.write_bytes(b"not a torch file at all")
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(str(p))
    save_atomic({"format": "gail_footstep.checkpoint", "version": 999}, str(tmp_path / "v.pt"))
    with pytest.raises(CheckpointError, match="version 999"):
        load_checkpoint(str(tmp_path / "v.pt"))
    with pytest.raises(CheckpointError, match="expected format"):
        load_policy(str(tmp_path / "v.pt"))
    assert not list(tmp_path.glob(".tmp_*"))  # atomic writes leave no temporaries


def _expert_error(runner) -> float:
    s = torch.rand(2000, 2, generator=torch.Generator().manual_seed(5)) * 2 - 1
    a_star = s @ torch.tensor(EXPERT_A, dtype=torch.float32).T + torch.tensor(EXPERT_B, dtype=torch.float32)
    with torch.no_grad():
        return float((runner.ac.act_mean({"feet": s}) - a_star).norm(dim=1).mean())


def test_gail_recovers_the_expert_and_the_no_demo_control_does_not(tmp_path):
    # Fixed-horizon toy task: only the demonstrations carry the answer a* = A s + b.
    errs = {}
    for control in (False, True):
        cfg = _toy_cfg(iterations=30, num_steps=256, bc_warm_start=False, hidden=32, holdout_fraction=0.0,
                       checkpoint_every=1000, ppo=PPOConfig(gamma=0.5, learning_rate=1e-3, entropy_coef=0.0),
                       gail=GAILConfig(grad_penalty=1.0, d_epochs=2, instance_noise=0.0))
        r = Runner(
            cfg, _toy_demos(control), LinearExpertEnv(), str(tmp_path / str(control)), tensorboard=False, progress=False
        )
        e0 = _expert_error(r)
        r.train()
        errs[control] = (e0, _expert_error(r))
    (g0, g1), (c0, c1) = errs[False], errs[True]
    assert g1 < 0.5 * g0, errs  # GAIL: error at least halved
    assert c1 > 0.8 * c0, errs  # control: no better than where it started


def test_bc_keep_best_ends_on_the_epoch_with_the_lowest_heldout_error(tmp_path):
    finals = {}
    for keep in (True, False):
        cfg = _toy_cfg(
            algo="bc", holdout_fraction=0.25, bc=BCConfig(epochs=8, batch_size=16, learning_rate=0.1, keep_best=keep)
        )
        r = Runner(cfg, _toy_demos(), None, str(tmp_path / str(keep)), tensorboard=False, progress=False)
        metrics = r.train()
        curve = [h["charts/foothold_error_median_cm"] for h in r.history]
        finals[keep] = (metrics["foothold_error_median_cm"], curve)
    best, curve = finals[True]
    assert best == pytest.approx(min(curve), abs=1e-9)
    last, curve_off = finals[False]
    assert last == pytest.approx(curve_off[-1], abs=1e-9)
    assert curve == curve_off  # same seed, same epochs: only the final choice differs
    assert min(curve) < curve[-1] - 1e-6  # (the lr makes the curve non-monotonic: the test can fail)


def test_ppo_aux_loss_is_added_to_every_minibatch(tmp_path):
    from gail_footstep.learning.algorithms import PPO
    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.storage import RolloutStorage

    def rollout():
        st = RolloutStorage(16, {"feet": (2,)}, 2)
        g = torch.Generator().manual_seed(3)
        for _ in range(16):
            o = {"feet": torch.randn(2, generator=g)}
            u = torch.randn(2, generator=g)
            st.add(o, u, torch.tensor(-1.0), torch.tensor(0.0), torch.cat([torch.zeros(2), torch.ones(2)]),
                   float(torch.rand(1, generator=g)), False, False, 0.0)
        st.compute_returns(torch.tensor(0.0), 0.9, 0.9)
        return st

    cfg = PPOConfig(epochs=2, num_minibatches=2, desired_kl=0.0, learning_rate=1e-2)
    runs = {}
    for name in ("none", "constant", "shrink_std"):
        torch.manual_seed(0)
        ac = ActorCritic(2, 2, None, 8, -0.5)
        ppo = PPO(ac, cfg)
        aux = {"none": None, "constant": lambda n: torch.tensor(2.5),
               "shrink_std": lambda n: 100.0 * ac.log_std.sum()}[name]
        stats = ppo.update(rollout(), torch.Generator().manual_seed(1), aux)
        runs[name] = (stats, ac.log_std.detach().clone(), torch.cat([p.detach().reshape(-1) for p in ac.parameters()]))
    assert runs["none"][0]["aux"] == 0.0 and runs["constant"][0]["aux"] == pytest.approx(2.5)
    assert torch.equal(runs["none"][2], runs["constant"][2])  # a constant has no gradient
    assert torch.all(runs["shrink_std"][1] < runs["none"][1])  # the aux gradient acts on the update


def test_per_leg_actor_reads_the_profile_ahead_of_each_foot_hand_values():
    from gail_footstep.learning.models import ActorCritic, PerLegActor

    view = ViewConfig().to_dict()
    net = PerLegActor(view, hidden=8)
    # View rows r at x_rel = -0.8 + (r + 0.5) 0.02: a step of 0.1 m (re the base) at x_rel 0.5, known
    # everywhere except rows >= 90 (x_rel >= 1.0).
    x_rel = -0.8 + (np.arange(100) + 0.5) * 0.02
    vm = np.zeros((1, 2, 100, 10), dtype=np.float32)
    vm[0, 0] = np.where(x_rel > 0.5, 0.1, 0.0)[:, None]
    vm[0, 1] = np.where(np.arange(100) < 90, 1.0, 0.0)[:, None]
    vm[0, 0, 90:] = 0.0
    # LF on a view row centre (x 0.45: w = 0), RF half a cell on (x 0.46: w = 0.5), hind feet at -0.45; z -0.4.
    feet = torch.tensor([[0.45, -0.4, 0.46, -0.4, -0.45, -0.4, -0.45, -0.4]])
    prof = net.profiles(torch.as_tensor(vm), feet)  # (1, 4, 2 ch, 2 cols, 45 rows: k = -10..34)
    assert prof.shape == (1, 4, 2, 2, 45)
    k = np.arange(-10, 35)
    lf = prof[0, 0, 0, 0].numpy()
    # LF: row 62 + k at x 0.45 + 0.02 k; height re the foot = h + 0.4, 0 where unknown (row >= 90: k >= 28)
    want = np.where(k >= 28, 0.0, np.where(0.45 + 0.02 * k > 0.5, 0.5, 0.4))
    assert np.allclose(lf, want, atol=1e-6)
    assert np.allclose(prof[0, 0, 1, 0].numpy(), np.where(k >= 28, 0.0, 1.0))
    # RF half a cell on: at k = 2 the mean of the rows at x 0.49 (0) and 0.51 (0.1): 0.05 + 0.4
    assert prof[0, 1, 0, 1, 12].item() == pytest.approx(0.45, abs=1e-6)
    # wired into the actor-critic (footstep mode only)
    ac = ActorCritic(8, 8, (2, 100, 10), 16, actor="per_leg", view=view)
    mu = ac.mean_u({"map": torch.as_tensor(vm), "feet": feet})
    assert mu.shape == (1, 8)
    with pytest.raises(ValueError, match="per_leg"):
        ActorCritic(48, 12, (2, 100, 10), 16, actor="per_leg", view=view)


def test_resume_at_the_stop_unit_returns_without_training(tmp_path):
    out = str(tmp_path / "run")
    first = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    assert first.train(stop_after=3) == {"stopped_at": 3}
    again = Runner(_toy_cfg(), _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    assert again.train(resume=True, stop_after=3) == {"stopped_at": 3}
    assert again.done_units == 3 and torch.equal(_params(first), _params(again))  # restored, not advanced


# ----------------------------------------------------------------------------- DAgger
def _refused_action(env, obs):
    a = env.expert_action()
    a[0] = 0.6  # LF 0.6 m on: beyond the controller's longest step, infeasible in the strict env
    return a


def test_dagger_a_learner_refused_at_every_set_is_taken_over_so_its_pairs_are_the_experts(fast_env):
    from gail_footstep.learning.utils import collect_dagger_pairs

    expert = collect_expert_pairs(fast_env, 1, seed=7, worlds=["smoke_updown"])
    pairs, stats = collect_dagger_pairs(fast_env, lambda obs: _refused_action(fast_env, obs), 1, seed=7,
                                        worlds=["smoke_updown"])
    # max_sets = 8 truncates both episodes before the goal: 8 sets, every one taken over.
    assert stats["sets"] == 8 and stats["takeovers"] == 8 and stats["learner_success"] == 0
    assert np.array_equal(pairs["action"], expert["action"]) and np.array_equal(pairs["view_feet"], expert["view_feet"])
    assert np.array_equal(pairs["view_map"], expert["view_map"])


def test_dagger_the_expert_takes_over_a_stalling_learner(fast_env):
    from gail_footstep.learning.utils import collect_dagger_pairs

    expert = collect_expert_pairs(fast_env, 1, seed=7, worlds=["smoke_updown"])
    # Standing still (zero displacement) is feasible and makes no progress: after stall_sets = 3
    # such sets the expert runs one, so the 8 sets (max_sets) are learner x3, expert, learner x3,
    # expert, every state labelled by the expert.
    pairs, stats = collect_dagger_pairs(fast_env, lambda obs: np.zeros(8, np.float32), 1, seed=7,
                                        worlds=["smoke_updown"], stall_sets=3)
    assert stats["sets"] == 8 and stats["stall_takeovers"] == 2 and stats["takeovers"] == 0
    assert len(pairs["action"]) == 8 and stats["learner_success"] == 0
    # The start state is the expert's own, with its label; the learner's sets keep the feet (the
    # base shifts with the crawl's weight shifts: the feet vector is base-relative); the expert's
    # sets walk the robot on.
    assert np.array_equal(pairs["action"][0], expert["action"][0]) and np.array_equal(
        pairs["view_feet"][0], expert["view_feet"][0]
    )
    rel = pairs["view_feet"].reshape(8, 4, 2)
    assert np.allclose(np.diff(rel[:4, :, 0], axis=1), np.diff(rel[0, :, 0])[None], atol=1e-6)  # feet kept x0..x3
    x_start = fast_env.geometry.start_pose.x
    assert fast_env.p_base[0] - x_start > 0.2  # the two expert sets walked on (~0.15 m each)
    # The expert as the learner: never taken over, the same pairs as the expert's own episode.
    pairs, stats = collect_dagger_pairs(fast_env, lambda obs: fast_env.expert_action(), 1, seed=7,
                                        worlds=["smoke_updown"])
    assert stats["takeovers"] == 0 and stats["stall_takeovers"] == 0
    assert np.array_equal(pairs["action"], expert["action"])


def test_runner_trains_on_all_pairs_and_scores_on_a_given_heldout_set(tmp_path):
    demos, held = _toy_demos(episodes=8), _toy_demos(episodes=3)
    runner = Runner(_toy_cfg(algo="bc"), demos, None, str(tmp_path), tensorboard=False, progress=False, heldout=held)
    assert len(runner.train_demos) == len(demos) and len(runner.heldout) == len(held)
    m = runner.train()
    assert m["train_pairs"] == len(demos) and m["heldout_pairs"] == len(held)


def test_train_command_takes_the_bc_loss(tmp_path):
    """`train --algo bc` on a tiny footstep view file: the distance loss by default, `--bc-loss mse`
    on request, each written to RUN/config.json."""
    from gail_footstep.cli import main as cli_main

    rng = np.random.default_rng(0)
    n, view = 32, ViewConfig()
    feet = np.tile([0.3, -0.45, 0.3, -0.45, -0.3, -0.45, -0.3, -0.45], (n, 1)) + 0.01 * rng.standard_normal((n, 8))
    np.savez(tmp_path / "demos.npz", view_map=np.zeros((n, *view.map_shape), np.float32),
             view_feet=feet.astype(np.float32), action=(0.1 * rng.standard_normal((n, 8))).astype(np.float32),
             episode=np.arange(n) // 8)
    for extra, loss in (([], "distance"), (["--bc-loss", "mse"], "mse")):
        out = tmp_path / loss
        assert cli_main(["train", "--bags", str(tmp_path / "demos.npz"), "--algo", "bc", "--actor", "per_leg",
                         "--bc-epochs", "1", "--out", str(out), "--no-tensorboard"] + extra) == 0
        assert json.loads((out / "config.json").read_text())["bc"]["loss"] == loss

def test_dagger_command_aggregates_learner_states_and_writes_a_policy(tmp_path):
    """`gail-footstep dagger` end to end on the smoke suite: one round of one episode after BC on
    a 2-episode expert fixture; the aggregate holds that round's pairs and the final BC policy
    loads (weights_only)."""
    from gail_footstep.cli import main as cli_main
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.runners.checkpoint import load_policy
    from gail_footstep.learning.storage import load_demos
    from gail_footstep.learning.utils import save_view_npz

    env = FastFootstepEnv(FastEnvConfig(suite_path="worlds/smoke.yaml", max_sets=6))
    bags = save_view_npz(str(tmp_path / "demos.npz"), collect_expert_pairs(env, 2, seed=3))
    out = tmp_path / "run"
    assert cli_main(["dagger", "--bags", bags, "--out", str(out), "--rounds", "1", "--episodes", "1",
                     "--bc-epochs", "1", "--worlds", "worlds/smoke.yaml"]) == 0
    log = json.loads((out / "dagger.json").read_text())
    r0, r1 = log["rounds"]
    agg = load_demos(str(out / "dagger.npz"))
    assert r0["new_pairs"] == r0["aggregated_pairs"] == len(agg) > 0
    assert r1["train_pairs"] == r0["train_pairs"] + len(agg)  # round 1 trained on the bags' pairs + the aggregate
    assert r0["heldout_pairs"] == r1["heldout_pairs"] == log["heldout_bag_pairs"]
    assert load_policy(str(out / "policy.pt"))["algo"] == "bc"


def test_gail_trains_the_bins_actor_in_the_fast_env(tmp_path):
    """`train --algo gail` with the default actor (per_leg_bins) on a fast-env expert fixture of
    the smoke world: the BC warm start uses the bins loss, one GAIL iteration samples the
    categorical policy in the fast env, and the policy file runs as a FootstepPolicy."""
    from gail_footstep.cli import main as cli_main
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.policy import FootstepPolicy
    from gail_footstep.learning.utils import save_view_npz

    env = FastFootstepEnv(FastEnvConfig(suite_path="worlds/smoke.yaml", max_sets=6))
    bags = save_view_npz(str(tmp_path / "demos.npz"), collect_expert_pairs(env, 2, seed=3))
    out = tmp_path / "run"
    assert cli_main(["train", "--bags", bags, "--algo", "gail", "--bc-epochs", "2", "--iterations", "1",
                     "--num-steps", "8", "--worlds", "worlds/smoke.yaml", "--out", str(out), "--no-tensorboard"]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["actor"] == "per_leg_bins" and cfg["bc"]["loss"] == "bins"
    hist = json.loads((out / "metrics.json").read_text())
    assert 0.0 <= hist["d_accuracy_expert"] <= 1.0
    pol = FootstepPolicy.from_file(str(out / "policy.pt"), safety="none")
    env.reset(seed=0)
    t = pol.act(env.map.elevation, env.map_centre_xy(), env.p_base, env.yaw_rad, env.feet)
    assert t.shape == (4, 3) and np.isfinite(t).all()


_KILL_CHILD = r"""
import sys, torch
sys.path.insert(0, {test_dir!r})
from test_learning import _toy_cfg, _toy_demos
from gail_footstep.learning.envs.toy import LinearExpertEnv
from gail_footstep.learning.runners import Runner
cfg = _toy_cfg(iterations=4, num_steps=1024)
Runner(cfg, _toy_demos(), LinearExpertEnv(), {out!r}, tensorboard=False, progress=False).train(resume=True)
"""


def test_sigkill_mid_iteration_then_resume_is_bit_identical(tmp_path):
    """A training process SIGKILLed while it runs (after its third checkpoint: 2 BC epochs and a
    GAIL iteration; inside the next iteration) and then resumed ends with exactly the weights of
    an uninterrupted run: the checkpoints are atomic (a reader sees the old file or the new one)
    and every iteration draws its episodes from its own seed."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cfg = _toy_cfg(iterations=4, num_steps=1024)
    full = Runner(cfg, _toy_demos(), LinearExpertEnv(), str(tmp_path / "full"), tensorboard=False, progress=False)
    full.train()
    out = str(tmp_path / "killed")
    code = _KILL_CHILD.format(test_dir=os.path.dirname(__file__), out=out)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        ckpt = os.path.join(out, "checkpoint.pt")

        def units() -> int:
            try:
                return int(torch.load(ckpt, weights_only=True)["done_units"])
            except Exception:  # noqa: BLE001  not written yet, or being replaced
                return -1

        t_end = time.monotonic() + 300
        while units() < 3 and child.poll() is None and time.monotonic() < t_end:
            time.sleep(0.02)
        assert child.poll() is None, "the run ended before it could be killed: " + child.stderr.read().decode()[-2000:]
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    assert not os.path.exists(os.path.join(out, "policy.pt"))  # it was killed before the end
    again = Runner(cfg, _toy_demos(), LinearExpertEnv(), out, tensorboard=False, progress=False)
    again.train(resume=True)
    assert torch.equal(_params(full), _params(again))
