"""Several episodes per world: the start pose jittered, reproducibly.

One physics episode per world is a single draw: the crawl on steep flights is sensitive enough
that arithmetic differences of ~1e-13 in the base poses flip whether a world is traversed (see
the README). A rate per world needs several episodes. Episode 0 is the suite's own start pose;
episode k >= 1 moves it by (dx, dy, dyaw), each uniform in +-jitter, drawn from a generator
seeded with (seed, k, world index) so the same arguments give the same episodes on any machine.
Core module: WorldSpec in, WorldSpec out; no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sim_bridge.worlds.spec import WorldSpec


@dataclass(frozen=True)
class StartJitter:
    """Half-widths of the uniform start-pose perturbation of episodes k >= 1."""

    x_m: float = 0.05
    """Along the course [m]."""
    y_m: float = 0.05
    """Sideways [m]."""
    yaw_rad: float = 0.05
    """Heading [rad]."""

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "yaw_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")


def episode_world(world: WorldSpec, episode: int, world_index: int, seed: int = 0,
                  jitter: StartJitter = StartJitter()) -> WorldSpec:
    """The world of episode `episode` (0: unchanged; k >= 1: start + U(-jitter, jitter) per axis)."""
    if episode < 0:
        raise ValueError(f"episode: must be >= 0, got {episode}")
    if episode == 0:
        return world
    rng = np.random.default_rng([int(seed), int(episode), int(world_index)])
    dx, dy, dyaw = rng.uniform(-1.0, 1.0, size=3) * np.array([jitter.x_m, jitter.y_m, jitter.yaw_rad])
    s = world.start
    return replace(world, start=replace(s, x=float(s.x + dx), y=float(s.y + dy), yaw=float(s.yaw + dyaw)))
