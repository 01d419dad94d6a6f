"""The step controller's target checks: is a foothold reachable, inside the terrain, or one
whose base shift would put a stance foot out of reach; the IK with its fallback; the swing's
obstacle height (gait/controller.py, "Target feasibility" in its module doc).

TargetChecks is a mixin of StepController: it reads the controller's stance (p_world_stance),
desired base (p_des, R_des), model, configs and height function, and reports refusals through
the controller's _refuse.
"""

from __future__ import annotations

import numpy as np

from gail_footstep.gait.base_motion import shift_pose
from gail_footstep.gait.crawl import pre_swing_base_pose
from sim_bridge.robot.kinematics import ik_leg
from sim_bridge.robot.model import LEG_NAMES, NUM_LEGS


class TargetChecks:
    """The target checks of StepController (module doc)."""

    def _ik_clamped(self, p_base: np.ndarray, leg: int) -> np.ndarray:
        """IK of a foot point; unreachable points pulled toward the nominal foot until reachable."""
        res = ik_leg(p_base, leg, self.model)
        if res.ok:
            return res.q
        self.stats.ik_fallbacks += 1
        nom = self.p_base_nominal[leg]
        lo, hi = 0.0, 1.0  # fraction of the way from nominal to p_base that is reachable
        best = ik_leg(nom, leg, self.model).q
        if not np.all(np.isfinite(np.asarray(p_base))):
            return best
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            r = ik_leg(nom + mid * (np.asarray(p_base) - nom), leg, self.model)
            if r.ok:
                lo, best = mid, r.q
            else:
                hi = mid
        return best

    def _reachable(self, p_world: np.ndarray, leg: int, p_base: np.ndarray, R_base: np.ndarray) -> bool:
        return ik_leg(R_base.T @ (p_world - p_base), leg, self.model).ok

    def _inside_terrain(self, p_world: np.ndarray) -> bool:
        if self.height_fn is None:
            return False
        z = float(np.asarray(self.height_fn(np.array([p_world[0]]), np.array([p_world[1]]))).reshape(-1)[0])
        return p_world[2] - self.model.foot_radius_m < z - self.config.riser_tolerance_m

    def _obstacle_z(self, p0: np.ndarray, p1: np.ndarray) -> float:
        """Highest foot-centre height needed between p0 and p1 (terrain + foot radius)."""
        if self.height_fn is None:
            return -np.inf
        s = np.linspace(0.0, 1.0, 25)
        xs, ys = p0[0] + s * (p1[0] - p0[0]), p0[1] + s * (p1[1] - p0[1])
        # Widen by the foot radius along the path so the sphere's front clears a nosing.
        d = p1[:2] - p0[:2]
        n = np.linalg.norm(d)
        u = d / n if n > 1e-9 else np.zeros(2)
        r = self.model.foot_radius_m
        zs = [np.asarray(self.height_fn(xs + k * r * u[0], ys + k * r * u[1])) for k in (-1.0, 0.0, 1.0)]
        return float(np.max(zs)) + r

    def _base_pose_for_leg(self, leg: int, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        return pre_swing_base_pose(self.p_world_stance, leg, target, self.p_base_nominal, self.crawl, self.height_fn)

    def _feasible_target(self, leg: int, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(target, p_base, R_base) after the refusal / shortening rules."""
        start = self.p_world_stance[leg]
        if not np.all(np.isfinite(target)):
            self._refuse(leg, "NaN target: keeping the foot")
            target = start.copy()
        elif self._inside_terrain(target):
            self._refuse(
                leg, f"target {np.round(target, 3).tolist()} is inside the terrain (a riser): keeping the foot"
            )
            target = start.copy()
        step = target - start
        length = float(np.linalg.norm(step))
        if length > self.config.max_step_length_m:
            self.stats.shortened_targets += 1
            self._refuse(leg, f"step of {length:.3f} m longer than {self.config.max_step_length_m} m: shortened")
            target = start + step * (self.config.max_step_length_m / length)
        p, R, _ = self._base_pose_for_leg(leg, target)
        if self._reachable(target, leg, p, R):
            return target, p, R
        # Shorten: the largest fraction of start->target reachable from its own base pose.
        for frac in np.linspace(0.9, 0.0, 10):
            cand = start + frac * (target - start)
            if self.height_fn is not None:  # on the surface, not in the air between two treads
                cand[2] = float(np.asarray(self.height_fn(np.array([cand[0]]), np.array([cand[1]]))).reshape(-1)[0])
                cand[2] += self.model.foot_radius_m
            if not self._inside_terrain(cand):
                p, R, _ = self._base_pose_for_leg(leg, cand)
                if self._reachable(cand, leg, p, R):
                    self.stats.shortened_targets += 1
                    self._refuse(leg, f"target out of reach: shortened to {frac:.0%} of the step")
                    return cand, p, R
        self._refuse(leg, "target out of reach and no shorter step reachable: keeping the foot")
        return start.copy(), p, R

    def _shift_unreachable(self, leg: int, p_to: np.ndarray, R_to: np.ndarray, samples: int = 4) -> str:
        """'' when every stance foot but `leg`'s (the leg about to swing, which the shift unloads)
        that the IK reaches from the current desired pose stays reachable at u = 1/samples,
        2/samples, ..., 1 of the shift to (p_to, R_to); else the legs that do not (e.g. 'RF,RH').
        A stance foot commanded past reach is clamped toward its nominal point: it pushes the base
        or slides (on a descent the pose for one front leg's step can leave the other front foot
        far from its hip, and the robot falls)."""
        feet = self.p_world_stance
        legs = [
            i for i in range(NUM_LEGS)
            if i != leg and ik_leg(self.R_des.T @ (feet[i] - self.p_des), i, self.model).ok
        ]
        bad: set[int] = set()
        for k in range(1, samples + 1):
            p, R = shift_pose(self.p_des, self.R_des, p_to, R_to, k / samples)
            bad.update(i for i in legs if not ik_leg(R.T @ (feet[i] - p), i, self.model).ok)
        return ",".join(LEG_NAMES[i] for i in sorted(bad))
