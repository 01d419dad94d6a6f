"""The step controller core: a set of four footholds -> 12 joint position targets per control tick.

0. SURVEY  once, before the first set (survey_pitch_rad > 0): the base pitches nose-down about
           its own y axis and lowers (survey_pose), then comes back, a raised cosine over
           survey_duration_s with the feet held, so the push-broom laser sweeps the ground
           between and ahead of the front feet that it never sees while walking (the line only
           moves forward). The controller is busy and takes no plan until it ends.

One set of steps (`set_plan`) moves the four legs one at a time in the crawl order
(gait/crawl.py). For each leg the controller runs three phases:

1. SHIFT   the base moves (smoothstep in position and orientation; its height leads the smoothstep
           on a climb and lags it on a descent, so a riser is crossed high) to the pose fitted to the
           footholds with the swing leg already at its target, moved horizontally so that the CoM
           projection lies in the triangle of the three stance feet shrunk by the support margin.
           The leg lifts only when the *measured* CoM is inside the shrunk triangle (or after
           support_wait_s, counted in `stats`). A step whose shift would leave a stance foot that
           is reachable now out of reach (checked at 1/4, 1/2, 3/4 and the end of the shift) is
           refused and the foot kept: a stance leg commanded past reach is clamped and pushes the
           base or slides.
2. SWING   the foot follows the free-gait swing spline (gait/swing.py) from its measured position
           to the target; after the spline ends it keeps moving into the surface at
           touchdown_search_speed up to touchdown_search_depth below the target.
           Touchdown rule (the report's): the foot's contact force must first read zero during the
           swing (lift-off seen), then non-zero again (>= contact_threshold_n). A contact after
           lift-off counts as touchdown when the swing is past early_contact_phase of its duration
           or the foot is within early_contact_radius_m of the target horizontally (early contact:
           the spline is abandoned where the foot is); earlier contacts (a scuff on a riser) are
           counted and ignored. Time-out: duration + search time + swing_timeout_margin_s; the step
           then ends where the foot is ("timeout" in the touchdown event).
3. SETTLE  settle_s with all four feet in stance before the next leg (optionally longer, up to
           settle_contact_wait_s, until all four read contact).

Stance legs hold their feet at their world positions (recorded at touchdown) under the *desired*
base pose: q = IK(T_des^-1 p_world_foot). A stance foot that reads no contact (other than the leg the
current shift or swing is for) is pressed down at stance_search_speed_m_s, up to
stance_search_depth_m, until it does: the held height is a few mm off and a leg near full
extension lifts its foot otherwise. The swing leg is placed under the *measured* base pose so
the foothold is accurate even when the base sways. Every command is clipped to the joint limits;
a foot position the IK cannot reach is pulled toward the leg's nominal position until it can.

Targets within min_step_length_m of the foot are not swung (a foot the planner keeps); a set in
which no leg swings still ends only after settle_s.

Target feasibility (checked when a leg's turn comes, against the base pose planned for that step):
NaN -> keep the foot; inside the terrain (when a height function is given) -> keep the foot; out of
reach or longer than max_step_length_m -> shortened along start->target to the longest reachable
fraction (keep the foot when none is). Each refusal is reported with its reason.

Inputs per tick (`update`): sim time [s], measured joint positions (12,), base pose in `odom`
(p (3,), q xyzw (4,)), contact normal forces (4,) [N]. Output: joint position targets (12,) and a
list of events (dicts) for /gait_status.

This module is the phase machine (Phase, StepController); the target checks are gait/targets.py,
the stance search and re-anchoring gait/stance.py, the base's shift and survey poses
gait/base_motion.py, the parameters gait/controller_config.py.

It is just over 400 lines: the phase machine's transitions are read as one.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Callable

import numpy as np

from gail_footstep.gait.base_motion import angle_between, shift_pose, slerp_R, survey_fraction, survey_pose
from gail_footstep.gait.controller_config import ControllerConfig, ControllerStats
from gail_footstep.gait.crawl import (
    CrawlConfig,
    com_base_from_q,
    shift_duration_s,
    shrink_triangle,
    signed_edge_distance,
)
from gail_footstep.gait.stance import StanceHold
from gail_footstep.gait.swing import SwingConfig, SwingTrajectory
from gail_footstep.gait.targets import TargetChecks
from sim_bridge.robot.kinematics import fk_all, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES, NUM_LEGS, RobotModel
from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix

__all__ = [
    "ControllerConfig",
    "ControllerStats",
    "HeightFn",
    "Phase",
    "PhaseName",
    "StepController",
    "shift_pose",
    "survey_fraction",
    "survey_pose",
]

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""height_at(x, y) -> terrain top-surface z, vectorised (e.g. TerrainGeometry.height_at)."""


