"""Bench group of the learning package: policy_inference_ms, verifier_ms and fast_env_steps_per_s
(one core)."""

from __future__ import annotations

import time

import numpy as np
import torch


def _policy(safety: str = "none"):
    """The shipped GAIL policy with the given safety layer; a fresh CNN policy when none is shipped."""
    from gail_footstep.learning.models import ActorCritic
    from gail_footstep.learning.observation import FEET_DIM, ACTION_DIM, ViewConfig
    from gail_footstep.learning.policy import FootstepPolicy, resolve_policy_path

    try:
        return FootstepPolicy.from_file(resolve_policy_path("gail"), safety=safety)
    except FileNotFoundError:
        pass
    view = ViewConfig()
    ac = ActorCritic(FEET_DIM, ACTION_DIM, view.map_shape)
    return FootstepPolicy({"view": view.to_dict(), "map_shape": list(view.map_shape), "feet_dim": FEET_DIM,
                           "action_dim": ACTION_DIM, "hidden": 128, "actor_critic": ac.state_dict()}, safety=safety)


def bench_learning(n: int = 200, fast_sets: int = 30) -> dict[str, float]:
    """policy_inference_ms: median wall time of FootstepPolicy.act with no safety layer (view +
    network + decoding) on a 200 x 200 map; policy_network_ms: the network alone; verifier_ms,
    verifier_max_ms: median and largest wall time of act() with the verifier (the policy's
    proposals sampled and checked; learning.safety) on the states of fast-env episodes of
    worlds/smoke.yaml driven by that policy; fast_env_steps_per_s: sets of steps per second of the
    fast env under the scripted expert's actions (expert planning time excluded)."""
    torch.set_num_threads(1)
    from gail_footstep.learning.envs.fast import FastEnvConfig, FastFootstepEnv
    from gail_footstep.learning.observation import feet_vector, policy_view
    from sim_bridge.robot.kinematics import nominal_foot_positions

    pol = _policy("none")
    rng = np.random.default_rng(0)
    E = rng.uniform(0.0, 0.3, (200, 200)).astype(np.float32)
    E[:20] = np.nan
    feet = nominal_foot_positions() + np.array([1.0, 0.0, 0.5])
    p_base = np.array([1.0, 0.0, 0.5])
    t_all, t_net = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        pol.act(E, (1.0, 0.0), p_base, 0.0, feet)
        t_all.append(time.perf_counter() - t0)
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
    t_ver = _time_verifier(_policy("verifier"), env, fast_sets)
    return {"policy_inference_ms": 1e3 * float(np.median(t_all)), "policy_network_ms": 1e3 * float(np.median(t_net)),
            "verifier_ms": 1e3 * float(np.median(t_ver)), "verifier_max_ms": 1e3 * float(np.max(t_ver)),
            "fast_env_steps_per_s": steps / max(t_env, 1e-9)}


def _time_verifier(pol, env, sets: int) -> list[float]:
    """Wall times [s] of act() with the verifier on `sets` fast-env states, its sets stepped."""
    times: list[float] = []
    env.reset(seed=0)
    while len(times) < sets:
        t0 = time.perf_counter()
        t = pol.act(env.map.elevation, env.map_centre_xy(), env.p_base, env.yaw_rad, env.feet.copy())
        times.append(time.perf_counter() - t0)
        _, _, term, trunc, _ = env.step_targets(t)
        if term or trunc:
            env.reset(seed=len(times))
    return times
