"""FootstepPolicy: a trained RUN/policy.pt turned into foothold targets (no ROS; used by the node,
the bench and evaluation).

act(): view = observation.policy_view(map, base, feet) -> deterministic mean action (8,) [m] (the
mean, not a sample, at evaluation) -> footholds.targets_from_action -> footholds.refine_on_map (off
the mapped edges, clamped to the workspace, z from the map). A non-finite network output keeps
every foot where it is (a NaN never leaves this class).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch

from gail_footstep.learning.footholds import EdgeAvoidConfig, TargetHeightConfig, refine_on_map, targets_from_action
from gail_footstep.learning.stance_guard import StanceGuardConfig
from gail_footstep.learning.models import ActorCritic
from gail_footstep.learning.observation import ViewConfig, feet_vector, policy_view
from gail_footstep.learning.runners.checkpoint import load_policy


class FootstepPolicy:
    def __init__(self, payload: dict, target_height: TargetHeightConfig = TargetHeightConfig(),
                 edge_avoid: EdgeAvoidConfig = EdgeAvoidConfig(), stance_guard: StanceGuardConfig = StanceGuardConfig()):
        self.view = ViewConfig(**payload["view"]) if payload.get("view") else ViewConfig()
        map_shape = tuple(payload["map_shape"]) if payload.get("map_shape") else None
        self.ac = ActorCritic(int(payload["feet_dim"]), int(payload["action_dim"]), map_shape, int(payload["hidden"]),
                              actor=payload.get("actor", "cnn"), view=self.view.to_dict())
        self.ac.load_state_dict(payload["actor_critic"])
        self.ac.eval()
        self.algo = payload.get("algo", "")
        self.target_height, self.edge_avoid, self.stance_guard = target_height, edge_avoid, stance_guard
        self.guard_stats: dict[str, int] = {}
        """How the stance guard treated each act() (stance_guard.guard_footholds' stats); reset by
        the caller per episode."""

    @classmethod
    def from_file(cls, path: str, target_height: TargetHeightConfig = TargetHeightConfig(),
                  edge_avoid: EdgeAvoidConfig = EdgeAvoidConfig(),
                  stance_guard: StanceGuardConfig = StanceGuardConfig()) -> "FootstepPolicy":
        """Load RUN/policy.pt (CheckpointError on a corrupt or foreign file)."""
        return cls(load_policy(path), target_height, edge_avoid, stance_guard)

    @torch.no_grad()
    def action(self, view: dict) -> np.ndarray:
        """Mean action (8,) [m] for one policy view."""
        obs = {k: torch.as_tensor(v, dtype=torch.float32).unsqueeze(0) for k, v in view.items()}
        return self.ac.act_mean(obs)[0].numpy().astype(float)

    def act(self, map_elevation: np.ndarray, map_centre_xy, p_odom_base: np.ndarray, yaw_rad: float,
            p_odom_feet: np.ndarray) -> np.ndarray:
        """Four clamped, finite foothold targets (4, 3) in `odom` (LF RF LH RH)."""
        feet = np.asarray(p_odom_feet, dtype=float)
        view = policy_view(map_elevation, map_centre_xy, p_odom_base, feet_vector(feet, p_odom_base), self.view)
        a = self.action(view)
        if not np.isfinite(a).all():
            return feet.copy()
        targets = refine_on_map(targets_from_action(a, feet, yaw_rad), feet, map_elevation, map_centre_xy,
                                self.view.resolution_m, self.edge_avoid, self.target_height,
                                guard=self.stance_guard, stats=self.guard_stats)
        return np.where(np.isfinite(targets), targets, feet)


@dataclass(frozen=True)
class PolicyNodeConfig:
    """footstep_policy_node's own parameters (the rest: ExpertPlannerNodeConfig's suite, world,
    frame_id, retry_s, given by evaluation to every planner node)."""

    policy: str = ""
    """A policy file (RUN/policy.pt) or a shipped name resolved in share/gail_footstep/policies [-]."""
    map_timeout_s: float = 1.5
    """A map older than this (sim time, against the gait status) is stale: the node waits [s]."""
    stance_guard: bool = True
    """Check the policy's targets with the expert's crawl replay on a staircase fitted to the map
    (learning.stance_guard; false: an ablation) [-]."""
    trace_dir: str = ""
    """Footstep mode: write one set_NNNNN.npz per published set here (the map, its centre and stamp,
    the base pose, the feet, the targets and the stance guard's outcome), for replaying the graph's
    decisions offline (`gail-footstep evaluate --via ros --trace-dir`); "" = off [path]."""

    def __post_init__(self) -> None:
        if not self.policy:
            raise ValueError("policy: must name a policy file or a shipped policy")
        if not (np.isfinite(self.map_timeout_s) and self.map_timeout_s > 0.0):
            raise ValueError(f"map_timeout_s: must be finite and > 0, got {self.map_timeout_s}")


SHIPPED_POLICIES = ("gail", "bc", "gail-joint", "bc-joint")
"""The policies installed with the package (policies/<name>.pt; policies/README.md says how each
was made): footstep GAIL and BC, joint-mode GAIL and BC."""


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
                            f"tried {tried}")
