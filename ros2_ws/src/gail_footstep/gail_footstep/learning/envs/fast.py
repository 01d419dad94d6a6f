"""The fast footstep env: the same worlds, laser and elevation-map core as physics, no dynamics.

"Two speeds of the same world" (shared/DESIGN.md). Per step (one set of four steps):
1. action (8,) -> four targets (footholds.decode_action: x from the action, y from the steering
   rule, z from the map), optionally through the safety layer's verifier (FastEnvConfig.safety:
   a refused set holds the feet, as in the policy node);
2. envs.fast_check.check_set: foothold on a tread and off the edges, step length, swing clearance,
   support polygon, reach, fall-equivalent, leg by leg in crawl order; a failure terminates;
3. the base is placed kinematically at each pre-swing pose the crawl would move it to (the same
   gait.crawl functions the step controller uses); the laser (sim_bridge.sensors.laser, with its
   noise) scans from poses interpolated along that path every scan_spacing_m, each scan fused
   into an elevation_map.core.ElevationMap re-centred on the base (move_to), stamps advancing at
   the crawl's base speed plus one swing time per leg (one scan per scan_spacing_m of scan-line
   motion: base x, height and pitch; see _scan_along);
4. observation = observation.policy_view(map, base, feet) at the last pre-swing pose (where the
   physics base stands when the next plan is asked for).
At reset: initial_scans at the start pose, then the controller's start-up survey (its pitch down
and back, gait/controller.survey_pose) scanned along the way, as in physics.
Ends: terminated on an infeasible set or a fall-equivalent; truncated at the world's end (the
expert's goal x, info["success"] = True) or after max_sets.
What differs from physics (README): no base sway, no slip or early touchdown, feet land exactly on
the surface below the target, far fewer scans per metre (one per scan_spacing_m instead of one per
~3 mm at 40 Hz), and the swing path is only checked, not simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from elevation_map.core import ElevationMap, ElevationMapConfig
from gail_footstep.expert.planner import ExpertConfig, ExpertPlanner
from gail_footstep.gait.controller import ControllerConfig, survey_pose
from gail_footstep.gait.crawl import CrawlConfig, base_pose_for_footholds
from gail_footstep.learning.envs.base import FootstepEnv
from gail_footstep.learning.envs.fast_check import FastCheckConfig, check_set
from gail_footstep.learning.footholds import TargetHeightConfig, decode_action
from gail_footstep.learning.safety import SafetyLayer
from gail_footstep.learning.observation import (
    ACTION_DIM,
    FEET_DIM,
    ViewConfig,
    action_from_targets,
    feet_vector,
    policy_view,
)
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import make_T, matrix_to_rpy, rpy_to_matrix
from sim_bridge.sensors.laser import LaserConfig, LaserScanner
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import load_suite


@dataclass(frozen=True)
class FastEnvConfig:
    """Fast env parameters (the gait, expert and map parts keep their own configs)."""

    suite_path: str = "worlds/train.yaml"
    """Suite file whose worlds reset() samples from [path]."""
    max_sets: int = 120
    """Step limit: sets of steps per episode [-]."""
    scan_spacing_m: float = 0.02
    """One laser scan per this much base travel along x (one map cell) [m]."""
    scan_lever_m: float = 0.9
    """Distance from the laser to its ground line (~0.66-0.88 m ahead of the base): scan-line
    motion per rad of base pitch [m/rad]."""
    initial_scans: int = 5
    """Scans fused at the start pose before the first observation [-]."""
    swing_time_s: float = 0.6
    """Sim time one swing adds to the map stamps [s]."""
    max_abs_action_m: float = 0.5
    """action_space bound per coordinate [m]."""
    target_height: TargetHeightConfig = field(default_factory=TargetHeightConfig)
    """How an action's z is taken from the map (footholds.TargetHeightConfig, shared with
    FootstepPolicy) [-]."""
    safety: str = "none"
    """Each action's set through the safety layer (learning.safety: "verifier" checks it on the map
    and holds the feet when it fails; "none": as decoded) [-]."""
    check: FastCheckConfig = field(default_factory=FastCheckConfig)
    view: ViewConfig = field(default_factory=ViewConfig)

    def __post_init__(self) -> None:
        if int(self.max_sets) < 1:
            raise ValueError(f"max_sets: must be >= 1, got {self.max_sets}")
        for name in ("scan_spacing_m", "max_abs_action_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if int(self.initial_scans) < 1:
            raise ValueError(f"initial_scans: must be >= 1, got {self.initial_scans}")


def footstep_spaces(view: ViewConfig, max_abs_action_m: float) -> tuple[gym.spaces.Dict, gym.spaces.Box]:
    """(observation_space, action_space) of the footstep envs."""
    lo = np.zeros(view.map_shape, dtype=np.float32)
    hi = np.ones(view.map_shape, dtype=np.float32)
    lo[0], hi[0] = -view.height_clip_m, view.height_clip_m
    obs = gym.spaces.Dict(
        {
            "map": gym.spaces.Box(lo, hi, dtype=np.float32),
            "feet": gym.spaces.Box(-3.0, 3.0, shape=(FEET_DIM,), dtype=np.float32),
        }
    )
    act = gym.spaces.Box(-max_abs_action_m, max_abs_action_m, shape=(ACTION_DIM,), dtype=np.float32)
    return obs, act


class FastFootstepEnv(FootstepEnv):
    """See the module doc. One world per episode, sampled from the suite (or options["world"])."""

    def __init__(
        self,
        config: FastEnvConfig = FastEnvConfig(),
        worlds: list | None = None,
        expert: ExpertConfig = ExpertConfig(),
        crawl: CrawlConfig = CrawlConfig(),
        controller: ControllerConfig = ControllerConfig(),
        map_config: ElevationMapConfig = ElevationMapConfig(),
        laser: LaserConfig = LaserConfig(),
    ):
        self.config, self.expert_config, self.crawl, self.controller = config, expert, crawl, controller
        self.map_config, self.laser_config = map_config, laser
        self.worlds = list(worlds) if worlds is not None else list(load_suite(config.suite_path).worlds)
        if not self.worlds:
            raise ValueError("FastFootstepEnv: no worlds")
        self._cache: dict[str, tuple] = {}
        self.observation_space, self.action_space = footstep_spaces(config.view, config.max_abs_action_m)
        self._angles = laser.angles()
        self._p_nom = nominal_foot_positions(ANYMAL_B)
        self.world_name = ""
        self.safety = SafetyLayer(config.safety)

    # ------------------------------------------------------------------ helpers
    def _world(self, name: str):
        if name not in self._cache:
            spec = next((w for w in self.worlds if w.name == name), None)
            if spec is None:
                raise KeyError(f"world {name!r} not in {[w.name for w in self.worlds]}")
            g = TerrainGeometry.from_spec(spec)
            self._cache[name] = (g, ExpertPlanner(g, self.expert_config))
        return self._cache[name]

    def _scan(self, p: np.ndarray, R: np.ndarray) -> None:
        T_world_base = make_T(p, R)
        self.map.move_to(float(p[0]), float(p[1]))
        ranges = self.scanner.scan_from_base(T_world_base)
        self.map.fuse_scan(ranges, self._angles, T_world_base @ ANYMAL_B.T_base_laser(), self.t_s)

    def _scan_along(self, p0: np.ndarray, R0: np.ndarray, p1: np.ndarray, R1: np.ndarray) -> None:
        # Linear in position and in roll-pitch-yaw. One scan per scan_spacing_m of motion of the
        # scan line: its ground intersection moves with the base's x, with its height (the tilted
        # plane meets the ground farther ahead as the base rises) and with its pitch (about
        # scan_lever_m per rad), so climbing a riser or pitching onto a flight sweeps it as far as
        # walking does. Counting x alone left unmapped rows on the treads that physics (a scan per
        # ~3 mm at 40 Hz) maps.
        d = float(np.linalg.norm(p1[:2] - p0[:2]))
        rpy0, rpy1 = matrix_to_rpy(R0), matrix_to_rpy(R1)
        sweep = max(abs(float(p1[0] - p0[0])), abs(float(p1[2] - p0[2])),
                    self.config.scan_lever_m * float(np.max(np.abs(rpy1 - rpy0))))
        n = max(1, math.ceil(sweep / self.config.scan_spacing_m))
        for k in range(1, n + 1):
            s = k / n
            self.t_s += d / n / self.crawl.base_speed_m_s
            self._scan(p0 + s * (p1 - p0), rpy_to_matrix(*(rpy0 + s * (rpy1 - rpy0))))

    @property
    def yaw_rad(self) -> float:
        return float(matrix_to_rpy(self.R_base)[2])

    def _obs(self) -> dict:
        return policy_view(
            self.map.elevation, self.map_centre_xy(), self.p_base, feet_vector(self.feet, self.p_base), self.config.view
        )

    def _info(self, reason: str = "", success: bool = False) -> dict:
        return {"reason": reason, "success": success, "world": self.world_name}

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        names = [w.name for w in self.worlds]
        name = (options or {}).get("world") or names[int(self.np_random.integers(len(names)))]
        self.world_name = name
        self.geometry, self.planner = self._world(name)
        self.planner.reset()  # cached per world: no stuck count from the last episode
        self.scanner = LaserScanner(self.laser_config, self.geometry, seed=int(self.np_random.integers(2**31)))
        self.map = ElevationMap(self.map_config)
        sp = self.geometry.start_pose
        c, s = math.cos(sp.yaw), math.sin(sp.yaw)
        xy = np.array([sp.x, sp.y]) + self._p_nom[:, :2] @ np.array([[c, s], [-s, c]])
        z = np.asarray(self.geometry.height_at(xy[:, 0], xy[:, 1])) + ANYMAL_B.foot_radius_m
        self.feet = np.column_stack([xy, z])
        self.p_base, self.R_base = base_pose_for_footholds(self.feet, self._p_nom, self.crawl)
        self.t_s, self.n_sets = 0.0, 0
        for _ in range(self.config.initial_scans):
            self.t_s += 1.0 / self.laser_config.rate_hz
            self._scan(self.p_base, self.R_base)
        # The controller's start-up survey (gait/controller.py: the trunk pitches down and back
        # before the first set), the same pose, scanned along the way down and up again.
        p_low, R_low, theta = survey_pose(self.p_base, self.R_base, self.feet, self.controller)
        if theta > 0.0:
            self._scan_along(self.p_base, self.R_base, p_low, R_low)
            self._scan_along(p_low, R_low, self.p_base, self.R_base)
        return self._obs(), self._info()

    def expert_action(self) -> np.ndarray | None:
        targets = self.planner.plan(self.feet, self.p_base, self.yaw_rad)
        return None if targets is None else action_from_targets(targets, self.feet).astype(np.float32)

    def map_centre_xy(self) -> tuple[float, float]:
        L = self.map_config.length_cells * self.map_config.resolution_m
        return (self.map.x_min + 0.5 * L, self.map.y_min + 0.5 * L)

    def step(self, action):
        a = np.asarray(action, dtype=float).reshape(ACTION_DIM)
        res = self.map_config.resolution_m
        targets = decode_action(a, self.feet, self.yaw_rad, self.map.elevation, self.map_centre_xy(), res,
                                self.config.target_height)
        if self.safety.mode != "none":
            targets, _ = self.safety.choose([targets], self.feet, self.map.elevation, self.map_centre_xy(), res)
        return self.step_targets(targets)

    def step_targets(self, p_world_targets: np.ndarray):
        """step() from four foothold targets (4, 3) in `odom`, used as given (no action
        conversion, no map lift): for planners that produce targets (the expert, FootstepPolicy.act).
        The checked set is kept in self.last_result (envs.fast_check.SetResult). A refused set
        (terminated) leaves the env as it was, so a caller may step again from the same state (DART
        and DAgger collection: learning.utils.expert_data)."""
        targets = np.asarray(p_world_targets, dtype=float).reshape(4, 3)
        res = check_set(self.geometry, self.feet, targets, self.config.check, self.crawl, self.controller)
        self.last_result = res
        if not res.ok:  # refused: nothing moved, and the set is not counted toward max_sets
            return self._obs(), 0.0, True, False, self._info(res.reason)
        self.n_sets += 1
        x0 = float(self.p_base[0])
        p, R = self.p_base, self.R_base
        for p1, R1 in res.base_poses:
            self._scan_along(p, R, p1, R1)
            self.t_s += self.config.swing_time_s
            p, R = p1, R1
        self.feet, self.p_base, self.R_base = res.p_world_feet, p, R
        success = self.planner.done(self.p_base)
        truncated = success or self.n_sets >= self.config.max_sets
        return self._obs(), float(self.p_base[0] - x0), False, bool(truncated), self._info("", bool(success))
