"""Training runners: the loop, logging and checkpoints for --algo bc and --algo gail."""

from .checkpoint import CheckpointError, load_checkpoint, load_policy, save_atomic
from .runner import Runner, TrainConfig

__all__ = ["CheckpointError", "load_checkpoint", "load_policy", "save_atomic", "Runner", "TrainConfig"]
