"""The joint-mode physics env (issue 7): one decision every 100 ms, action = Delta q (12,).

The same Gym API and info keys as the footstep envs (envs/base.py), over PyBullet with no footstep
planner: the policy's Delta q is executed by learning.joint_space.JointExecutor (FK of each RRR
leg -> the footstep controller's workspace clamp + IK -> joint limits) and the target is reached by
linear interpolation over the 10 control ticks (100 Hz) of the next 100 ms. The laser (40 Hz,
noise) is fused into an elevation_map.core.ElevationMap at the simulator's base pose, as in
envs/physics.py. Every control tick feeds the shared EpisodeMonitor (falls, traversal, stall,
joint-target jerk, drift), so records match `gail-footstep evaluate` for the footstep modes.

observation: {"map": observation.policy_view map (2, n_x, n_y), "feet": the joint stack (48,),
             or (72,) with JointModeConfig.stack = 'q+contact+attitude'} (learning.joint_space);
reward: base progress along x over the decision [m] (GAIL replaces it);
terminated: a fall; truncated: traversed (info["success"]), a stall, the sim-time limit or
max_decisions. reset() stands warm_up_s on the settled joint angles, fusing scans, before the
first observation. expert_action() is None: the expert is a footstep planner; joint-space expert
actions come from recordings (data.extract.joint_pairs).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np

from elevation_map.core import ElevationMap, ElevationMapConfig
from gail_footstep.evaluation.metrics import ContactTouchdowns, EpisodeMonitor, MonitorConfig
from gail_footstep.learning.envs.fast import footstep_spaces
from gail_footstep.learning.envs.physics_base import PhysicsEnvBase, PhysicsEpisodeConfig
from gail_footstep.learning.joint_space import (
    JointExecutor, JointModeConfig, JointStack, frame_vector, interpolate_targets,
)
from gail_footstep.learning.observation import ViewConfig, policy_view
from sim_bridge.physics.simulator import SimConfig, Simulator
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES
from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix

_NO_FEET = np.zeros(8)


@dataclass(frozen=True)
class JointEnvConfig(PhysicsEpisodeConfig):
    """Joint-mode physics env parameters (suite, sim-time limit, warm-up: PhysicsEpisodeConfig)."""

    max_decisions: int = 6000
    """Step limit: decisions (100 ms each) per episode [-]."""
    control_rate_hz: float = 100.0
    """Rate of the interpolated joint targets [Hz]; the physics rate must be a multiple."""
    expert_lead_s: float = 0.0
    """Diagnostic hand-over: the expert (ExpertPlanner + StepController) drives the first
    expert_lead_s of sim time, then the policy takes over from the expert's own gait state (an
    on-distribution start); 0 = the policy from the standing spawn pose, as evaluated [s]."""
    joint: JointModeConfig = field(default_factory=JointModeConfig)
    view: ViewConfig = field(default_factory=ViewConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if int(self.max_decisions) < 1:
            raise ValueError(f"max_decisions: must be >= 1, got {self.max_decisions}")
        if not self.expert_lead_s >= 0.0:
            raise ValueError(f"expert_lead_s: must be >= 0, got {self.expert_lead_s}")
        if not self.control_rate_hz > 0.0:
            raise ValueError(f"control_rate_hz: must be > 0, got {self.control_rate_hz}")


def joint_spaces(config: JointEnvConfig) -> tuple[gym.spaces.Dict, gym.spaces.Box]:
    q_lo, q_hi = ANYMAL_B.joint_limits()
    lo, hi = q_lo - 0.5, q_hi + 0.5
    if config.joint.stack != "q":  # contact flags in [0, 1], roll and pitch in [-pi, pi]
        lo = np.concatenate([lo, np.zeros(4), np.full(2, -np.pi)])
        hi = np.concatenate([hi, np.ones(4), np.full(2, np.pi)])
    h = config.joint.history
    obs = gym.spaces.Dict({
        "map": footstep_spaces(config.view, 1.0)[0]["map"],  # the footstep envs' map view
        "feet": gym.spaces.Box(np.tile(lo, h).astype(np.float32), np.tile(hi, h).astype(np.float32), dtype=np.float32),
    })
    b = config.joint.max_abs_delta_rad
    return obs, gym.spaces.Box(-b, b, shape=(12,), dtype=np.float32)


class JointPhysicsEnv(PhysicsEnvBase):
    """See the module doc. One world per episode, sampled from the suite (or options["world"])."""

    def __init__(self, config: JointEnvConfig = JointEnvConfig(), worlds: list | None = None,
                 map_config: ElevationMapConfig = ElevationMapConfig(), monitor: MonitorConfig = MonitorConfig()):
        super().__init__(config.suite_path, worlds, map_config)
        self.config, self.monitor_config = config, monitor
        self.observation_space, self.action_space = joint_spaces(config)
        self.sim = None

    # ------------------------------------------------------------------ loop
    def _tick(self, q_cmd: np.ndarray) -> None:
        sim, mon = self.sim, self.mon
        sim.set_joint_targets(q_cmd)
        mon.command(sim.time_s, q_cmd)
        for _ in range(self._n_sub):
            sim.step(1)
            if sim.step_count % self._scan_period == 0:
                self._fuse_scan(sim)
        fell, reason = sim.fall_status()
        feet, forces = sim.foot_positions_world(), sim.foot_contact_forces()
        mon.sample(sim.time_s, *sim.base_pose(), feet, forces, fell, reason)
        # Touchdowns for the edge-distance figures (no controller events here; metrics.py).
        for leg in self._touchdowns.update(sim.time_s, forces):
            mon.touchdown(LEG_NAMES[leg], feet[leg], sim.time_s)

    def _obs(self) -> dict:
        p = np.asarray(self.sim.base_pose()[0], dtype=float)
        v = policy_view(self.map.elevation, self.map_centre_xy(), p, _NO_FEET, self.config.view)
        return {"map": v["map"], "feet": np.clip(self.stack.vector(), self.observation_space["feet"].low,
                                                 self.observation_space["feet"].high)}

    def _frame(self) -> np.ndarray:
        rpy = matrix_to_rpy(quat_to_matrix(np.asarray(self.sim.base_pose()[1], dtype=float)))
        return frame_vector(
            self.sim.joint_positions(), self.sim.foot_contact_forces(), rpy[:2], self.config.joint.stack
        )

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.close()
        world = self._draw_world(options)
        self.n_decisions = 0
        sim_config = replace(SimConfig(), seed=int(self.np_random.integers(2**31)))
        self.sim = Simulator(world, sim_config)
        self._n_sub = max(1, int(round(1.0 / (self.config.control_rate_hz * sim_config.time_step_s))))
        self._scan_period = sim_config.period_steps("scan_rate_hz")
        self._ticks_per_decision = max(1, int(round(self.config.joint.period_s * self.config.control_rate_hz)))
        self.map = ElevationMap(self.map_config)
        self.mon = EpisodeMonitor(self.sim.geometry, self.monitor_config)
        self.geometry = self.sim.geometry
        self.executor = JointExecutor(self.config.joint)
        self._touchdowns = ContactTouchdowns(self.monitor_config.contact_threshold_n)
        q0 = self.sim.joint_positions()
        self.executor.reset(q0)
        self.stack = JointStack(self.config.joint.history, self.config.joint.frame_dim)
        self.stack.reset(self._frame())
        t_next = self.sim.time_s + self.config.joint.period_s
        lead = self._expert_lead() if self.config.expert_lead_s > 0.0 else None
        while self.sim.time_s < max(self.config.warm_up_s, self.config.expert_lead_s) - 1e-9:
            q_cmd = self.executor.q_cmd if lead is None else lead()
            self._tick(q_cmd)
            if self.sim.time_s >= t_next - 1e-9:
                self.stack.push(self._frame())
                t_next += self.config.joint.period_s
        if lead is not None:
            self.executor.reset(q_cmd)
        return self._obs(), self._info()

    def _expert_lead(self):
        """One expert control tick per call -> q_cmd (12,) (the inproc loop's body)."""
        from gail_footstep.expert.planner import ExpertPlanner
        from gail_footstep.gait.controller import StepController
        from sim_bridge.robot.transforms import yaw_from_quat

        ctrl = StepController(height_fn=self.geometry.height_at)
        planner = ExpertPlanner(self.geometry)

        def tick() -> np.ndarray:
            sim = self.sim
            p, q = sim.base_pose()
            if not ctrl.busy and ctrl.p_world_stance is not None:
                targets = planner.plan(sim.foot_positions_world(), p, yaw_from_quat(q))
                if targets is not None:
                    ctrl.set_plan(targets)
            q_cmd, events = ctrl.update(sim.time_s, sim.joint_positions(), p, q, sim.foot_contact_forces())
            for ev in events:
                if ev["event"] == "touchdown":
                    self.mon.touchdown(ev["leg"], ev["p_world_foot"], ev["t"])
            return q_cmd

        return tick

    def expert_action(self) -> np.ndarray | None:
        return None

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("step: the episode has ended; call reset()")
        x0 = float(self.sim.base_pose()[0][0])
        q_from = self.executor.q_cmd.copy()
        q_to = self.executor.target(self.sim.joint_positions(), np.asarray(action, dtype=float))
        for q_cmd in interpolate_targets(q_from, q_to, self._ticks_per_decision):
            self._tick(q_cmd)
            if self.mon.fell:
                break
        self.n_decisions += 1
        self.stack.push(self._frame())
        mon = self.mon
        obs = self._obs()
        reward = float(self.sim.base_pose()[0][0] - x0)
        terminated, success, reason = self._outcome(mon)
        truncated = not terminated and (
            success
            or mon.stalled
            or self.sim.time_s >= self.config.max_sim_time_s
            or self.n_decisions >= self.config.max_decisions
        )
        if terminated or truncated:
            self.record = mon.record(0.0)
            self.close()
        return obs, reward, terminated, bool(truncated), self._info(reason, success)


def run_episode_joint(world, policy, config: JointEnvConfig = JointEnvConfig()) -> tuple[dict, EpisodeMonitor]:
    """(record, EpisodeMonitor) of a JointPolicy on one WorldSpec in physics (`gail-footstep
    evaluate --via inproc --policy <joint checkpoint>`). The policy's own joint config (smoothing,
    anchor) is the env's, so the checkpoint alone decides how its actions are executed."""
    import time

    wall0 = time.perf_counter()
    env = JointPhysicsEnv(replace(config, joint=policy.joint, view=policy.view, max_decisions=10**7), worlds=[world])
    obs, _ = env.reset(seed=0, options={"world": world.name})
    try:
        while env.sim is not None:
            obs, *_ = env.step(policy.action(obs))
        env.record["wall_time_s"] = round(time.perf_counter() - wall0, 3)
        return env.record, env.mon
    finally:
        env.close()