class PhaseName(StrEnum):
    """The controller's phases (module doc); the value is what /gait_status reports."""

    SURVEY = "survey"
    IDLE = "idle"
    SHIFT = "shift"
    SWING = "swing"
    SETTLE = "settle"


@dataclass
class Phase:
    """The running phase and what it needs: the leg it is for, its start time and duration [s],
    the base's start and end pose (shift, survey), the swing's trajectory and target, and
    whether the swing foot has been seen off the ground."""

    name: PhaseName
    leg: int = -1
    t0: float = 0.0
    duration: float = 0.0
    p_from: np.ndarray | None = None
    R_from: np.ndarray | None = None
    p_to: np.ndarray | None = None
    R_to: np.ndarray | None = None
    traj: SwingTrajectory | None = None
    target: np.ndarray | None = None
    liftoff_seen: bool = False


class StepController(TargetChecks, StanceHold):
    """See the module docstring. One instance per robot; not thread-safe."""

    def __init__(
        self,
        config: ControllerConfig = ControllerConfig(),
        swing: SwingConfig = SwingConfig(),
        crawl: CrawlConfig = CrawlConfig(),
        model: RobotModel = ANYMAL_B,
        height_fn: HeightFn | None = None,
    ):
        self.config, self.swing, self.crawl, self.model = config, swing, crawl, model
        self.height_fn = height_fn
        self.p_base_nominal = nominal_foot_positions(model)
        self.q_lo, self.q_hi = model.joint_limits()
        self.stats = ControllerStats()
        self.phase = Phase(PhaseName.IDLE)
        self.p_world_stance: np.ndarray | None = None  # (4, 3) foot centres held in stance
        self.p_des: np.ndarray | None = None  # desired base position (3,)
        self.R_des: np.ndarray | None = None
        self.q_cmd: np.ndarray | None = None
        self.plan: np.ndarray | None = None  # (4, 3) current set's targets
        self.plan_index = -1
        self.queue: list[int] = []
        self.completed_sets = 0
        self.last_completed_index = -1
        self.touchdown_log: list[dict] = []
        self._swung_in_set = False
        self.stance_search_m = np.zeros(NUM_LEGS)  # extra press of each stance foot that lost contact [m]
        self._t_last: float | None = None
        self._refused_in_step = False

    # ------------------------------------------------------------------ plans

    @property
    def busy(self) -> bool:
        """A set is running, or the start-up survey (no plan is taken before it ends)."""
        return self.plan is not None or self.phase.name == PhaseName.SURVEY

    @property
    def swing_leg(self) -> int:
        return self.phase.leg if self.phase.name == PhaseName.SWING else -1

    def validate_plan(self, targets: np.ndarray) -> str:
        """'' when a plan is well formed, else the reason (wrong shape, NaN)."""
        t = np.asarray(targets, dtype=float)
        if t.shape != (NUM_LEGS, 3):
            return f"expected 4 footholds (4, 3), got shape {t.shape}"
        if not np.all(np.isfinite(t)):
            return "non-finite coordinates in footholds " + ",".join(
                LEG_NAMES[i] for i in range(NUM_LEGS) if not np.all(np.isfinite(t[i]))
            )
        return ""

    def set_plan(self, p_world_targets: np.ndarray, index: int | None = None) -> tuple[bool, str]:
        """Start a set of steps to these four foot-centre targets (4, 3) in `odom` (LF RF LH RH).
        Refused (False, reason) when malformed or while a set is running; the stance is held."""
        reason = self.validate_plan(p_world_targets)
        if not reason and self.phase.name == PhaseName.SURVEY:
            reason = "the start-up survey is still running"
        if not reason and self.busy:
            reason = f"set {self.plan_index} still running"
        if not reason and self.p_world_stance is None:
            reason = "no state received yet"
        if reason:
            self.stats.refused_targets += 1
            self.stats.refusals.append(("plan", reason))
            return False, reason
        self.plan = np.asarray(p_world_targets, dtype=float).copy()
        self.plan_index = self.completed_sets if index is None else int(index)
        self.queue = list(self.crawl.order)
        self._swung_in_set = False
        return True, ""

    def _refuse(self, leg: int, reason: str) -> None:
        self._refused_in_step = True
        self.stats.refused_targets += 1
        self.stats.refusals.append((LEG_NAMES[leg], reason))
        self._events.append({"event": "refused", "leg": LEG_NAMES[leg], "reason": reason, "set": self.plan_index})

    # ------------------------------------------------------------------ the tick

    def update(
        self,
        t: float,
        q_meas: np.ndarray,
        p_world_base: np.ndarray,
        q_world_base: np.ndarray,
        contact_forces_n: np.ndarray,
    ) -> tuple[np.ndarray, list[dict]]:
        """One control tick; returns (joint targets (12,), events)."""
        self._events: list[dict] = []
        R_meas = quat_to_matrix(np.asarray(q_world_base, dtype=float))
        p_meas = np.asarray(p_world_base, dtype=float)
        p_world_feet = p_meas + fk_all(np.asarray(q_meas, dtype=float), self.model) @ R_meas.T
        contact = np.asarray(contact_forces_n, dtype=float) >= self.config.contact_threshold_n
        if self.p_world_stance is None:
            self.p_world_stance = p_world_feet.copy()
            self.p_des, self.R_des = p_meas.copy(), R_meas.copy()
            self.phase = Phase(PhaseName.IDLE, t0=t)
            self._start_survey(t, p_meas, R_meas, p_world_feet)
        self._p_world_feet, self._contact = p_world_feet, contact
        self._q_meas = np.asarray(q_meas, dtype=float)
        self._advance(t, p_meas, R_meas, p_world_feet, contact)
        self._stance_search(t, contact)

        q = np.empty(12)
        for leg in range(NUM_LEGS):
            if leg == self.swing_leg:
                p_foot = self._swing_point(t)
                p_base_foot = R_meas.T @ (p_foot - p_meas)
            else:
                p_hold = self.p_world_stance[leg] - np.array([0.0, 0.0, self.stance_search_m[leg]])
                p_base_foot = self.R_des.T @ (p_hold - self.p_des)
            q[3 * leg : 3 * leg + 3] = self._ik_clamped(p_base_foot, leg)
        self.q_cmd = np.clip(q, self.q_lo, self.q_hi)
        return self.q_cmd.copy(), self._events

    def _start_survey(self, t: float, p_meas: np.ndarray, R_meas: np.ndarray, p_world_feet: np.ndarray) -> None:
        if self.config.survey_pitch_rad <= 0.0:
            return
        p_to, R_to, theta = survey_pose(p_meas, R_meas, p_world_feet, self.config, self.model)
        self.stats.survey_pitch_rad = theta
        if theta < self.config.survey_pitch_rad:
            self.stats.refusals.append(("survey", f"pitch {self.config.survey_pitch_rad:.3f} rad out of reach: "
                                                  + (f"{theta:.3f} rad" if theta > 0.0 else "no survey")))
        if theta > 0.0:
            self.phase = Phase(PhaseName.SURVEY, t0=t, duration=self.config.survey_duration_s, p_from=p_meas.copy(),
                                R_from=R_meas.copy(), p_to=p_to, R_to=R_to)
            self._events.append({"event": "survey", "pitch_rad": theta, "t": t})

    def _swing_point(self, t: float) -> np.ndarray:
        ph = self.phase
        tau = t - ph.t0
        if tau <= ph.traj.duration_s:
            return ph.traj.position(tau)
        depth = min(
            self.config.touchdown_search_speed_m_s * (tau - ph.traj.duration_s), self.config.touchdown_search_depth_m
        )
        return ph.target - np.array([0.0, 0.0, depth])

    def _advance(self, t, p_meas, R_meas, p_world_feet, contact) -> None:
        ph, cfg = self.phase, self.config
        if ph.name == PhaseName.SURVEY:
            u = (t - ph.t0) / ph.duration
            if u >= 1.0:
                self.p_des, self.R_des = ph.p_from.copy(), ph.R_from.copy()
                self.phase = Phase(PhaseName.IDLE, t0=t)
                self._events.append({"event": "survey_done", "t": t})
            else:
                s = survey_fraction(u)
                self.p_des = ph.p_from + s * (ph.p_to - ph.p_from)
                self.R_des = slerp_R(ph.R_from, ph.R_to, s)
        elif ph.name == PhaseName.SHIFT:
            u = (t - ph.t0) / ph.duration
            self.p_des, self.R_des = shift_pose(ph.p_from, ph.R_from, ph.p_to, ph.R_to, u)
            if t - ph.t0 >= ph.duration:
                stance = [i for i in range(NUM_LEGS) if i != ph.leg]
                tri = self.p_world_stance[stance, :2]
                # Whole-body CoM from the measured joint angles (gait/crawl.com_base_from_q).
                c_meas = (p_meas + R_meas @ com_base_from_q(self._q_meas, self.model))[:2]
                inside = signed_edge_distance(c_meas, tri) >= self.crawl.support_margin_m
                if shrink_triangle(tri, self.crawl.support_margin_m) is None:
                    inside = False
                waited = t - ph.t0 - ph.duration
                if inside or waited >= cfg.support_wait_s:
                    if not inside:
                        self.stats.support_waits_expired += 1
                    self._start_swing(t, ph.leg, ph.target, p_world_feet)
        elif ph.name == PhaseName.SWING:
            leg, tau = ph.leg, t - ph.t0
            if not contact[leg]:
                ph.liftoff_seen = True
            timeout = (
                ph.traj.duration_s
                + cfg.touchdown_search_depth_m / cfg.touchdown_search_speed_m_s
                + cfg.swing_timeout_margin_s
            )
            if ph.liftoff_seen and contact[leg]:
                near = np.linalg.norm(p_world_feet[leg, :2] - ph.target[:2]) <= cfg.early_contact_radius_m
                late = tau >= cfg.early_contact_phase * ph.traj.duration_s
                if near or late:
                    self._touchdown(t, leg, p_world_feet[leg], early=tau < ph.traj.duration_s, timeout=False)
                else:
                    self.stats.ignored_contacts += 1
            elif tau >= timeout:
                self._touchdown(t, leg, p_world_feet[leg], early=False, timeout=True)
        elif ph.name == PhaseName.SETTLE:
            waited = t - ph.t0 - ph.duration
            if waited >= 0.0:
                # A robot that bounced at touchdown stands on one or two feet for a moment: the
                # next shift starts only once every foot reads contact again (or after the wait).
                if bool(np.all(contact)) or waited >= cfg.settle_contact_wait_s:
                    if not np.all(contact):
                        self.stats.settle_waits_expired += 1
                    self._next_leg(t)
        elif ph.name == PhaseName.IDLE and self.plan is not None:
            self._next_leg(t)

    def _start_swing(self, t: float, leg: int, target: np.ndarray, p_world_feet: np.ndarray) -> None:
        start = p_world_feet[leg].copy()
        traj = SwingTrajectory.plan(
            start, target, self.swing, z_obstacle_m=self._obstacle_z(start, target), z_trunk=self.R_des[:, 2]
        )
        self.phase = Phase(PhaseName.SWING, leg=leg, t0=t, duration=traj.duration_s, traj=traj, target=target)
        self._swung_in_set = True
        self._events.append({"event": "swing", "leg": LEG_NAMES[leg], "set": self.plan_index, "t": t})

    def _touchdown(self, t: float, leg: int, p_foot: np.ndarray, early: bool, timeout: bool) -> None:
        self.stats.touchdowns += 1
        self.stats.early_touchdowns += int(early)
        self.stats.timeouts += int(timeout)
        self.p_world_stance[leg] = p_foot - np.array([0.0, 0.0, self.config.stance_press_m])
        self.stance_search_m[leg] = 0.0
        record = {
            "event": "touchdown",
            "leg": LEG_NAMES[leg],
            "set": self.plan_index,
            "t": t,
            "p_world_foot": [float(v) for v in p_foot],
            "target": [float(v) for v in self.phase.target],
            "early": bool(early),
            "timeout": bool(timeout),
        }
        self.touchdown_log.append(record)
        self._events.append(record)
        self.phase = Phase(PhaseName.SETTLE, leg=leg, t0=t, duration=self.config.settle_s)

    def _next_leg(self, t: float) -> None:
        self._reanchor(self._p_world_feet, self._contact)
        while self.queue:
            leg = self.queue.pop(0)
            if np.linalg.norm(self.plan[leg] - self.p_world_stance[leg]) < self.config.min_step_length_m:
                continue  # the planner keeps this foot: no feasibility check, no refusal
            self._refused_in_step = False
            target, p_to, R_to = self._feasible_target(leg, self.plan[leg])
            if np.linalg.norm(target - self.p_world_stance[leg]) < self.config.min_step_length_m:
                self._cut_set_if_refused()
                continue
            unreachable = self._shift_unreachable(leg, p_to, R_to)
            if unreachable:
                self.stats.skipped_steps += 1
                self._refuse(leg, f"the base shift for this step puts {unreachable} out of reach: keeping the foot")
                self._cut_set_if_refused()
                continue
            self._cut_set_if_refused()
            duration = shift_duration_s(
                float(np.linalg.norm(p_to - self.p_des)), angle_between(self.R_des, R_to), self.crawl
            )
            self.phase = Phase(
                PhaseName.SHIFT, leg=leg, t0=t, duration=duration, p_from=self.p_des.copy(), R_from=self.R_des.copy(),
                p_to=p_to, R_to=R_to, target=target,
            )
            return
        if not self._swung_in_set:
            # No leg moved (every target within min_step_length_m, or refused): still stand
            # settle_s before the set completes, so a planner that keeps asking for the same feet
            # is asked every settle_s, not every tick.
            self._swung_in_set = True
            self.phase = Phase(PhaseName.SETTLE, t0=t, duration=self.config.settle_s)
            return
        # Set complete.
        self._events.append({"event": "set_complete", "set": self.plan_index, "t": t})
        self.last_completed_index = self.plan_index
        self.completed_sets += 1
        self.plan = None
        self.phase = Phase(PhaseName.IDLE, t0=t)

    def _cut_set_if_refused(self) -> None:
        """end_set_on_refusal: drop the legs still queued in this set after a refusal."""
        if self._refused_in_step and self.config.end_set_on_refusal and self.queue:
            self.stats.cut_sets += 1
            self._events.append({"event": "set_cut", "set": self.plan_index,
                                 "legs_dropped": [LEG_NAMES[i] for i in self.queue]})
            self.queue = []

    def status(self) -> dict:
        """A JSON-able summary for /gait_status."""
        return {
            "phase": self.phase.name,
            "swing_leg": LEG_NAMES[self.swing_leg] if self.swing_leg >= 0 else "",
            "set": self.plan_index,
            "busy": self.busy,
            "completed_sets": self.completed_sets,
            "last_completed_set": self.last_completed_index,
            "touchdowns": self.stats.touchdowns,
        }

    def base_rpy(self) -> np.ndarray:
        return matrix_to_rpy(self.R_des) if self.R_des is not None else np.zeros(3)
