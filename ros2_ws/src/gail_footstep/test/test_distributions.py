"""The per-leg categorical footstep distribution and its BC loss (learning.models.distributions,
algorithms.bc), against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from gail_footstep.learning.models.distributions import (
    FootstepBins, FootstepBinsDist, GaussianDist, gaussian_kl, soft_bin_targets,
)


def test_bins_grid_keep_and_index():
    b = FootstepBins(dx_min_m=-0.02, dx_max_m=0.03, step_m=0.01)
    assert b.n == 6 and b.keep_index == 2
    np.testing.assert_allclose(b.centres().numpy(), [-0.02, -0.01, 0.0, 0.01, 0.02, 0.03], atol=1e-7)
    assert b.index(torch.tensor([-0.5, 0.004, 0.016, 0.5])).tolist() == [0, 2, 4, 5]
    with pytest.raises(ValueError):
        FootstepBins(dx_min_m=0.01)


def _dist(logits, mu_z=0.0, sigma_z=0.5):
    """One state, every leg with the same logits over FootstepBins(-0.02, 0.03, 0.01); the action
    normaliser: x mean 0.01 std 0.02, z mean 0 std 0.1."""
    bins = FootstepBins(dx_min_m=-0.02, dx_max_m=0.03, step_m=0.01)
    lg = torch.tensor(logits, dtype=torch.float32).expand(1, 4, -1)
    mean = torch.tensor([0.01, 0.0] * 4)
    std = torch.tensor([0.02, 0.1] * 4)
    return FootstepBinsDist(lg, torch.full((1, 4), mu_z), torch.full((1, 4), sigma_z), bins, mean, std), bins


def test_bins_dist_mode_log_prob_and_entropy_hand_values():
    # logits log(0.1, 0.1, 0.5, 0.1, 0.1, 0.1): the keep bin (dx 0) is the mode
    p = torch.tensor([0.1, 0.1, 0.5, 0.1, 0.1, 0.1])
    d, _ = _dist(p.log().tolist(), mu_z=0.2)
    u = d.mode()
    # x_u = (0 - 0.01) / 0.02 = -0.5 for every leg; z_u = mu_z = 0.2
    np.testing.assert_allclose(u.numpy(), [[-0.5, 0.2] * 4], atol=1e-6)
    # log p(mode) = 4 [log 0.5 + log N(0.2; 0.2, 0.5)] = 4 [log 0.5 - log(0.5 sqrt(2 pi))]
    want = 4 * (math.log(0.5) - math.log(0.5 * math.sqrt(2 * math.pi)))
    assert float(d.log_prob(u)) == pytest.approx(want, abs=1e-5)
    # an action at x = 0.03 (bin 5) and z_u = 0.7 (one sigma off) on leg 0, the mode elsewhere
    v = u.clone()
    v[0, 0], v[0, 1] = (0.03 - 0.01) / 0.02, 0.7
    assert float(d.log_prob(v) - d.log_prob(u)) == pytest.approx(math.log(0.1 / 0.5) - 0.5, abs=1e-5)
    # entropy: 4 [H(p) + 1/2 log(2 pi e sigma^2)]
    h = -float((p * p.log()).sum()) + 0.5 * math.log(2 * math.pi * math.e * 0.25)
    assert float(d.entropy()) == pytest.approx(4 * h, abs=1e-5)


def test_bins_dist_kl_is_zero_to_itself_and_matches_hand_value():
    d0, _ = _dist([0.0, 0.0, math.log(3.0), 0.0, 0.0, 0.0])  # p0 = (1,1,3,1,1,1)/8
    d1, _ = _dist([0.0] * 6, mu_z=0.1)  # uniform, z shifted by 0.1 (sigma 0.5)
    assert float(d0.kl_from(d0.params())) == pytest.approx(0.0, abs=1e-6)
    p0 = np.array([1, 1, 3, 1, 1, 1]) / 8.0
    kl_x = float(np.sum(p0 * np.log(p0 / (1 / 6))))
    kl_z = 0.1**2 / (2 * 0.25)
    assert float(d1.kl_from(d0.params())) == pytest.approx(4 * (kl_x + kl_z), abs=1e-5)


def test_bins_dist_samples_follow_the_probabilities():
    d, bins = _dist(torch.tensor([0.0, 0.0, 0.7, 0.3, 0.0, 0.0]).clamp_min(1e-9).log().tolist())
    g = torch.Generator().manual_seed(0)
    x = []
    for _ in range(500):
        u = d.sample(g)
        x.append(d.bin_of(u)[0].tolist())
    counts = np.bincount(np.array(x).ravel(), minlength=6) / (4 * 500)
    assert counts[2] == pytest.approx(0.7, abs=0.05) and counts[3] == pytest.approx(0.3, abs=0.05)
    assert counts[[0, 1, 4, 5]].sum() == 0.0


def test_soft_bin_targets_one_hot_keep_and_gaussian_steps():
    bins = FootstepBins(dx_min_m=-0.02, dx_max_m=0.03, step_m=0.01)  # keep = 2
    t = soft_bin_targets(torch.tensor([[0.0, 0.01, 0.03, -0.02]]), bins, sigma_bins=1.0)[0]
    np.testing.assert_allclose(t[0].numpy(), [0, 0, 1, 0, 0, 0])
    # a step of 1 cm (bin 3): weights exp(-d^2/2) on bins != keep, d = j - 3
    w = np.exp(-0.5 * (np.arange(6) - 3.0) ** 2)
    w[2] = 0.0
    np.testing.assert_allclose(t[1].numpy(), w / w.sum(), atol=1e-6)
    np.testing.assert_allclose(t.sum(-1).numpy(), 1.0, atol=1e-6)
    assert float(t[3, 2]) == 0.0 and int(t[3].argmax()) == 0


def test_gaussian_dist_matches_torch_normal_and_kl():
    mu, s = torch.tensor([[0.0, 1.0]]), torch.tensor([[1.0, 2.0]])
    d = GaussianDist(mu, s)
    u = torch.tensor([[0.5, 0.0]])
    want = torch.distributions.Normal(mu, s).log_prob(u).sum()
    assert float(d.log_prob(u)) == pytest.approx(float(want), abs=1e-6)
    assert float(d.kl_from(d.params())) == pytest.approx(0.0, abs=1e-7)
    assert float(gaussian_kl(torch.zeros(1, 1), torch.ones(1, 1), torch.ones(1, 1), 2 * torch.ones(1, 1))) == \
        pytest.approx(math.log(2) + 2 / 8 - 0.5, abs=1e-6)


def test_bins_bc_loss_is_lowest_at_the_experts_bin_and_fits_a_two_mode_label():
    """One state whose expert keeps the feet twice and steps them 0.3 m once: the bins loss's
    minimiser puts 2/3 on keep and 1/3 around 0.3 m for LH, the first leg of the crawl; its mode is
    keep, a label the expert gave (a Gaussian mean would sit at 0.1 m, on neither). LF, which sees
    LH's foothold, keeps its foot with LH's."""
    from gail_footstep.learning.algorithms.bc import bins_loss
    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.observation import ViewConfig

    view = ViewConfig()
    ac = ActorCritic(8, 8, view.map_shape, 16, actor="per_leg_bins", view=view.to_dict())
    obs = {"map": torch.zeros(3, *view.map_shape), "feet": torch.zeros(3, 8)}
    a = torch.zeros(3, 8)
    a[2, 0::2] = 0.3
    ac.act_norm.fit(a)
    opt = torch.optim.Adam(ac.actor_enc.parameters(), lr=3e-3)
    for _ in range(300):
        opt.zero_grad()
        bins_loss(ac, obs, a).backward()
        opt.step()
    with torch.no_grad():
        d = ac.distribution(obs)
        d.mode()
        p = d.cond.logits.exp()[0, 2]  # LH's (unconditioned)
        p_lf = d.cond.logits.exp()[0, 0]  # LF's, given LH kept
    bins = ac.bins
    assert float(p[bins.keep_index]) == pytest.approx(2 / 3, abs=0.05)
    near = (bins.centres() - 0.3).abs() <= 0.025
    assert float(p[near].sum()) == pytest.approx(1 / 3, abs=0.07)
    with torch.no_grad():
        mode = ac.act_mean(obs)[0]
    np.testing.assert_allclose(mode[0::2].numpy(), 0.0, atol=1e-6)
    assert float(p_lf[bins.keep_index]) > 0.9


def test_sequential_legs_see_the_footholds_of_the_legs_before_them():
    """The per_leg_bins policy decides LH, LF, RH, RF in turn: a sampled set's conditionals (as
    decided) equal the teacher-forced ones of log_prob on that set, and a leg's logits change with
    the footholds of the legs before it, not with those after it."""
    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.observation import ViewConfig

    torch.manual_seed(0)
    view = ViewConfig()
    ac = ActorCritic(8, 8, view.map_shape, 32, actor="per_leg_bins", view=view.to_dict())
    for p in ac.actor_enc.parameters():  # random weights everywhere (the last layers start at 0)
        torch.nn.init.normal_(p, 0.0, 0.3)
    obs = {"map": torch.randn(5, *view.map_shape), "feet": torch.randn(5, 8) * 0.3}
    with torch.no_grad():
        d = ac.distribution(obs)
        u = d.sample(torch.Generator().manual_seed(1))
        decided = d.params().clone()
        d.log_prob(u)
        np.testing.assert_allclose(d.params().numpy(), decided.numpy(), atol=1e-5)
        a = ac.act_norm.inverse(u)
        ones = torch.ones(5, 4)
        base = ac.bins_out(obs, a, ones)
        moved_lh = a.clone()
        moved_lh[:, 4] += 0.1  # LH (leg 2) swings first: LF, RH and RF see it
        after = ac.bins_out(obs, moved_lh, ones)
        assert torch.allclose(after[:, 2], base[:, 2])
        assert all(not torch.allclose(after[:, j], base[:, j]) for j in (0, 1, 3))
        moved_rf = a.clone()
        moved_rf[:, 2] += 0.1  # RF (leg 1) swings last: nobody sees it
        assert torch.allclose(ac.bins_out(obs, moved_rf, ones), base)
