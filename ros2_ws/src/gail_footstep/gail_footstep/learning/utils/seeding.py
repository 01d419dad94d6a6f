"""Seeding in one place: torch, numpy and Python from one integer; per-iteration env seeds."""

from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int) -> torch.Generator:
    """Seed Python, numpy and torch; return a torch.Generator seeded with `seed` for sampling."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    g = torch.Generator()
    g.manual_seed(seed)
    return g


def iteration_seed(seed: int, iteration: int) -> int:
    """The env reset seed of one iteration: a fixed function of (seed, iteration), so that a
    resumed run draws the same episodes as an uninterrupted one."""
    return int(np.random.SeedSequence([seed, iteration]).generate_state(1)[0])
