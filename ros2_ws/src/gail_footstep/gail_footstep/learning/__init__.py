"""GAIL / PPO / BC footstep learning, laid out by role (rsl_rl style): envs, models, storage, algorithms, runners."""

__all__ = ["observation", "policy", "envs", "models", "storage", "algorithms", "runners", "utils"]
