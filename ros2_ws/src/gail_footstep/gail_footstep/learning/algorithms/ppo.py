"""PPO (Schulman et al. 2017) in the rsl_rl form: clipped surrogate, clipped value loss, entropy
bonus lambda, adaptive learning rate on the KL, gradient-norm clipping. Handed its parts."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from gail_footstep.learning.models import ActorCritic
from gail_footstep.learning.storage import RolloutStorage


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters (rsl_rl defaults unless noted)."""

    learning_rate: float = 3e-4
    """Adam step size (adapted on the KL when desired_kl > 0) [-]."""
    epochs: int = 5
    """Passes over each rollout [-]."""
    num_minibatches: int = 4
    """Minibatches per pass [-]."""
    clip: float = 0.2
    """Surrogate and value clipping epsilon [-]."""
    gamma: float = 0.95
    """Discount per set of steps (an episode is ~50-100 sets; rsl_rl: 0.99 per control step) [-]."""
    lam: float = 0.95
    """GAE lambda [-]."""
    value_coef: float = 1.0
    """Weight of the value loss [-]."""
    entropy_coef: float = 1e-3
    """The causal-entropy bonus lambda of GAIL's policy step [-]."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip [-]."""
    desired_kl: float = 0.01
    """Target KL for the adaptive learning rate (0: fixed) [-]."""
    min_log_std: float = -4.0
    """log_std is clamped below at this (keeps the Gaussian proper) [-]."""

    def __post_init__(self) -> None:
        for name in ("learning_rate", "clip", "max_grad_norm"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("gamma", "lam"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be in [0, 1], got {getattr(self, name)}")
        if int(self.epochs) < 1 or int(self.num_minibatches) < 1:
            raise ValueError("epochs, num_minibatches: must be >= 1")

    def to_dict(self) -> dict:
        return asdict(self)


class PPO:
    def __init__(self, actor_critic: ActorCritic, config: PPOConfig = PPOConfig()):
        self.ac, self.config = actor_critic, config
        self.lr = config.learning_rate
        self.optimizer = torch.optim.Adam(actor_critic.parameters(), lr=self.lr)

    def update(self, storage: RolloutStorage, generator: torch.Generator, aux_loss=None) -> dict[str, float]:
        """One PPO update over the stored rollout (returns must be computed); mean statistics.
        aux_loss(batch_size) -> scalar tensor, when given, is added to every minibatch's loss
        (GAIL's BC regulariser) and its mean reported as "aux"."""
        cfg = self.config
        stats = {"surrogate": 0.0, "value": 0.0, "entropy": 0.0, "kl": 0.0, "clip_fraction": 0.0, "aux": 0.0}
        n = 0
        for _ in range(cfg.epochs):
            for b in storage.minibatches(cfg.num_minibatches, generator):
                dist = self.ac.distribution(b.obs)
                log_prob = dist.log_prob(b.actions_u)
                entropy = dist.entropy().mean()
                value = self.ac.value(b.obs)
                with torch.no_grad():
                    kl = dist.kl_from(b.old_dist_params).mean()
                    if cfg.desired_kl > 0.0:  # rsl_rl's adaptive schedule
                        if kl > 2.0 * cfg.desired_kl:
                            self.lr = max(1e-5, self.lr / 1.5)
                        elif 0.0 < kl < 0.5 * cfg.desired_kl:
                            self.lr = min(1e-2, self.lr * 1.5)
                        for g in self.optimizer.param_groups:
                            g["lr"] = self.lr
                # ratio = pi(a|s) / pi_old(a|s); L = -E[min(ratio A, clip(ratio, 1 +- eps) A)]
                ratio = torch.exp(log_prob - b.old_log_probs)
                surrogate = -torch.min(
                    ratio * b.advantages, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * b.advantages
                ).mean()
                # clipped value loss: max((V - R)^2, (V_old + clip(V - V_old, +-eps) - R)^2)
                v_clipped = b.old_values + (value - b.old_values).clamp(-cfg.clip, cfg.clip)
                value_loss = torch.max((value - b.returns) ** 2, (v_clipped - b.returns) ** 2).mean()
                loss = surrogate + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
                if aux_loss is not None:
                    aux = aux_loss(len(b.returns))
                    loss = loss + aux
                    stats["aux"] += float(aux.detach())
                self.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.ac.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    self.ac.log_std.clamp_(min=cfg.min_log_std)
                stats["surrogate"] += float(surrogate.detach())
                stats["value"] += float(value_loss.detach())
                stats["entropy"] += float(entropy.detach())
                stats["kl"] += float(kl)
                stats["clip_fraction"] += float(((ratio - 1.0).abs() > cfg.clip).float().mean())
                n += 1
        out = {k: v / n for k, v in stats.items()}
        out["learning_rate"] = self.lr
        return out
