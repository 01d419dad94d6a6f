"""Pure-data containers: the on-policy rollout with GAE, and the demonstration pairs."""

from .demos import DemoSet, load_demos
from .rollout import RolloutBatch, RolloutStorage, compute_gae

__all__ = ["DemoSet", "load_demos", "RolloutBatch", "RolloutStorage", "compute_gae"]
