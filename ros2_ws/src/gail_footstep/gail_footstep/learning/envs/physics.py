"""The physics footstep env: the same Gym API as envs/fast.py over PyBullet + the step controller.

No ROS. The loop is evaluation.inproc.episode_ticks (the one `gail-footstep evaluate --via inproc`
runs), driven one set of steps per `step`; the laser (at its 40 Hz, with noise) is fused into an
elevation_map.core.ElevationMap re-centred on the base after every scan, at the simulator's exact
base pose (the ROS mapper interpolates /odom to the scan stamp: the same pose up to that
interpolation). Per step:
1. action (8,) -> targets (footholds.decode_action: x from the action, y from the steering rule,
   z from the map; as FootstepPolicy / the policy node, with no safety layer);
2. the controller executes the set in physics until the next set is due or the episode ends; with
   controller_terrain "map" its terrain is a staircase fitted to the env's map at the set's start
   (closed_loop.MapTerrainSource, as swing_controller_node), with "world" the exact geometry;
3. observation = observation.policy_view of the map, base and measured feet at that moment.
Reward: base progress along x [m]. terminated: a fall (evaluation.metrics rules). truncated: the
base traversed, a stall, the sim-time limit or max_sets. reset() stands warm_up_s before the
first observation (the policy node waits for the first published map; the mapper publishes at
5 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from elevation_map.core import ElevationMap, ElevationMapConfig
from gail_footstep.closed_loop import MapTerrainSource
from gail_footstep.evaluation.inproc import CONTROLLER_TERRAINS, EpisodeConfig, episode_ticks
from gail_footstep.expert.planner import ExpertConfig, ExpertPlanner
from gail_footstep.learning.envs.fast import footstep_spaces
from gail_footstep.learning.envs.physics_base import PhysicsEnvBase, PhysicsEpisodeConfig
from gail_footstep.learning.footholds import TargetHeightConfig, decode_action
from gail_footstep.learning.observation import ACTION_DIM, ViewConfig, action_from_targets, feet_vector, policy_view
from sim_bridge.physics.simulator import SimConfig
from sim_bridge.robot.transforms import yaw_from_quat


@dataclass(frozen=True)
class PhysicsEnvConfig(PhysicsEpisodeConfig):
    """Physics footstep env parameters (suite, sim-time limit, warm-up: PhysicsEpisodeConfig;
    controller, swing, crawl, map: their own defaults)."""

    max_sets: int = 200
    """Step limit: sets of steps per episode [-]."""
    max_abs_action_m: float = 0.5
    """action_space bound per coordinate [m]."""
    target_height: TargetHeightConfig = field(default_factory=TargetHeightConfig)
    """How an action's z is taken from the map (footholds.TargetHeightConfig, shared with
    FootstepPolicy) [-]."""
    view: ViewConfig = field(default_factory=ViewConfig)
    controller_terrain: str = "world"
    """The step controller's terrain: "world" (the exact geometry) or "map" (fitted to this env's
    map at each set, as swing_controller_node does; evaluation.inproc.EpisodeConfig) [-]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.controller_terrain not in CONTROLLER_TERRAINS:
            raise ValueError(
                f"controller_terrain: must be one of {CONTROLLER_TERRAINS}, got {self.controller_terrain!r}"
            )
        if int(self.max_sets) < 1:
            raise ValueError(f"max_sets: must be >= 1, got {self.max_sets}")
        if not self.max_abs_action_m > 0.0:
            raise ValueError(f"max_abs_action_m: must be > 0, got {self.max_abs_action_m}")


