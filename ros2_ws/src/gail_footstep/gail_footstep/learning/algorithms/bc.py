"""Behaviour cloning: regress the Gaussian policy's mean on the expert actions.

Loss (normalised action units u = (a - mean_a) / std_a): L = mean_i ||mu(s_i) - u_i||^2. Used
alone (--algo bc) and as GAIL's optional warm start on the same pairs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from gail_footstep.learning.models import ActorCritic


@dataclass(frozen=True)
class BCConfig:
    """Behaviour-cloning hyperparameters."""

    learning_rate: float = 1e-3
    """Adam step size [-]."""
    epochs: int = 30
    """Passes over the training pairs [-]."""
    batch_size: int = 128
    """Pairs per minibatch [-]."""
    weight_decay: float = 0.0
    """Adam weight decay [-]."""
    keep_best: bool = True
    """End the BC phase with the actor of the epoch whose held-out open-loop error was lowest
    (early stopping on the held-out episodes; off without held-out pairs) [-]."""

    def __post_init__(self) -> None:
        if not self.learning_rate > 0.0:
            raise ValueError(f"learning_rate: must be > 0, got {self.learning_rate}")
        if int(self.epochs) < 0 or int(self.batch_size) < 1:
            raise ValueError("epochs: must be >= 0; batch_size: must be >= 1")

    def to_dict(self) -> dict:
        return asdict(self)


class BC:
    def __init__(self, actor_critic: ActorCritic, config: BCConfig = BCConfig()):
        self.ac, self.config = actor_critic, config
        params = list(actor_critic.actor_enc.parameters()) + list(actor_critic.actor_head.parameters())
        self.optimizer = torch.optim.Adam(params, lr=config.learning_rate, weight_decay=config.weight_decay)

    def epoch(self, demos, generator: torch.Generator) -> float:
        """One pass over the demonstrations in random minibatches; mean loss."""
        n = len(demos)
        idx = torch.randperm(n, generator=generator)
        total, count = 0.0, 0
        for i in range(0, n, self.config.batch_size):
            b = idx[i:i + self.config.batch_size]
            obs = {k: v[b] for k, v in demos.obs.items()}
            target = self.ac.act_norm(demos.actions[b])
            loss = ((self.ac.mean_u(obs) - target) ** 2).sum(-1).mean()
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            total += float(loss.detach()) * len(b)
            count += len(b)
        return total / max(count, 1)


@torch.no_grad()
def foothold_error_m(actor_critic: ActorCritic, demos, batch: int = 512) -> torch.Tensor:
    """Open-loop foothold error per (state, leg) [m]: ||(x, z) policy - (x, z) expert|| (N * 4,)."""
    errs = []
    for i in range(0, len(demos), batch):
        obs = {k: v[i:i + batch] for k, v in demos.obs.items()}
        d = (actor_critic.act_mean(obs) - demos.actions[i:i + batch]).reshape(-1, actor_critic.log_std.shape[0] // 2, 2)
        errs.append(d.norm(dim=-1).reshape(-1))
    return torch.cat(errs) if errs else torch.zeros(0)
