"""Networks: CNN map encoder, Gaussian actor-critic, discriminator D(s, a), frozen normalisers."""

from .actor_critic import ActorCritic
from .discriminator import Discriminator
from .encoder import ObsEncoder
from .normalizer import Normalizer

__all__ = ["ActorCritic", "Discriminator", "ObsEncoder", "Normalizer"]
