"""Closed-loop evaluation in the fast env with the physics path's metrics (`evaluate --via fast`).

One episode per world: a planner (the scripted expert, or a learned FootstepPolicy through exactly
the node's path: policy view -> mean action -> targets -> map lift -> workspace clamp) proposes four
targets per set; FastFootstepEnv.step_targets checks and executes them. The same
evaluation.metrics.EpisodeMonitor as --via inproc / ros is fed one sample per landed leg (the
pre-swing base pose of that leg, the feet so far, all four loaded: the fast env has no flight
phase) and one touchdown per leg, so records and summary have the physics path's keys, plus
"reason" (why it ended) and "sets".

Differences from physics, read the numbers with them in mind: an infeasible set ends the episode
(the controller would refuse the leg and keep going, so physics may recover or stall where the fast
env stops; reason says which check failed); "fell" is the fall-equivalent of the feasibility check;
sim time is the env's kinematic clock (base speed + swing time), not dynamics.
"""

from __future__ import annotations

import time

import numpy as np

from gail_footstep.evaluation.metrics import EpisodeMonitor, MonitorConfig
from sim_bridge.robot.model import LEG_NAMES
from sim_bridge.robot.transforms import matrix_to_quat

LOADED_N = 100.0
"""Contact force given to the monitor for a standing foot (any value >= its threshold) [N]."""


def expert_planner(env):
    """targets (4, 3) or None (done) from the env's privileged scripted expert."""
    return env.planner.plan(env.feet, env.p_base, env.yaw_rad)


def policy_planner(policy):
    """A planner from a learning.policy.FootstepPolicy: the node's act() on the env's own map."""

    def plan(env):
        return policy.act(env.map.elevation, env.map_centre_xy(), env.p_base, env.yaw_rad, env.feet)

    return plan


def run_episode_fast(env, world_name: str, planner, seed: int = 0, monitor: MonitorConfig = MonitorConfig(),
                     max_sim_time_s: float = 600.0):
    """(record, EpisodeMonitor) of one closed-loop episode of `planner` on `world_name` (module doc)."""
    wall0 = time.perf_counter()
    env.reset(seed=seed, options={"world": world_name})
    mon = EpisodeMonitor(env.geometry, monitor)
    loaded = np.full(4, LOADED_N)
    mon.sample(env.t_s, env.p_base, matrix_to_quat(env.R_base), env.feet, loaded)
    reason, sets = "", 0
    while not mon.finished:
        if env.t_s >= max_sim_time_s:
            reason = "sim-time limit"
            break
        targets = planner(env)
        if targets is None:
            reason = "planner done"
            break
        t0, feet = env.t_s, env.feet.copy()
        _, _, term, trunc, info = env.step_targets(targets)
        sets += 1
        res = env.last_result
        # One sample + touchdown per landed leg, in crawl order, at its pre-swing base pose.
        order = list(env.crawl.order)
        n_landed = 4 if res.ok else _failed_position(res.reason, order)
        landed = order[:n_landed]
        for k, leg in enumerate(landed):
            feet[leg] = res.p_world_feet[leg]
            t = t0 + (k + 1) / 4.0 * (env.t_s - t0)
            p_b, R_b = res.base_poses[k]
            mon.touchdown(LEG_NAMES[leg], feet[leg], t)
            mon.sample(t, p_b, matrix_to_quat(R_b), feet, loaded)
        if term:
            reason = info["reason"]
            if "fall-equivalent" in reason:
                mon.fell, mon.fall_reason = True, reason
            break
        mon.sample(env.t_s, env.p_base, matrix_to_quat(env.R_base), env.feet, loaded)
        if trunc:
            reason = "goal" if info["success"] else "step limit"
            break
    if mon.traversed:
        reason = reason or "traversed"
    rec = mon.record(time.perf_counter() - wall0)
    rec.update({"reason": reason, "sets": sets})
    return rec, mon


def _failed_position(reason: str, order: list) -> int:
    """Legs landed before the failing one: its position in the crawl order (check_set's reasons
    start with the leg name; 0 for a set-level reason such as a non-finite target)."""
    name = reason.split(":", 1)[0]
    return order.index(LEG_NAMES.index(name)) if name in LEG_NAMES else 0