class PhysicsFootstepEnv(PhysicsEnvBase):
    """See the module doc. One world per episode, sampled from the suite (or options["world"])."""

    def __init__(self, config: PhysicsEnvConfig = PhysicsEnvConfig(), worlds: list | None = None,
                 expert: ExpertConfig = ExpertConfig(), map_config: ElevationMapConfig = ElevationMapConfig()):
        super().__init__(config.suite_path, worlds, map_config)
        self.config, self.expert_config = config, expert
        self.observation_space, self.action_space = footstep_spaces(config.view, config.max_abs_action_m)
        self._ticks = None
        self.terrain: MapTerrainSource | None = None

    # ------------------------------------------------------------------ loop

    def _send(self, targets) -> bool:
        """Advance the episode to the next due set; False when it ended (self.record set)."""
        if self.terrain is not None and targets is not None:  # the controller's terrain for this set
            self.terrain.update(self.map.elevation, self.map_centre_xy(), self.map_config.resolution_m, self.sim.time_s)
            self.ctrl.height_fn, _ = self.terrain.height_fn(self.ctrl.p_world_stance, self.sim.time_s)
        try:
            self.sim, self.ctrl, self.mon = self._ticks.send(targets)
            return True
        except StopIteration as stop:
            self.record, self.mon = stop.value
            self._ticks = None
            return False

    def close(self) -> None:
        if self._ticks is not None:
            self._ticks.close()  # the generator's finally closes the simulator
            self._ticks = None

    @property
    def p_base(self) -> np.ndarray:
        return np.asarray(self.sim.base_pose()[0], dtype=float)

    @property
    def yaw_rad(self) -> float:
        return float(yaw_from_quat(self.sim.base_pose()[1]))

    @property
    def feet(self) -> np.ndarray:
        return np.asarray(self.sim.foot_positions_world(), dtype=float)

    def _obs(self) -> dict:
        p = self.p_base
        return policy_view(self.map.elevation, self.map_centre_xy(), p, feet_vector(self.feet, p), self.config.view)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.close()
        world = self._draw_world(options)
        self.n_sets = 0
        self.map = ElevationMap(self.map_config)
        sim_config = replace(SimConfig(), seed=int(self.np_random.integers(2**31)))
        ep = EpisodeConfig(max_sim_time_s=self.config.max_sim_time_s, controller_terrain=self.config.controller_terrain)
        self.terrain = MapTerrainSource() if self.config.controller_terrain == "map" else None
        self._ticks = episode_ticks(world, ep, sim_config=sim_config, on_scan=self._fuse_scan)
        self.sim, self.ctrl, self.mon = next(self._ticks)
        self.planner = ExpertPlanner(self.sim.geometry, self.expert_config)
        self.geometry = self.sim.geometry
        # Stand (hold the current feet: an empty set) until warm_up_s, fusing scans.
        while self.sim.time_s < self.config.warm_up_s and self._ticks is not None:
            self._send(self.feet)
        return self._obs(), self._info()

    def expert_action(self) -> np.ndarray | None:
        targets = self.planner.plan(self.feet, self.p_base, self.yaw_rad)
        return None if targets is None else action_from_targets(targets, self.feet).astype(np.float32)

    def targets(self, action) -> np.ndarray:
        """The targets (4, 3) one action becomes (module doc, step 1)."""
        a = np.asarray(action, dtype=float).reshape(ACTION_DIM)
        return decode_action(a, self.feet, self.yaw_rad, self.map.elevation, self.map_centre_xy(),
                             self.map_config.resolution_m, self.config.target_height)

    def step(self, action):
        return self.step_targets(self.targets(action))

    def step_targets(self, p_world_targets):
        """step() from four targets (4, 3) in `odom` as given; None = the planner is done."""
        if self._ticks is None:
            raise RuntimeError("step: the episode has ended; call reset()")
        x0 = float(self.p_base[0])
        self.n_sets += 1
        running = self._send(None if p_world_targets is None else np.asarray(p_world_targets, dtype=float))
        # The simulator is closed once the episode ended: a zero observation then.
        obs = self._obs() if running else self._zeros_like_space(self.observation_space)
        mon = self.mon
        reward = float(self.p_base[0] - x0) if running else 0.0
        terminated, success, reason = self._outcome(mon)
        truncated = not terminated and (not running or success or self.n_sets >= self.config.max_sets)
        if success and running:
            self.close()
            self.record = mon.record(0.0)
        return obs, reward, terminated, bool(truncated), self._info(reason, success)


def run_episode_physics(world, policy, config: PhysicsEnvConfig = PhysicsEnvConfig()) -> tuple[dict, object]:
    """(record, EpisodeMonitor) of a learned FootstepPolicy on one WorldSpec in physics, through
    exactly the node's path (FootstepPolicy.act on the env's own map, with its safety layer);
    `gail-footstep evaluate --via inproc --policy PATH`. The record's "safety" holds the layer's
    counts (learning.safety.SafetyStats). policy None: the env's scripted expert plans (on the
    exact geometry; the controller under it on the map with controller_terrain "map")."""
    env = PhysicsFootstepEnv(replace(config, max_sets=10**6), worlds=[world])
    env.reset(seed=0, options={"world": world.name})
    if hasattr(policy, "reset"):
        policy.reset()
    try:
        while env._ticks is not None:
            if policy is None:
                t = env.planner.plan(env.feet, env.p_base, env.yaw_rad)
            else:
                t = policy.act(env.map.elevation, env.map_centre_xy(), env.p_base, env.yaw_rad, env.feet)
            env.step_targets(t)
        record = dict(env.record)
        if hasattr(policy, "stats"):
            record["safety"] = policy.stats  # learning.safety.SafetyStats.to_dict
        return record, env.mon
    finally:
        env.close()
