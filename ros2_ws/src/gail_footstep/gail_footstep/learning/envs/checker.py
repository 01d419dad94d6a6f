"""check_env: gymnasium's checker plus the footstep contract (envs/base.py) that it cannot know."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env as gym_check_env

from gail_footstep.learning.envs.base import INFO_KEYS


def check_env(env: gym.Env, n_steps: int = 20, seed: int = 0) -> None:
    """Raise AssertionError naming the first broken rule. Runs gymnasium's check_env (spaces,
    reset/step signatures, seeding determinism), then: dict obs with a 'feet' Box, finite obs within
    the space, info keys, and two resets with the same seed give the same trajectory under the same
    actions."""
    gym_check_env(env.unwrapped, skip_render_check=True)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict) and "feet" in space.spaces, "observation_space: Dict with 'feet'"
    assert isinstance(env.action_space, gym.spaces.Box) and len(env.action_space.shape) == 1, "action_space: 1-D Box"

    def rollout() -> list:
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        trace = [obs]
        for _ in range(n_steps):
            a = env.action_space.sample() * 0.1
            obs, r, term, trunc, info = env.step(a)
            for k in INFO_KEYS:
                assert k in info, f"info: missing key {k!r}"
            assert isinstance(term, bool) and isinstance(trunc, bool), "terminated/truncated: bool"
            assert np.isfinite(r), "reward: finite"
            for k, v in obs.items():
                assert np.all(np.isfinite(v)), f"obs[{k!r}]: not finite"
            assert space.contains(obs), "obs: outside observation_space"
            trace.append(obs)
            if term or trunc:
                break
        return trace

    a, b = rollout(), rollout()
    assert len(a) == len(b), "same seed: different episode lengths"
    for oa, ob in zip(a, b):
        for k in oa:
            assert np.array_equal(oa[k], ob[k]), f"same seed: obs[{k!r}] differs"
