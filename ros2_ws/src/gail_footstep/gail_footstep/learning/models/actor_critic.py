"""Gaussian actor and value function over the policy's view (separate encoders, as rsl_rl's
separate actor / critic MLPs). The actor is the CNN encoder + MLP head ("cnn") or PerLegActor
("per_leg"); the critic is always the CNN encoder + MLP.

Actions live in normalised units u = (a - mean_a) / std_a (the action Normalizer, fitted on the
demonstrations); the env action is a = mean_a + std_a u. pi(u | s) = N(mu(s), diag(exp(log_std))^2)
with a state-independent log_std parameter.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.distributions import Normal

from .encoder import ObsEncoder
from .normalizer import Normalizer
from .per_leg import PerLegActor

ACTORS = ("cnn", "per_leg")
"""The actor networks: the CNN over the whole view (encoder.py), or one network shared by the legs
over the terrain ahead of each foot (per_leg.py, footstep mode)."""


class ActorCritic(nn.Module):
    def __init__(self, feet_dim: int, action_dim: int, map_shape, hidden: int = 128, init_log_std: float = -0.5,
                 actor: str = "cnn", view: dict | None = None):
        super().__init__()
        if actor not in ACTORS:
            raise ValueError(f"actor: must be one of {ACTORS}, got {actor!r}")
        self.actor = actor
        self.feet_norm = Normalizer(feet_dim)
        self.act_norm = Normalizer(action_dim)
        if actor == "per_leg":  # footstep mode only: 8-D feet and actions, a map view
            if (feet_dim, action_dim) != (8, 8) or map_shape is None or view is None:
                raise ValueError("actor 'per_leg': needs the footstep mode's 8-D feet and actions, a map and its view")
            self.actor_enc = PerLegActor(view, hidden)
            self.actor_head = nn.Identity()
        else:
            self.actor_enc = ObsEncoder(feet_dim, map_shape, hidden=hidden)
            self.actor_head = nn.Sequential(nn.Linear(hidden, hidden), nn.ELU(), nn.Linear(hidden, action_dim))
        self.critic_enc = ObsEncoder(feet_dim, map_shape, hidden=hidden)
        self.critic_head = nn.Sequential(nn.Linear(hidden, hidden), nn.ELU(), nn.Linear(hidden, 1))
        self.log_std = nn.Parameter(torch.full((action_dim,), float(init_log_std)))
        if actor == "cnn":  # small last layer: the initial policy is near the mean demonstration action
            nn.init.uniform_(self.actor_head[-1].weight, -1e-3, 1e-3)
            nn.init.zeros_(self.actor_head[-1].bias)

    def mean_u(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """mu(s) (B, A) in normalised action units."""
        return self.actor_head(self.actor_enc(obs, self.feet_norm(obs["feet"])))

    def distribution(self, obs: dict[str, torch.Tensor]) -> Normal:
        return Normal(self.mean_u(obs), self.log_std.exp().expand(obs["feet"].shape[0], -1))

    def value(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """V(s) (B,)."""
        return self.critic_head(self.critic_enc(obs, self.feet_norm(obs["feet"]))).squeeze(-1)

    def act_mean(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Deterministic action in env units [m] (B, A)."""
        return self.act_norm.inverse(self.mean_u(obs))
