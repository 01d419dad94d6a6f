"""What the two physics envs (footstep: envs/physics.py, joint: envs/joint_physics.py) share.

Both run PyBullet worlds of one suite, fuse the simulated laser (40 Hz, with noise) into an
elevation_map.core.ElevationMap at the simulator's exact base pose, and end an episode by the
evaluation.metrics rules. This module owns those parts once:
- PhysicsEpisodeConfig: the suite, the sim-time limit and the warm-up, validated;
- PhysicsEnvBase: the world list, the per-episode world draw (the suite's own, or
  options["world"]), the scan fusion, the map's centre, and the outcome of a step (terminated on
  a fall, success on a traversal without one, the reason string of the info dict).
The subclasses own their action, observation and loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from elevation_map.core import ElevationMap, ElevationMapConfig
from gail_footstep.learning.envs.base import FootstepEnv
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.sensors.laser import LaserConfig
from sim_bridge.worlds.spec import WorldSpec, load_suite


@dataclass(frozen=True)
class PhysicsEpisodeConfig:
    """The episode limits both physics envs take."""

    suite_path: str = "worlds/smoke.yaml"
    """Suite file whose worlds reset() samples from [path]."""
    max_sim_time_s: float = 600.0
    """Sim-time limit of one episode [s]."""
    warm_up_s: float = 0.3
    """Standing time with the laser fused before the first observation [s]."""

    def __post_init__(self) -> None:
        if not self.max_sim_time_s > 0.0:
            raise ValueError(f"max_sim_time_s: must be > 0, got {self.max_sim_time_s}")
        if not self.warm_up_s >= 0.0:
            raise ValueError(f"warm_up_s: must be >= 0, got {self.warm_up_s}")


class PhysicsEnvBase(FootstepEnv):
    """The shared half of a physics env (module doc). Subclasses set self.map in reset()."""

    map: ElevationMap

    def __init__(self, suite_path: str, worlds: list | None, map_config: ElevationMapConfig):
        self.map_config = map_config
        self.worlds = list(worlds) if worlds is not None else list(load_suite(suite_path).worlds)
        if not self.worlds:
            raise ValueError(f"{type(self).__name__}: no worlds")
        self._angles = LaserConfig().angles()
        self.world_name = ""
        self.record: dict | None = None

    def _draw_world(self, options: dict | None) -> WorldSpec:
        """options["world"] by name, else one of the suite's worlds drawn with self.np_random (call
        after gymnasium's reset(seed=...)); sets world_name and clears record."""
        names = [w.name for w in self.worlds]
        name = (options or {}).get("world") or names[int(self.np_random.integers(len(names)))]
        self.world_name, self.record = name, None
        return next(w for w in self.worlds if w.name == name)

    def _fuse_scan(self, sim) -> None:
        """Re-centre the map on the base, then fuse the simulator's current scan at its exact
        pose: T_world_laser = T_world_base T_base_laser (ANYmal's mount)."""
        T_world_base = sim.T_world_base()
        self.map.move_to(float(T_world_base[0, 3]), float(T_world_base[1, 3]))
        self.map.fuse_scan(sim.laser_scan(), self._angles, T_world_base @ ANYMAL_B.T_base_laser(), sim.time_s)

    def map_centre_xy(self) -> tuple[float, float]:
        """The map's centre (x, y) in odom [m]: its minimum corner plus half its side."""
        L = self.map_config.length_cells * self.map_config.resolution_m
        return (self.map.x_min + 0.5 * L, self.map.y_min + 0.5 * L)

    def _info(self, reason: str = "", success: bool = False) -> dict:
        return {"reason": reason, "success": success, "world": self.world_name}

    @staticmethod
    def _outcome(mon) -> tuple[bool, bool, str]:
        """(terminated, success, reason) from an evaluation.metrics.EpisodeMonitor: terminated on
        a fall, success on a traversal without one; reason is the fall's, 'stalled' or ''."""
        terminated = bool(mon.fell)
        success = bool(mon.traversed and not mon.fell)
        reason = mon.fall_reason if mon.fell else ("stalled" if mon.stalled else "")
        return terminated, success, reason

    @staticmethod
    def _zeros_like_space(space) -> dict:
        """A zero observation of a Dict space (the state after the simulator closed)."""
        return {k: np.zeros(v.shape, dtype=v.dtype) for k, v in space.spaces.items()}
