"""GAIL (Ho & Ermon 2016): the discriminator, its loss, gradient penalty and the generator reward.

Convention (flipped from the paper, as most code): D(s, a) = sigmoid(f(s, a)) -> 1 on EXPERT
pairs, -> 0 on policy pairs.
  D loss (BCE with logits):  L_D = E_E[softplus(-f)] + E_pi[softplus(f)]
                                 = -E_E[log D] - E_pi[log(1 - D)]
  gradient penalty (zero-centred on expert samples, as AMP / Mescheder et al. 2018):
                             L_GP = lambda_gp * E_E[ ||grad_x f(x)||^2 ],  x = (feet_n, act_n, map)
  generator reward (bounded; shared/reference/gail.md pitfalls):
                             r = min(-log(1 - D), r_max) = min(softplus(f), -log(eps)),  >= 0.
A non-negative reward favours living longer, so it is paired with the runner's end rules: a
failure (infeasible set, fall) terminates with no future reward, while the world's end and the
step limit are truncations that bootstrap V; finishing the course is not punished and failing is.
The runner always reports a no-demonstration control (random "expert" actions) beside GAIL.
Instance noise (Gaussian, sigma in normalised action units) on both classes' actions keeps D from
separating the deterministic scripted expert from the stochastic policy by action noise alone.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from gail_footstep.learning.models import ActorCritic, Discriminator


@dataclass(frozen=True)
class GAILConfig:
    """Discriminator and reward hyperparameters."""

    learning_rate: float = 3e-4
    """Adam step size of D [-]."""
    d_epochs: int = 2
    """D passes over each rollout per PPO update (the D:G update ratio) [-]."""
    d_minibatches: int = 4
    """D minibatches per pass; each pairs a policy minibatch with an equal expert one [-]."""
    grad_penalty: float = 10.0
    """lambda_gp of the zero-centred gradient penalty on expert samples [-]."""
    reward_eps: float = 0.01
    """r = min(-log(1 - D), -log(reward_eps)): bounded reward, r_max = 4.6 [-]."""
    instance_noise: float = 0.05
    """Std of the Gaussian noise added to both classes' normalised actions in D's loss [-]."""
    weight_decay: float = 1e-4
    """Adam weight decay of D [-]."""
    bc_coef: float = 0.0
    """Weight of a BC term on the generator in every PPO minibatch: L = L_PPO + bc_coef * the BC
    loss (BCConfig.loss, algorithms.bc.imitation_loss) over an expert minibatch of the same size
    (the BC warm start kept as a regulariser, as in GAIL + BC / DAPG; 0 = plain GAIL) [-]."""

    def __post_init__(self) -> None:
        if not self.learning_rate > 0.0:
            raise ValueError(f"learning_rate: must be > 0, got {self.learning_rate}")
        if not (np.isfinite(self.bc_coef) and self.bc_coef >= 0.0):
            raise ValueError(f"bc_coef: must be finite and >= 0, got {self.bc_coef}")
        if int(self.d_epochs) < 0 or int(self.d_minibatches) < 1:
            raise ValueError("d_epochs: must be >= 0; d_minibatches: must be >= 1")
        if not 0.0 < self.reward_eps < 1.0:
            raise ValueError(f"reward_eps: must be in (0, 1), got {self.reward_eps}")
        for name in ("grad_penalty", "instance_noise", "weight_decay"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)


class DBatch(NamedTuple):
    """One discriminator minibatch: policy and expert pairs, normalised inputs."""

    policy_obs: dict
    policy_feet_n: torch.Tensor
    policy_act_n: torch.Tensor
    expert_obs: dict
    expert_feet_n: torch.Tensor
    expert_act_n: torch.Tensor


def discriminator_loss(logits_expert: torch.Tensor, logits_policy: torch.Tensor) -> torch.Tensor:
    """L_D = mean softplus(-f_E) + mean softplus(f_pi) (module doc)."""
    return F.softplus(-logits_expert).mean() + F.softplus(logits_policy).mean()


def gradient_penalty(logit_fn: Callable[..., torch.Tensor], inputs: list[torch.Tensor]) -> torch.Tensor:
    """E[ sum over inputs of ||d f / d input||^2 ] for f = logit_fn(*inputs), per sample then mean.
    The inputs are the EXPERT batch's (detached copies are made to require grad)."""
    xs = [x.detach().clone().requires_grad_(True) for x in inputs]
    f = logit_fn(*xs)
    grads = torch.autograd.grad(f.sum(), xs, create_graph=True)
    sq = sum(g.reshape(g.shape[0], -1).pow(2).sum(dim=1) for g in grads)
    return sq.mean()


