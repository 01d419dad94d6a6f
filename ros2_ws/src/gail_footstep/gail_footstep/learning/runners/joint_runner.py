"""JointRunner (issue 7): the training Runner with the joint mode's policy metadata and open-loop error.

policy.pt gains "action": "joint" and "joint_mode" (the JointModeConfig the policy is executed
with). The open-loop figures on held-out episodes: dq_error_rms_rad = RMS over pairs and joints of
(mean Delta q - expert Delta q), and dq_zero_rms_rad, the same for "hold still" (Delta q = 0).
"""

from __future__ import annotations

import torch

from gail_footstep.learning.runners.runner import Runner


class JointRunner(Runner):
    """Runner with the joint mode's policy metadata and open-loop error."""

    def __init__(self, *args, joint_mode=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.joint_mode = joint_mode

    def policy_dict(self) -> dict:
        return {**super().policy_dict(), "action": "joint", "joint_mode": self.joint_mode.to_dict()}

    @torch.no_grad()
    def _open_loop(self) -> dict:
        if len(self.heldout) == 0:
            return {}
        err = self.ac.act_mean(self.heldout.obs) - self.heldout.actions  # (N, 12) [rad]
        zero = self.heldout.actions  # the "hold still" baseline's error
        return {
            "dq_error_rms_rad": float(err.pow(2).mean().sqrt()),
            "dq_zero_rms_rad": float(zero.pow(2).mean().sqrt()),
        }
