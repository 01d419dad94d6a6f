"""A toy env with a known answer, for the correctness tests of GAIL and the runner.

State s ~ U[-1, 1]^2 drawn fresh every step (independent of the action), fixed horizon `horizon`
(truncated), obs {"feet": s}. The expert's action is a* = A s + b (expert_action). The env's own
reward is -||a - a*|| (GAIL never sees it; it measures recovery). No map, so the same encoder runs
without its CNN branch. Because every episode has the same length whatever the actions, GAIL can
only learn a* from the demonstrations, never from the episode structure.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from gail_footstep.learning.envs.base import FootstepEnv

EXPERT_A = np.array([[0.6, -0.3], [0.2, 0.5]])
EXPERT_B = np.array([0.2, -0.1])


class LinearExpertEnv(FootstepEnv):
    def __init__(self, horizon: int = 16):
        self.horizon = horizon
        self.observation_space = gym.spaces.Dict({"feet": gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)})
        self.action_space = gym.spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32)

    def _draw(self) -> dict:
        self.s = self.np_random.uniform(-1.0, 1.0, 2).astype(np.float32)
        return {"feet": self.s.copy()}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._draw(), {"reason": "", "success": False, "world": "toy"}

    def expert_action(self) -> np.ndarray:
        return (EXPERT_A @ self.s + EXPERT_B).astype(np.float32)

    def step(self, action):
        err = float(np.linalg.norm(np.asarray(action, dtype=float) - self.expert_action()))
        self.t += 1
        trunc = self.t >= self.horizon
        return self._draw(), -err, False, bool(trunc), {"reason": "", "success": bool(trunc), "world": "toy"}
