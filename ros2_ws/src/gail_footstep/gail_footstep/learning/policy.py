"""FootstepPolicy: a trained RUN/policy.pt turned into foothold targets (no ROS; used by the node,
the bench, evaluation and DAgger).

act(): view = observation.policy_view(map, base, feet) -> the policy's distribution pi(. | view)
-> proposals: its most likely action (the mode), then, when the safety layer wants them, actions
sampled from pi, ranked by log pi (duplicates dropped) -> each decoded by footholds.decode_action
(x from the action, y from the steering rule, z from the map) -> learning.safety.SafetyLayer
(mode "none": the most likely set as it is; "verifier": the first proposal that passes, or the
feet held). A non-finite network output keeps every foot where it is (a NaN never leaves this
class). The sampling generator is reseeded by reset(), so an episode's sets do not depend on what
ran before it.
"""

from __future__ import annotations

import math

import os
from dataclasses import dataclass

import numpy as np
import torch

from gail_footstep.learning.footholds import TargetHeightConfig, decode_action
from gail_footstep.learning.models import ActorCritic
from gail_footstep.learning.observation import ViewConfig, feet_vector, policy_view
from gail_footstep.learning.runners.checkpoint import load_policy
from gail_footstep.learning.safety import SafetyLayer, VerifierConfig


class FootstepPolicy:
    def __init__(self, payload: dict, safety: str = "verifier", verifier: VerifierConfig = VerifierConfig(),
                 target_height: TargetHeightConfig = TargetHeightConfig(), seed: int = 0):
        self.view = ViewConfig(**payload["view"]) if payload.get("view") else ViewConfig()
        map_shape = tuple(payload["map_shape"]) if payload.get("map_shape") else None
        self.ac = ActorCritic(int(payload["feet_dim"]), int(payload["action_dim"]), map_shape, int(payload["hidden"]),
                              actor=payload.get("actor", "cnn"), view=self.view.to_dict(), bins=payload.get("bins"))
        self.ac.load_state_dict(payload["actor_critic"])
        self.ac.eval()
        self.algo = payload.get("algo", "")
        self.target_height = target_height
        self.safety = SafetyLayer(safety, verifier)
        self.seed = int(seed)
        self.reset()

    @classmethod
    def from_file(cls, path: str, safety: str = "verifier", verifier: VerifierConfig = VerifierConfig(),
                  target_height: TargetHeightConfig = TargetHeightConfig(), seed: int = 0) -> "FootstepPolicy":
        """Load RUN/policy.pt (CheckpointError on a corrupt or foreign file)."""
        return cls(load_policy(path), safety, verifier, target_height, seed)

    def reset(self) -> None:
        """A new episode: the safety layer's counts cleared, the sampling generator reseeded."""
        self.safety.reset()
        self.gen = torch.Generator().manual_seed(self.seed)

    @property
    def stats(self) -> dict:
        """The safety layer's counts since reset() (learning.safety.SafetyStats.to_dict)."""
        return self.safety.stats.to_dict()

    @torch.no_grad()
    def action(self, view: dict) -> np.ndarray:
        """The most likely action (8,) [m] for one policy view."""
        obs = {k: torch.as_tensor(v, dtype=torch.float32).unsqueeze(0) for k, v in view.items()}
        return self.ac.act_mean(obs)[0].numpy().astype(float)

    @torch.no_grad()
    def proposals(self, view: dict, samples: int) -> list[np.ndarray]:
        """Actions (8,) [m]: the most likely one, then `samples` draws from pi(. | view) ranked by
        log pi, duplicates (the same action to 1 mm) dropped."""
        obs = {k: torch.as_tensor(v, dtype=torch.float32).unsqueeze(0) for k, v in view.items()}
        u = [self.ac.distribution(obs).mode()]
        if samples > 0:
            big = {k: v.expand(samples, *v.shape[1:]) for k, v in obs.items()}
            dist = self.ac.distribution(big)
            drawn = dist.sample(self.gen)
            logp = dist.log_prob(drawn)
            u.extend(drawn[i:i + 1] for i in torch.argsort(logp, descending=True).tolist())
        out, seen = [], set()
        for ui in u:
            a = self.ac.act_norm.inverse(ui)[0].numpy().astype(float)
            key = tuple(np.round(a, 3))
            if key not in seen:
                seen.add(key)
                out.append(a)
        return out

    def act(self, map_elevation: np.ndarray, map_centre_xy, p_odom_base: np.ndarray, yaw_rad: float,
            p_odom_feet: np.ndarray) -> np.ndarray:
        """Four finite foothold targets (4, 3) in `odom` (LF RF LH RH), through the safety layer."""
        feet = np.asarray(p_odom_feet, dtype=float)
        view = policy_view(map_elevation, map_centre_xy, p_odom_base, feet_vector(feet, p_odom_base), self.view)
        actions = self.proposals(view, self.safety.samples)
        res = self.view.resolution_m
        targets = [
            decode_action(a, feet, yaw_rad, map_elevation, map_centre_xy, res, self.target_height) for a in actions
        ]
        sent, _ = self.safety.choose(targets, feet, map_elevation, map_centre_xy, res)
        return np.where(np.isfinite(sent), sent, feet)


