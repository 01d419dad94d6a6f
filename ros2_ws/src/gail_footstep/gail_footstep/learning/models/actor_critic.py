"""Actor and value function over the policy's view (separate encoders, as rsl_rl's separate
actor / critic MLPs). The actor is the CNN encoder + MLP head ("cnn"), PerLegActor ("per_leg"),
both Gaussian, or PerLegActor with per-leg x bins ("per_leg_bins", models.distributions); the
critic is always the CNN encoder + MLP.

Actions live in normalised units u = (a - mean_a) / std_a (the action Normalizer, fitted on the
demonstrations); the env action is a = mean_a + std_a u. Gaussian actors: pi(u | s) =
N(mu(s), diag(exp(log_std))^2) with a state-independent log_std parameter; "per_leg_bins": a
categorical over FootstepBins per leg for x, N(mu_z(s), exp(log_std_z)^2) for z.
"""

from __future__ import annotations

import torch
from torch import nn
from .distributions import FootstepBins, GaussianDist, SequentialBinsDist
from .encoder import ObsEncoder
from .normalizer import Normalizer
from .per_leg import PerLegActor, PerLegBinsActor

ACTORS = ("cnn", "per_leg", "per_leg_bins")
"""The actor networks: the CNN over the whole view (encoder.py), one network shared by the legs
over the terrain ahead of each foot (per_leg.py, footstep mode), or that network choosing each
leg's x among FootstepBins (distributions.py)."""


class ActorCritic(nn.Module):
    def __init__(self, feet_dim: int, action_dim: int, map_shape, hidden: int = 128, init_log_std: float = -0.5,
                 actor: str = "cnn", view: dict | None = None, bins: dict | None = None):
        super().__init__()
        if actor not in ACTORS:
            raise ValueError(f"actor: must be one of {ACTORS}, got {actor!r}")
        self.actor = actor
        self.feet_norm = Normalizer(feet_dim)
        self.act_norm = Normalizer(action_dim)
        self.bins = FootstepBins(**bins) if bins else FootstepBins()
        from gail_footstep.gait.crawl import CrawlConfig

        order = CrawlConfig().order
        rank = {leg: i for i, leg in enumerate(order)}
        self.crawl_order = tuple(order)
        # before[j, i] = 1 when leg i swings before leg j in a set
        self.register_buffer("before", torch.tensor([[float(rank[i] < rank[j]) for i in range(4)] for j in range(4)]),
                             persistent=False)
        if actor in ("per_leg", "per_leg_bins"):  # footstep mode only: 8-D feet and actions, a map view
            if (feet_dim, action_dim) != (8, 8) or map_shape is None or view is None:
                raise ValueError(f"actor {actor!r}: needs the footstep mode's 8-D feet and actions, a map and its view")
            self.actor_enc = (
                PerLegActor(view, hidden) if actor == "per_leg" else PerLegBinsActor(view, hidden, self.bins)
            )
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

    def actor_out(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """The Gaussian actors' mu (B, A) in normalised units."""
        if self.actor == "per_leg_bins":
            raise ValueError("actor_out: the per_leg_bins actor decides leg after leg (bins_out)")
        return self.actor_head(self.actor_enc(obs, self.feet_norm(obs["feet"])))

    def bins_out(self, obs: dict[str, torch.Tensor], actions_m: torch.Tensor, decided: torch.Tensor,
                 terrain=None) -> torch.Tensor:
        """per_leg_bins: each leg's (logits, mu_z) (B, 4, n_bins + 1) given the footholds of the
        legs already decided: actions_m (B, 8) [m] (x, z per leg), decided (B, 4) 0/1. Leg j sees
        the feet with the decided legs that swing before it in the crawl (CrawlConfig.order) moved
        by their actions (PerLegBinsActor); all decided = the teacher-forced conditionals of a
        whole set. terrain: PerLegBinsActor.terrain(obs) when the caller has it."""
        feet = obs["feet"]
        B = feet.shape[0]
        moved = self.before[None] * decided[:, None, :]  # (B, j, i): leg i moved before leg j swings
        stance = feet.view(B, 1, 4, 2) + moved[..., None] * actions_m.view(B, 1, 4, 2)
        stance_n = self.feet_norm(stance.reshape(B, 4, 8))
        return self.actor_enc.head(terrain if terrain is not None else self.actor_enc.terrain(obs), stance_n, moved)

    def distribution(self, obs: dict[str, torch.Tensor]):
        """pi(. | s): GaussianDist or SequentialBinsDist (models.distributions)."""
        if self.actor != "per_leg_bins":
            out = self.actor_out(obs)
            return GaussianDist(out, self.log_std.exp().expand(out.shape[0], -1))
        return SequentialBinsDist(self, obs)

    def mean_u(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """The most likely action (B, A) in normalised units: mu(s), or each leg's likeliest bin."""
        return self.distribution(obs).mode()

    def value(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """V(s) (B,)."""
        return self.critic_head(self.critic_enc(obs, self.feet_norm(obs["feet"]))).squeeze(-1)

    def act_mean(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Deterministic action (the mode) in env units [m] (B, A)."""
        return self.act_norm.inverse(self.mean_u(obs))
