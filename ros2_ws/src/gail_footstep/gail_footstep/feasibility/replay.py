"""The crawl replay: can the controller take a leg to a candidate foothold?

At the base pose the controller shifts to before the leg lifts (gait.crawl.pre_swing_base_pose:
over the support triangle of the other three feet) every foot must be reachable with its shank
clear of the terrain (the swinging leg's by min_shank_clearance_m, the others' above 0), and
again at the pose fitted to the feet after the step (where the next legs' shifts go), so that a
foot that is clear only while it lands (a hind shank over the nosing ahead once the base moves on)
is not taken. "Reachable" keeps reach_margin_down_m below and reach_margin_out_m beyond the point
(the controller presses a foot down in its stance search and re-fits the base to measured feet).
The terrain is any object with height_at(x, y): the world's exact geometry for the expert, a
staircase fitted to the robot's map for the verifier.
"""

from __future__ import annotations

import numpy as np

from gail_footstep.feasibility.rules import FeasibilityConfig
from gail_footstep.gait.clearance import shank_clearance_m
from gail_footstep.gait.crawl import CrawlConfig, base_pose_for_footholds, pre_swing_base_pose
from sim_bridge.robot.kinematics import ik_leg, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel


class CrawlReplay:
    """step(stance, leg, candidate) -> (passed, score) on one terrain (module doc)."""

    def __init__(self, terrain, config: FeasibilityConfig = FeasibilityConfig(), model: RobotModel = ANYMAL_B,
                 crawl: CrawlConfig = CrawlConfig()):
        self.terrain, self.config, self.model, self.crawl = terrain, config, model, crawl
        self.p_base_nominal = nominal_foot_positions(model)
        self.count = 0
        """Replays run (a statistic; the expert caps its search by it)."""

    def step(self, stance: np.ndarray, leg: int, cand: np.ndarray) -> tuple[bool, float]:
        """(passed, score) of moving `leg` from stance (4, 3) to cand (3,); score: the smallest
        shank clearance at the pre-swing pose [m] (inf when passed, -inf-like when unreachable)."""
        self.count += 1
        h = self.terrain.height_at
        p_base, R_base, _ = pre_swing_base_pose(stance, leg, cand, self.p_base_nominal, self.crawl, h)
        after = stance.copy()
        after[leg] = cand
        p_fit, R_fit = base_pose_for_footholds(after, self.p_base_nominal, self.crawl, h)
        if all(self.clear(after[i], i, p_base, R_base, strict=i == leg) for i in range(4)) and all(
            self.clear(after[i], i, p_fit, R_fit, strict=False) for i in range(4)
        ):
            return True, np.inf
        return False, min(shank_clearance_m(after[i], i, p_base, R_base, h, self.model) for i in range(4))

    def clear(self, p_foot: np.ndarray, leg: int, p_base: np.ndarray, R_base: np.ndarray, strict: bool = True) -> bool:
        """Reachable with the shank clear: by min_shank_clearance_m (strict) or just above 0."""
        cfg = self.config
        c = shank_clearance_m(p_foot, leg, p_base, R_base, self.terrain.height_at, self.model)
        if c < (cfg.min_shank_clearance_m if strict else 0.0):
            return False
        out = cfg.reach_margin_out_m * np.sign(p_foot[0] - p_base[0])
        for dp in ((0.0, 0.0, -cfg.reach_margin_down_m), (out, 0.0, 0.0)):
            if not ik_leg(R_base.T @ (p_foot + np.array(dp) - p_base), leg, self.model).ok:
                return False
        return True