@dataclass(frozen=True)
class PolicyNodeConfig:
    """footstep_policy_node's own parameters (the rest: closed_loop.PlannerNodeConfig's frame_id
    and retry_s). The node reads no world: its terrain is /elevation_map, its goal goal_x_m."""

    policy: str = ""
    """A policy file (RUN/policy.pt) or a shipped name resolved in share/gail_footstep/policies [-]."""
    map_timeout_s: float = 1.5
    """A map older than this (sim time, against the gait status) is stale: the node waits [s]."""
    safety: str = "verifier"
    """The safety layer (learning.safety): "verifier" (a veto-only check of the policy's own
    proposals on the robot's map; the feet held when none passes) or "none" (the policy alone) [-]."""
    goal_x_m: float = math.inf
    """The base x in odom past which the policy is done and says so on /planner_status (the
    evaluation passes the course's goal, closed_loop.course_goal_x); inf = never [m]."""
    trace_dir: str = ""
    """Footstep mode: write one set_NNNNN.npz per published set here (the map, its centre and stamp,
    the base pose, the feet, the targets and the safety layer's outcome), for replaying the graph's
    decisions offline (`gail-footstep evaluate --via ros --trace-dir`); "" = off [path]."""

    def __post_init__(self) -> None:
        if not self.policy:
            raise ValueError("policy: must name a policy file or a shipped policy")
        if math.isnan(self.goal_x_m):
            raise ValueError("goal_x_m: must be a number or inf, got nan")
        if not (np.isfinite(self.map_timeout_s) and self.map_timeout_s > 0.0):
            raise ValueError(f"map_timeout_s: must be finite and > 0, got {self.map_timeout_s}")
        from gail_footstep.learning.safety import SAFETY_MODES

        if self.safety not in SAFETY_MODES:
            raise ValueError(f"safety: must be one of {SAFETY_MODES}, got {self.safety!r}")


SHIPPED_POLICIES = ("gail", "bc", "null", "gail-joint", "bc-joint")
"""The policies installed with the package (policies/<name>.pt; policies/README.md says how each
was made): footstep GAIL and BC, the null control (a constant mean step that sees nothing), and
joint-mode GAIL and BC."""


def shipped_policy_dirs() -> list[str]:
    """Where shipped policies are looked up: the installed share/gail_footstep/policies (colcon),
    then the source package's policies/ (a checkout that was never built)."""
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(os.path.join(get_package_share_directory("gail_footstep"), "policies"))
    except Exception:  # not installed through colcon (or no ament index): the source tree only
        pass
    src = os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "policies")
    dirs.append(os.path.normpath(src))
    return dirs


def resolve_policy_path(policy: str, share_dir: str | None = None) -> str:
    """The file for `policy`: an existing path as is, else <dir>/<policy>[.pt] or
    <dir>/<policy>/policy.pt in share_dir/policies (when given) and shipped_policy_dirs();
    FileNotFoundError naming the shipped policies and what was tried."""
    tried = [policy]
    if os.path.isfile(policy):
        return policy
    dirs = ([os.path.join(share_dir, "policies")] if share_dir else []) + shipped_policy_dirs()
    for d in dirs:
        for name in (policy + ".pt", policy, os.path.join(policy, "policy.pt")):
            p = os.path.join(d, name)
            tried.append(p)
            if os.path.isfile(p):
                return p
    raise FileNotFoundError(f"policy {policy!r}: not a file and not a shipped policy "
                            f"({', '.join(SHIPPED_POLICIES)}, or 'expert' where a planner is asked for); "
                            f"tried {list(dict.fromkeys(tried))}")
