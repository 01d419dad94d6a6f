"""JointPolicy: a joint-mode RUN/policy.pt (issue 7) turned into Delta q / joint targets (no ROS).

The policy file says its mode: payload["action"] == "joint" (footstep files have no key or
"footstep"); payload["joint_mode"] holds the JointModeConfig it was trained and is executed with
(history, smoothing, anchor, clip), so the checkpoint alone decides how it runs. action(obs) is
the deterministic mean Delta q (12,) [rad]; a non-finite output becomes zeros (hold).
"""

from __future__ import annotations

import numpy as np
import torch

from gail_footstep.learning.joint_space import JointModeConfig
from gail_footstep.learning.models import ActorCritic
from gail_footstep.learning.observation import ViewConfig
from gail_footstep.learning.runners.checkpoint import load_policy


def policy_mode(payload: dict) -> str:
    """'joint' or 'footstep' for a loaded policy payload."""
    return "joint" if payload.get("action") == "joint" else "footstep"


class JointPolicy:
    def __init__(self, payload: dict, joint: JointModeConfig | None = None):
        if policy_mode(payload) != "joint":
            raise ValueError("JointPolicy: not a joint-mode policy file (payload['action'] != 'joint')")
        self.view = ViewConfig(**payload["view"]) if payload.get("view") else ViewConfig()
        self.joint = joint or JointModeConfig(**payload.get("joint_mode", {}))
        map_shape = tuple(payload["map_shape"]) if payload.get("map_shape") else None
        self.ac = ActorCritic(int(payload["feet_dim"]), int(payload["action_dim"]), map_shape, int(payload["hidden"]))
        self.ac.load_state_dict(payload["actor_critic"])
        self.ac.eval()
        self.algo = payload.get("algo", "")

    @classmethod
    def from_file(cls, path: str, joint: JointModeConfig | None = None) -> "JointPolicy":
        return cls(load_policy(path), joint)

    @torch.no_grad()
    def action(self, obs: dict) -> np.ndarray:
        """Mean Delta q (12,) [rad] for one observation {"map", "feet" (48,)}."""
        o = {k: torch.as_tensor(np.asarray(v), dtype=torch.float32).unsqueeze(0) for k, v in obs.items()}
        a = self.ac.act_mean(o)[0].numpy().astype(float)
        return a if np.isfinite(a).all() else np.zeros_like(a)


class JointCommander:
    """A JointPolicy on a joint-state clock (footstep_policy_node in joint mode): update(t, q_meas,
    map, centre, p_base) -> the joint position command (12,) for the state at t.

    Decisions every period_s (10 Hz) at the state ticks: push q_meas on the stack, Delta q =
    policy(policy_view of the map, stack), target = JointExecutor.target (FK -> workspace clamp ->
    IK -> limits). Between decisions the command moves linearly from the command at the decision
    to the new target, reaching it after period_s: q_cmd(t) = q_from + s (q_to - q_from),
    s = clip((t - t_decision + control_dt_s) / period_s, 0, 1) (the joint env's interpolation for
    ticks every control_dt_s). No map yet (map_elevation None): the first command is held."""

    def __init__(self, policy: JointPolicy, control_dt_s: float = 0.01):
        from gail_footstep.learning.joint_space import JointExecutor, JointStack

        self.policy, self.control_dt_s = policy, float(control_dt_s)
        self.executor = JointExecutor(policy.joint)
        self.stack = JointStack(policy.joint.history, policy.joint.frame_dim)
        self.t_next = self.t_dec = None
        self.q_from = self.q_to = None
        self.decisions = 0

    def _current(self, t: float) -> np.ndarray:
        s = float(np.clip((t - self.t_dec + self.control_dt_s) / self.policy.joint.period_s, 0.0, 1.0))
        return self.q_from + s * (self.q_to - self.q_from)

    def update(self, t: float, q_meas: np.ndarray, map_elevation, map_centre_xy, p_odom_base: np.ndarray,
               contact_forces_n=None, q_odom_base=None) -> np.ndarray:
        """contact_forces_n (4,) [N] and q_odom_base xyzw (4,) are needed by the better stack only."""
        from gail_footstep.learning.joint_space import frame_vector
        from gail_footstep.learning.observation import policy_view
        from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix

        q_meas = np.asarray(q_meas, dtype=float).reshape(12)
        period = self.policy.joint.period_s
        rp = None if q_odom_base is None else matrix_to_rpy(quat_to_matrix(np.asarray(q_odom_base, dtype=float)))[:2]
        frame = frame_vector(q_meas, contact_forces_n, rp, self.policy.joint.stack)
        if self.t_next is None:
            self.executor.reset(q_meas)
            self.stack.reset(frame)
            self.q_from, self.q_to, self.t_dec, self.t_next = q_meas.copy(), q_meas.copy(), t, t + period
        if t >= self.t_next - 1e-9 and map_elevation is not None:
            self.stack.push(frame)
            view = policy_view(map_elevation, map_centre_xy, p_odom_base, np.zeros(8), self.policy.view)
            dq = self.policy.action({"map": view["map"], "feet": self.stack.vector()})
            self.q_from = self._current(t)
            self.q_to, self.t_dec = self.executor.target(q_meas, dq), t
            self.t_next += period * max(1.0, np.floor((t - self.t_next) / period + 1e-9) + 1.0)
            self.decisions += 1
        q = self._current(t)
        return q if np.isfinite(q).all() else self.executor.q_cmd.copy()
