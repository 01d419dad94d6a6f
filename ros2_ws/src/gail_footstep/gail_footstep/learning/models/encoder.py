"""ObsEncoder: the policy's view {"map": (B, 2, n_x, n_y), "feet": (B, F)} -> features (B, out_dim).

Map branch (when the observation has a map): a small CNN, strided along x (the stairs' axis):
    conv 5x3 /(2,1) 16 -> ELU -> conv 5x3 /(2,1) 32 -> ELU -> conv 3x3 /(2,2) 32 -> ELU -> flatten
    -> linear map_features -> ELU
Vector branch: the normalised feet vector (normaliser shared, not owned).
Output: concat(map features, normalised feet) -> MLP hidden -> ELU.
"""

from __future__ import annotations

import torch
from torch import nn


class ObsEncoder(nn.Module):
    def __init__(
        self, feet_dim: int, map_shape: tuple[int, int, int] | None, map_features: int = 64, hidden: int = 128
    ):
        super().__init__()
        self.map_shape = tuple(map_shape) if map_shape is not None else None
        in_dim = feet_dim
        if self.map_shape is not None:
            c = self.map_shape[0]
            self.cnn = nn.Sequential(
                nn.Conv2d(c, 16, (5, 3), stride=(2, 1), padding=(2, 1)), nn.ELU(),
                nn.Conv2d(16, 32, (5, 3), stride=(2, 1), padding=(2, 1)), nn.ELU(),
                nn.Conv2d(32, 32, 3, stride=2, padding=1), nn.ELU(),
                nn.Flatten(),
            )
            with torch.no_grad():
                n_flat = self.cnn(torch.zeros(1, *self.map_shape)).shape[1]
            self.map_fc = nn.Sequential(nn.Linear(n_flat, map_features), nn.ELU())
            in_dim += map_features
        self.mlp = nn.Sequential(nn.Linear(in_dim, hidden), nn.ELU())
        self.out_dim = hidden

    def forward(self, obs: dict[str, torch.Tensor], feet_normalised: torch.Tensor) -> torch.Tensor:
        parts = [feet_normalised]
        if self.map_shape is not None:
            parts.append(self.map_fc(self.cnn(obs["map"])))
        return self.mlp(torch.cat(parts, dim=-1))
