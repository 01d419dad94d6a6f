"""Frozen per-dimension normaliser: y = (x - mean) / std, fitted once on the demonstrations.

One instance for the feet vector and one for the action are shared by the policy, the value
function and the discriminator, so D sees exactly what the policy sees. Frozen (not a running
estimate): a normaliser that drifts with the policy's own samples shifts D's inputs under it.
"""

from __future__ import annotations

import torch
from torch import nn


class Normalizer(nn.Module):
    """Buffers mean (D,) and std (D,) (saved in state_dict)."""

    def __init__(self, dim: int, eps: float = 1e-3):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))
        self.eps = eps

    @torch.no_grad()
    def fit(self, x: torch.Tensor) -> "Normalizer":
        """Set mean and std from samples x (N, D); std floored at eps."""
        self.mean.copy_(x.mean(dim=0))
        self.std.copy_(
            x.std(dim=0, unbiased=False).clamp_min(self.eps) if x.shape[0] > 1 else torch.ones_like(self.std)
        )
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inverse(self, y: torch.Tensor) -> torch.Tensor:
        return y * self.std + self.mean
