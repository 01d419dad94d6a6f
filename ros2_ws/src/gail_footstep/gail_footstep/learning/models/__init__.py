"""Networks: CNN map encoder, Gaussian actor-critic, discriminator D(s, a), frozen normalisers."""

from .actor_critic import ACTORS, ActorCritic
from .discriminator import Discriminator
from .encoder import ObsEncoder
from .normalizer import Normalizer
from .per_leg import PerLegActor

__all__ = ["ACTORS", "ActorCritic", "PerLegActor", "Discriminator", "ObsEncoder", "Normalizer"]
