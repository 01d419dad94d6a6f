"""The footstep env contract: a Gymnasium Env with a dict observation and an 8-D action.

One set of steps (four legs) per `step`. Every footstep env (fast, physics) implements it; the
toy env of the tests uses the same shapes with a smaller vector and no map.

- observation_space: Dict{"map": Box, shape (2, n_x, n_y) (observation.ViewConfig; absent in the
  toy env), "feet": Box, shape (feet_dim,)}; float32; observation.policy_view makes it.
- action_space: Box, shape (action_dim,) [m], x and z displacement per leg LF RF LH RH (odom).
- reset(seed=None, options=None) -> (obs, info); options may hold {"world": name}.
- step(action) -> (obs, reward, terminated, truncated, info):
    reward: the env's task reward (base progress along x [m]); GAIL replaces it by D's reward;
    terminated: a fall-equivalent or an infeasible set of steps (no future reward);
    truncated: the world's end (info["success"] True) or the step limit (bootstrapped);
    info: {"reason": str ('' while running), "success": bool, "world": str}.
- expert_action() -> (action_dim,) or None: the scripted expert's action in the current state
  (privileged; for fixtures and open-loop error), None when the expert is done.
"""

from __future__ import annotations

import abc

import gymnasium as gym
import numpy as np

INFO_KEYS = ("reason", "success", "world")


class FootstepEnv(gym.Env, abc.ABC):
    """Abstract base of the footstep envs; see the module doc for shapes and semantics."""

    metadata = {"render_modes": []}

    @abc.abstractmethod
    def expert_action(self) -> np.ndarray | None:
        """The scripted expert's action (action_dim,) in the current state, None when done."""
