"""Discriminator D(s, a) = sigmoid(f(s, a)), f the logit; expert label 1, policy label 0.

Input: the same view as the policy (own CNN weights), the feet vector and the action through the
policy's (shared, frozen) normalisers. Output: the logit f (B,).
"""

from __future__ import annotations

import torch
from torch import nn

from .encoder import ObsEncoder


class Discriminator(nn.Module):
    def __init__(self, feet_dim: int, action_dim: int, map_shape, hidden: int = 128):
        super().__init__()
        self.enc = ObsEncoder(feet_dim, map_shape, hidden=hidden)
        self.head = nn.Sequential(nn.Linear(hidden + action_dim, hidden), nn.ELU(), nn.Linear(hidden, 1))

    def forward(self, obs: dict[str, torch.Tensor], feet_n: torch.Tensor, act_n: torch.Tensor) -> torch.Tensor:
        """Logit f(s, a) (B,) from normalised feet (B, F) and normalised actions (B, A)."""
        return self.head(torch.cat([self.enc(obs, feet_n), act_n], dim=-1)).squeeze(-1)
