"""Learning algorithms: PPO (generator), GAIL (discriminator and its reward), behaviour cloning."""

from .bc import BC, BCConfig
from .gail import GAIL, GAILConfig, discriminator_loss, gradient_penalty
from .ppo import PPO, PPOConfig

__all__ = ["BC", "BCConfig", "GAIL", "GAILConfig", "discriminator_loss", "gradient_penalty", "PPO", "PPOConfig"]
