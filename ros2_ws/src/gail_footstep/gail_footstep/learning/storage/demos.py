"""DemoSet: demonstration pairs (policy view, expert action) as tensors.

Loaded from the dataset's .npz arrays (gail-footstep dataset; issue 5): map_elevation (N,200,200),
map_centre_xy (N,2), base_pose (N,7), feet (N,8), action (N,8), episode (N,), turned into the
policy's view by observation.policy_view_batch; or from a "view" npz that already holds
view_map (N,2,n_x,n_y), view_feet (N,8), action, episode (the fast env's fixture, smaller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from gail_footstep.learning.observation import ViewConfig, policy_view_batch


@dataclass
class DemoSet:
    """obs {"map": (N, 2, n_x, n_y), "feet": (N, F)} float32, actions (N, A) [m], episode (N,) int."""

    obs: dict
    actions: torch.Tensor
    episode: np.ndarray

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def subset(self, mask: np.ndarray) -> "DemoSet":
        m = torch.as_tensor(np.asarray(mask, dtype=bool))
        return DemoSet({k: v[m] for k, v in self.obs.items()}, self.actions[m], self.episode[np.asarray(mask, bool)])

    def split(self, holdout_fraction: float, seed: int) -> tuple["DemoSet", "DemoSet"]:
        """(train, held-out) split by whole episodes (every k-th episode of a seeded permutation)."""
        eps = np.unique(self.episode)
        rng = np.random.default_rng(seed)
        n_hold = int(round(holdout_fraction * len(eps))) if len(eps) > 1 else 0
        hold = rng.permutation(eps)[:n_hold]
        is_hold = np.isin(self.episode, hold)
        return self.subset(~is_hold), self.subset(is_hold)

    def sample(self, n: int, generator: torch.Generator) -> tuple[dict, torch.Tensor]:
        idx = torch.randint(len(self), (n,), generator=generator)
        return {k: v[idx] for k, v in self.obs.items()}, self.actions[idx]


def load_demos(path: str, view: ViewConfig = ViewConfig()) -> DemoSet:
    """A DemoSet from a dataset or fixture .npz (module doc); ValueError naming a missing array."""
    with np.load(path) as z:
        keys = set(z.files)
        if {"view_feet", "action"} <= keys:
            obs = {"feet": torch.as_tensor(z["view_feet"], dtype=torch.float32)}
            if "view_map" in keys:
                obs["map"] = torch.as_tensor(z["view_map"], dtype=torch.float32)
        else:
            need = ("map_elevation", "map_centre_xy", "base_pose", "feet", "action")
            for k in need:
                if k not in keys:
                    raise ValueError(f"{path}: missing array {k!r} (has {sorted(keys)})")
            v = policy_view_batch(z["map_elevation"], z["map_centre_xy"], z["base_pose"], z["feet"], view)
            obs = {k: torch.as_tensor(a) for k, a in v.items()}
        actions = torch.as_tensor(z["action"], dtype=torch.float32)
        episode = np.asarray(z["episode"]) if "episode" in keys else np.zeros(actions.shape[0], dtype=int)
    finite = torch.isfinite(actions).all(dim=1)
    for v in obs.values():
        finite &= torch.isfinite(v.reshape(v.shape[0], -1)).all(dim=1)
    if not bool(finite.all()):
        keep = finite.numpy()
        return DemoSet({k: v[finite] for k, v in obs.items()}, actions[finite], episode[keep])
    return DemoSet(obs, actions, episode)
