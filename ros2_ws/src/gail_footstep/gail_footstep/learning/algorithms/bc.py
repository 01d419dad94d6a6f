"""Behaviour cloning: regress the Gaussian policy's mean on the expert actions.

Two losses (BCConfig.loss; imitation_loss), over the pairs i of a minibatch:
  "distance" (footstep mode): L = 100 mean_i mean_legs ||(x, z)_pi - (x, z)_E||  [cm], the per-leg
      foothold distance in centimetres (a = mean_a + std_a u; cm so that the logged loss reads as
      the training pairs' mean foothold error and GAIL's bc_coef of ~1 keeps its pull). This is
      the open-loop foothold error that the issue's goal takes the median of. Its minimiser at a
      state is the conditional (geometric) median of the expert's footholds, not their mean.
      Where the expert sometimes keeps a foot and sometimes steps it ~0.3 m, the mean lands
      between the two and is wrong for both; the median is one of them. Measured on the v7 bags
      (300 epochs, the same split): the test worlds' held-out median went from 2.52 cm (mse) to
      1.94 cm.
  "mse": L = mean_i ||mu(s_i) - u_i||^2 in normalised action units u = (a - mean_a) / std_a, for
      any action (joint mode's 12 joint targets are not (x, z) pairs).
  "bins" (the per_leg_bins actor): L = mean_i sum_legs [-sum_b q_b log p_b + z_weight |z_pi - z_E|
      [cm]], the cross-entropy of the leg's x bins against models.distributions.soft_bin_targets
      (one-hot on "keep" for a kept foot; a Gaussian of one bin over the step bins for a step) plus
      the z error. Its minimiser is the expert's own distribution over the bins, whose mode is a
      foothold the expert takes, never the average of two.
Used alone (--algo bc), as GAIL's optional warm start on the same pairs, and as GAIL's BC
regulariser (GAILConfig.bc_coef).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from gail_footstep.learning.models import ActorCritic

BC_LOSSES = ("distance", "mse", "bins")

Z_WEIGHT_PER_CM = 0.1
"""The bins loss's weight of 1 cm of z error, in nats: z comes from the map wherever the map knows
the cell, so the policy's own z matters only over unknown cells."""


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
    loss: str = "distance"
    """"distance" (mean per-leg foothold distance [cm]; actions of (x, z) pairs, footstep mode),
    "mse" (squared error in normalised units, any action) or "bins" (cross-entropy over the x bins
    of the per_leg_bins actor), module docstring [-]."""
    keep_best: bool = True
    """End the BC phase with the actor of the epoch whose held-out open-loop error was lowest
    (early stopping on the held-out episodes; off without held-out pairs) [-]."""

    def __post_init__(self) -> None:
        if not self.learning_rate > 0.0:
            raise ValueError(f"learning_rate: must be > 0, got {self.learning_rate}")
        if int(self.epochs) < 0 or int(self.batch_size) < 1:
            raise ValueError("epochs: must be >= 0; batch_size: must be >= 1")
        if self.loss not in BC_LOSSES:
            raise ValueError(f"loss: must be one of {BC_LOSSES}, got {self.loss!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def imitation_loss(actor_critic: ActorCritic, obs: dict, actions: torch.Tensor, loss: str) -> torch.Tensor:
    """The BC loss (module docstring) of the policy on observations obs against the expert actions
    (B, A) [env units]; a scalar."""
    if loss == "bins":
        return bins_loss(actor_critic, obs, actions)
    return mean_loss(actor_critic, actor_critic.mean_u(obs), actions, loss)


def bins_loss(actor_critic: ActorCritic, obs: dict, actions: torch.Tensor) -> torch.Tensor:
    """The "bins" loss (module docstring) of a per_leg_bins actor; a scalar."""
    from gail_footstep.learning.models.distributions import soft_bin_targets

    if actor_critic.actor != "per_leg_bins":
        raise ValueError(f"bc.loss 'bins': needs the per_leg_bins actor, got {actor_critic.actor!r}")
    bins = actor_critic.bins
    # teacher forcing: each leg's conditional given the expert's footholds of the legs before it
    out = actor_critic.bins_out(obs, actions, torch.ones(actions.shape[0], 4))
    logp = torch.log_softmax(out[..., :-1], dim=-1)
    a = actions.reshape(-1, 4, 2)
    ce = -(soft_bin_targets(a[..., 0], bins) * logp).sum(-1)  # (B, 4)
    z_pi = out[..., -1] * actor_critic.act_norm.std[1::2] + actor_critic.act_norm.mean[1::2]
    dz_cm = 100.0 * (z_pi - a[..., 1])
    return (ce + Z_WEIGHT_PER_CM * (dz_cm.pow(2) + 1e-4).sqrt()).sum(-1).mean()


def mean_loss(actor_critic: ActorCritic, mu_u: torch.Tensor, actions: torch.Tensor, loss: str) -> torch.Tensor:
    """The "distance" or "mse" loss of policy means mu_u (B, A) [normalised units] against the
    expert actions (B, A) [env units]; a scalar."""
    if loss == "mse":
        return ((mu_u - actor_critic.act_norm(actions)) ** 2).sum(-1).mean()
    if loss == "distance":
        d = 100.0 * (actor_critic.act_norm.inverse(mu_u) - actions)  # [cm]
        # sqrt(|d|^2 + eps^2): the norm's gradient d/|d| is undefined at d = 0; eps = 0.1 mm
        return (d.reshape(d.shape[0], -1, 2).pow(2).sum(-1) + 1e-4).sqrt().mean()
    raise ValueError(f"loss: must be one of {BC_LOSSES}, got {loss!r}")


def check_loss(loss: str, action_dim: int) -> None:
    """A clear error for a loss that does not fit the action (the "distance" loss pairs it as (x, z))."""
    if loss == "distance" and action_dim % 2:
        raise ValueError(f"bc.loss: 'distance' needs actions of (x, z) pairs, got {action_dim}-D actions; use 'mse'")


class BC:
    def __init__(self, actor_critic: ActorCritic, config: BCConfig = BCConfig()):
        check_loss(config.loss, actor_critic.log_std.shape[0])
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
            loss = imitation_loss(self.ac, obs, demos.actions[b], self.config.loss)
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
