"""Helpers: seeding in one place, expert fixtures generated in an env."""

from .expert_data import collect_dagger_pairs, collect_expert_pairs, save_view_npz
from .seeding import iteration_seed, seed_everything

__all__ = ["collect_dagger_pairs", "collect_expert_pairs", "save_view_npz", "iteration_seed", "seed_everything"]
