"""Bench group of the learning package: policy_inference_ms, stance_guard_ms and fast_env_steps_per_s
(one core)."""

from __future__ import annotations

import time

import numpy as np
import torch


def _policy():
    """The shipped GAIL policy (its actor, as the demo runs it) without its stance guard (timed
    apart, _time_guard); a fresh CNN policy without one."""
    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.observation import FEET_DIM, ACTION_DIM, ViewConfig
    from gail_footstep.learning.policy import FootstepPolicy, resolve_policy_path
    from gail_footstep.learning.stance_guard import StanceGuardConfig

    guard = StanceGuardConfig(enabled=False)
    try:
        return FootstepPolicy.from_file(resolve_policy_path("gail"), stance_guard=guard)
    except FileNotFoundError:
        pass

    view = ViewConfig()
    ac = ActorCritic(FEET_DIM, ACTION_DIM, view.map_shape)
    return FootstepPolicy({"view": view.to_dict(), "map_shape": list(view.map_shape), "feet_dim": FEET_DIM,
                           "action_dim": ACTION_DIM, "hidden": 128, "actor_critic": ac.state_dict()}, stance_guard=guard)


def bench_learning(n: int = 200, fast_sets: int = 30) -> dict[str, float]:
    """policy_inference_ms: median wall time of FootstepPolicy.act without the stance guard (view
    + network + the map refinement) on a 200 x 200 map; policy_network_ms: the network alone;
    stance_guard_ms, stance_guard_max_ms: median and largest wall time of the stance guard
    (learning.stance_guard.guard_footholds, once per set of steps) on the states of fast-env
    episodes of worlds/smoke.yaml driven by the policy; fast_env_steps_per_s: sets of steps per
    second of the fast env (its default refinement, stance guard included) under the scripted
    expert's actions (expert planning time excluded)."""
    torch.set_num_threads(1)
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from sim_bridge.robot.kinematics import nominal_foot_positions

    pol = _policy()
    rng = np.random.default_rng(0)
    E = rng.uniform(0.0, 0.3, (200, 200)).astype(np.float32)
    E[:20] = np.nan
    feet = nominal_foot_positions() + np.array([1.0, 0.0, 0.5])
    p_base = np.array([1.0, 0.0, 0.5])
    t_all, t_net = [], []
    view = None
    for _ in range(n):
        t0 = time.perf_counter()
        pol.act(E, (1.0, 0.0), p_base, 0.0, feet)
        t_all.append(time.perf_counter() - t0)
    from gail_footstep.learning.observation import feet_vector, policy_view

    view = policy_view(E, (1.0, 0.0), p_base, feet_vector(feet, p_base))
    for _ in range(n):
        t0 = time.perf_counter()
        pol.action(view)
        t_net.append(time.perf_counter() - t0)
    env = FastFootstepEnv(FastEnvConfig(suite_path="worlds/smoke.yaml"))
    env.reset(seed=0)
    steps, t_env = 0, 0.0
    while steps < fast_sets:
        a = env.expert_action()
        if a is None:
            env.reset(seed=steps)
            continue
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        t_env += time.perf_counter() - t0
        steps += 1
        if term or trunc:
            env.reset(seed=steps)
    t_guard = _time_guard(pol, env, fast_sets)
    return {"policy_inference_ms": 1e3 * float(np.median(t_all)), "policy_network_ms": 1e3 * float(np.median(t_net)),
            "stance_guard_ms": 1e3 * float(np.median(t_guard)), "stance_guard_max_ms": 1e3 * float(np.max(t_guard)),
            "fast_env_steps_per_s": steps / max(t_env, 1e-9)}


def _time_guard(pol, env, sets: int) -> list[float]:
    """Wall times [s] of guard_footholds on `sets` fast-env states, the policy (without its own
    guard) proposing and the guarded targets stepped."""
    from gail_footstep.learning.stance_guard import StanceGuardConfig, guard_footholds

    guard = StanceGuardConfig()
    times: list[float] = []
    env.reset(seed=0)
    while len(times) < sets:
        feet, E, c = env.feet.copy(), env.map.elevation, env.map_centre_xy()
        t = pol.act(E, c, env.p_base, env.yaw_rad, feet)
        t0 = time.perf_counter()
        g = guard_footholds(t, feet, E, c, pol.view.resolution_m, guard, pol.target_height.known_margin_m)
        times.append(time.perf_counter() - t0)
        _, _, term, trunc, _ = env.step_targets(g)
        if term or trunc:
            env.reset(seed=len(times))
    return times
