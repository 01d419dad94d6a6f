"""RolloutStorage: one env's transitions for one PPO update (pure data), plus GAE.

Shapes (T = num_steps): obs[k] (T, *space[k].shape); actions_u (T, A) normalised action units;
log_probs, values, env_rewards, rewards, terminated, truncated, bootstrap_values (T,);
dist_params (T, P) the behaviour policy's distribution (models.distributions params(), for the KL).
"""

from __future__ import annotations

from typing import Iterator, NamedTuple

import torch


class RolloutBatch(NamedTuple):
    """A PPO minibatch."""

    obs: dict
    actions_u: torch.Tensor
    old_log_probs: torch.Tensor
    old_values: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    old_dist_params: torch.Tensor


def compute_gae(rewards, values, terminated, truncated, bootstrap_values, last_value, gamma: float, lam: float):
    """(advantages (T,), returns (T,)) by generalised advantage estimation (Schulman et al. 2016).

    done_t = terminated_t or truncated_t ends the episode after step t. A truncated step (time limit,
    world's end) bootstraps the value of its final state, as rsl_rl does for time-outs:
        r'_t = r_t + gamma * truncated_t * V(s^final_{t+1})
    TD error:   delta_t = r'_t + gamma * (1 - done_t) * V(s_{t+1}) - V(s_t),  V(s_T) = last_value
    advantage:  A_t = delta_t + gamma * lam * (1 - done_t) * A_{t+1}
    return:     R_t = A_t + V(s_t)
    """
    T = rewards.shape[0]
    done = torch.maximum(terminated, truncated)
    adv = torch.zeros_like(rewards)
    next_adv = torch.zeros(())
    for t in reversed(range(T)):
        next_value = last_value if t == T - 1 else values[t + 1]
        r = rewards[t] + gamma * truncated[t] * bootstrap_values[t]
        delta = r + gamma * (1.0 - done[t]) * next_value - values[t]
        next_adv = delta + gamma * lam * (1.0 - done[t]) * next_adv
        adv[t] = next_adv
    return adv, adv + values


class RolloutStorage:
    def __init__(self, num_steps: int, obs_shapes: dict[str, tuple], action_dim: int, param_dim: int | None = None):
        """param_dim: the width of the policy's params() (default 2 action_dim, a Gaussian's mu and sigma)."""
        self.num_steps = num_steps
        self.obs = {k: torch.zeros(num_steps, *s) for k, s in obs_shapes.items()}
        z = lambda *s: torch.zeros(num_steps, *s)  # noqa: E731
        self.actions_u, self.dist_params = z(action_dim), z(param_dim or 2 * action_dim)
        self.log_probs, self.values, self.env_rewards, self.rewards = z(), z(), z(), z()
        self.terminated, self.truncated, self.bootstrap_values = z(), z(), z()
        self.advantages, self.returns = z(), z()
        self.step = 0

    def clear(self) -> None:
        self.step = 0

    @property
    def full(self) -> bool:
        return self.step >= self.num_steps

    def add(
        self, obs: dict, action_u, log_prob, value, dist_params, env_reward, terminated, truncated, bootstrap_value
    ) -> None:
        """Store transition `step` (tensors without a batch dimension, floats for the scalars)."""
        t = self.step
        for k in self.obs:
            self.obs[k][t] = torch.as_tensor(obs[k])
        self.actions_u[t], self.log_probs[t], self.values[t] = action_u, log_prob, value
        self.dist_params[t] = dist_params
        self.env_rewards[t], self.terminated[t], self.truncated[t] = env_reward, float(terminated), float(truncated)
        self.bootstrap_values[t] = bootstrap_value
        self.step += 1

    def compute_returns(self, last_value: torch.Tensor, gamma: float, lam: float) -> None:
        self.advantages, self.returns = compute_gae(
            self.rewards, self.values, self.terminated, self.truncated, self.bootstrap_values, last_value, gamma, lam
        )

    def minibatches(self, num_minibatches: int, generator: torch.Generator) -> Iterator[RolloutBatch]:
        """Random disjoint minibatches covering the rollout once, advantages normalised per rollout."""
        adv = (self.advantages - self.advantages.mean()) / (self.advantages.std() + 1e-8)
        idx = torch.randperm(self.num_steps, generator=generator)
        size = self.num_steps // num_minibatches
        for i in range(num_minibatches):
            b = idx[i * size:(i + 1) * size]
            yield RolloutBatch(
                {k: v[b] for k, v in self.obs.items()}, self.actions_u[b], self.log_probs[b], self.values[b],
                adv[b], self.returns[b], self.dist_params[b],
            )