def gail_reward(logits: torch.Tensor, reward_eps: float) -> torch.Tensor:
    """r = min(-log(1 - sigmoid(f)), -log(eps)) = min(softplus(f), -log(eps))."""
    return F.softplus(logits).clamp(max=-torch.log(torch.tensor(reward_eps)).item())


class GAIL:
    def __init__(self, discriminator: Discriminator, actor_critic: ActorCritic, config: GAILConfig = GAILConfig()):
        self.D, self.ac, self.config = discriminator, actor_critic, config
        self.optimizer = torch.optim.Adam(
            discriminator.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
        )

    def _logits(self, obs: dict, feet_n: torch.Tensor, act_n: torch.Tensor) -> torch.Tensor:
        return self.D(obs, feet_n, act_n)

    def _normalised(self, obs: dict, actions_m: torch.Tensor | None = None):
        """(normalised feet, normalised actions or None) through the policy's shared normalisers."""
        feet_n = self.ac.feet_norm(obs["feet"])
        return feet_n, (None if actions_m is None else self.ac.act_norm(actions_m))

    @torch.no_grad()
    def reward(self, obs: dict, actions_u: torch.Tensor) -> torch.Tensor:
        """Generator reward (T,) for policy pairs (actions in normalised units)."""
        feet_n, _ = self._normalised(obs)
        return gail_reward(self._logits(obs, feet_n, actions_u), self.config.reward_eps)

    def update(self, storage, demos, generator: torch.Generator) -> dict[str, float]:
        """d_epochs passes of D over the rollout, each minibatch against an equal expert sample."""
        cfg = self.config
        stats = {"loss": 0.0, "grad_penalty": 0.0, "accuracy_expert": 0.0, "accuracy_policy": 0.0, "entropy": 0.0}
        n = 0
        T = storage.num_steps
        size = T // cfg.d_minibatches
        for _ in range(cfg.d_epochs):
            idx = torch.randperm(T, generator=generator)
            for i in range(cfg.d_minibatches):
                b = idx[i * size:(i + 1) * size]
                p_obs = {k: v[b] for k, v in storage.obs.items()}
                p_act = storage.actions_u[b]
                e_obs, e_act_m = demos.sample(len(b), generator)
                p_feet, _ = self._normalised(p_obs)
                e_feet, e_act = self._normalised(e_obs, actions_m=e_act_m)
                if cfg.instance_noise > 0.0:
                    p_act = p_act + cfg.instance_noise * torch.randn(p_act.shape, generator=generator)
                    e_act = e_act + cfg.instance_noise * torch.randn(e_act.shape, generator=generator)
                f_p = self._logits(p_obs, p_feet, p_act)
                f_e = self._logits(e_obs, e_feet, e_act)
                loss_d = discriminator_loss(f_e, f_p)
                if cfg.grad_penalty > 0.0:
                    keys = sorted(k for k in e_obs if k != "feet")  # D reads feet through feet_n
                    fn = lambda fe, ae, *maps: self._logits({**e_obs, **dict(zip(keys, maps))}, fe, ae)  # noqa: E731
                    gp = gradient_penalty(fn, [e_feet, e_act] + [e_obs[k] for k in keys])
                else:
                    gp = torch.zeros(())
                loss = loss_d + cfg.grad_penalty * gp
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                with torch.no_grad():
                    d_all = torch.sigmoid(torch.cat([f_e, f_p]))
                    ent = -(d_all * torch.log(d_all + 1e-8) + (1 - d_all) * torch.log(1 - d_all + 1e-8)).mean()
                stats["loss"] += float(loss_d.detach())
                stats["grad_penalty"] += float(gp.detach())
                stats["accuracy_expert"] += float((f_e > 0).float().mean())
                stats["accuracy_policy"] += float((f_p < 0).float().mean())
                stats["entropy"] += float(ent)
                n += 1
        return {k: v / max(n, 1) for k, v in stats.items()}
