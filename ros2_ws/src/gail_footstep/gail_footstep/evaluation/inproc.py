"""One episode in one process: Simulator + StepController + a footstep policy + EpisodeMonitor.

The same cores the ROS graph runs (sim_node, swing_controller_node, expert_planner_node), wired
directly: every control tick (control_rate_hz) the controller reads the simulator's joint
positions, base pose and contact forces and sets the joint targets; when a set of steps completes
the policy is asked for the next four footholds. No laser or elevation map is needed by the expert,
so the scanner is switched off here (the ROS graph runs the mapper anyway).

The controller's terrain (its riser checks, swing apexes and base-height floor) is the world's
exact geometry here (EpisodeConfig.controller_terrain "world"); swing_controller_node has only the
robot's map, and "map" gives the controller no terrain in this loop: its caller fits one to its
own map at every set (learning.envs.physics, closed_loop.MapTerrainSource), as the node does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Callable


from gail_footstep.evaluation.metrics import EpisodeMonitor, MonitorConfig
from gail_footstep.expert.planner import ExpertConfig, ExpertPlanner
from gail_footstep.gait.controller import ControllerConfig, StepController
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.gait.swing import SwingConfig
from sim_bridge.physics.simulator import SimConfig, Simulator
from sim_bridge.profiling import StageTimes
from sim_bridge.robot.transforms import yaw_from_quat


CONTROLLER_TERRAINS = ("world", "map")

TICK_STAGES = ("state", "controller", "physics", "laser", "monitor")
"""The stages of one control tick of this loop, for an optional StageTimes profile: reading the
state, StepController.update (its command and events handed on), the physics steps to the next
tick, on_scan's calls in them (the laser), and the monitor's sample with the fall check. The
planner's time between ticks is in no stage. Lockstep makes three of them serial in the ROS graph
too (tick k's command needs tick k's state, tick k + 1's physics needs that command), so with a
tick of T = 1 / control_rate_hz no transport runs that graph faster than

    rtf_ceiling = T / (state + controller + physics) per tick

The laser is left out of the bound: sim_node runs it in its physics loop, but a scan needs only
the laser's pose at its stamp and the static world (sensors.laser), so it could run beside the
chain."""


@dataclass(frozen=True)
class EpisodeConfig:
    """Limits of one evaluation episode."""

    control_rate_hz: float = 100.0
    """Controller tick rate [Hz]; the physics rate must be a multiple."""
    max_sim_time_s: float = 600.0
    """An episode ends after this much sim time at the latest [s]."""
    hold_after_done_s: float = 1.0
    """Sim time the robot keeps standing after the policy is done or the base traversed [s]."""
    controller_terrain: str = "world"
    """The step controller's terrain: "world" (the exact geometry) or "map" (none from this
    loop: the caller sets ctrl.height_fn from its map at each set, as swing_controller_node) [-]."""

    def __post_init__(self) -> None:
        if self.controller_terrain not in CONTROLLER_TERRAINS:
            raise ValueError(
                f"controller_terrain: must be one of {CONTROLLER_TERRAINS}, got {self.controller_terrain!r}"
            )
        if not self.control_rate_hz > 0.0:
            raise ValueError(f"control_rate_hz: must be > 0, got {self.control_rate_hz}")
        if not self.max_sim_time_s > 0.0:
            raise ValueError(f"max_sim_time_s: must be > 0, got {self.max_sim_time_s}")


def episode_ticks(
    world,
    episode: EpisodeConfig = EpisodeConfig(),
    controller: ControllerConfig = ControllerConfig(),
    swing: SwingConfig = SwingConfig(),
    crawl: CrawlConfig = CrawlConfig(),
    sim_config: SimConfig | None = None,
    monitor: MonitorConfig = MonitorConfig(),
    on_tick: Callable | None = None,
    on_scan: Callable | None = None,
    profile: StageTimes | None = None,
):
    """The episode loop as a generator, for callers that plan step by step (the physics footstep
    env of gail_footstep.learning): yields (sim, ctrl, mon) whenever a set of steps is due and is
    sent the next targets (4, 3) or None (the planner is done); returns (record, monitor) when the
    episode ends (StopIteration.value). on_scan(sim), when given, runs after every physics step at
    the laser's rate (SimConfig.scan_rate_hz; the laser must be enabled). profile, when given, is a
    StageTimes of TICK_STAGES and gets the wall time of each tick's stages."""
    wall0 = time.perf_counter()
    sim_config = sim_config or replace(SimConfig(), laser_enabled=False)
    sim = Simulator(world, sim_config)
    try:
        geometry = sim.geometry
        world_terrain = episode.controller_terrain == "world"
        ctrl = StepController(controller, swing, crawl, height_fn=geometry.height_at if world_terrain else None)
        mon = EpisodeMonitor(geometry, monitor)
        n_sub = max(1, int(round(1.0 / (episode.control_rate_hz * sim_config.time_step_s))))
        scan_period = sim_config.period_steps("scan_rate_hz") if on_scan is not None else 0
        t_done = None
        clock = time.perf_counter
        while True:
            t0 = clock()
            t = sim.time_s
            q = sim.joint_positions()
            p_base, q_base = sim.base_pose()
            forces = sim.foot_contact_forces()
            t_state = clock() - t0
            if not ctrl.busy and ctrl.p_world_stance is not None and t_done is None:
                targets = yield sim, ctrl, mon
                if targets is None:
                    t_done = t
                else:
                    ctrl.set_plan(targets)
            t1 = clock()
            q_cmd, events = ctrl.update(t, q, p_base, q_base, forces)
            for ev in events:
                if ev["event"] == "touchdown":
                    mon.touchdown(ev["leg"], ev["p_world_foot"], ev["t"])
            sim.set_joint_targets(q_cmd)
            mon.command(t, q_cmd)  # joint-target jerk (metrics.py)
            t2, laser_s = clock(), 0.0
            if scan_period:
                for _ in range(n_sub):
                    sim.step(1)
                    if sim.step_count % scan_period == 0:
                        ts = clock()
                        on_scan(sim)
                        laser_s += clock() - ts
            else:
                sim.step(n_sub)
            t3 = clock()
            fell, reason = sim.fall_status()
            mon.sample(
                sim.time_s, *sim.base_pose(), sim.foot_positions_world(), sim.foot_contact_forces(), fell, reason
            )
            if profile is not None:
                for stage, seconds in zip(TICK_STAGES, (t_state, t2 - t1, t3 - t2 - laser_s, laser_s, clock() - t3)):
                    profile.add(stage, seconds)
                profile.tick()
            if on_tick is not None:
                on_tick(sim, ctrl, events)
            if mon.fell or mon.stalled or sim.time_s >= episode.max_sim_time_s:
                break
            if t_done is not None and sim.time_s - t_done >= episode.hold_after_done_s:
                break
        return mon.record(time.perf_counter() - wall0), mon
    finally:
        sim.close()


def run_episode_inproc(
    world,
    episode: EpisodeConfig = EpisodeConfig(),
    controller: ControllerConfig = ControllerConfig(),
    swing: SwingConfig = SwingConfig(),
    crawl: CrawlConfig = CrawlConfig(),
    expert: ExpertConfig = ExpertConfig(),
    sim_config: SimConfig | None = None,
    monitor: MonitorConfig = MonitorConfig(),
    on_tick: Callable | None = None,
    on_scan: Callable | None = None,
    profile: StageTimes | None = None,
) -> tuple[dict, EpisodeMonitor]:
    """Run the expert on one WorldSpec; returns (the per-world record, the monitor). on_scan and
    profile as in episode_ticks."""
    ticks = episode_ticks(world, episode, controller, swing, crawl, sim_config, monitor, on_tick, on_scan, profile)
    planner = None
    try:
        sim, _, _ = next(ticks)
        while True:
            if planner is None:
                planner = ExpertPlanner(sim.geometry, expert, crawl=crawl)
            p_base, q_base = sim.base_pose()
            targets = planner.plan(sim.foot_positions_world(), p_base, yaw_from_quat(q_base))
            sim, _, _ = ticks.send(targets)
    except StopIteration as stop:
        return stop.value
