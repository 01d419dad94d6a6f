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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from gail_footstep.gait.crawl import (
    CrawlConfig,
    com_base_from_q,
    pre_swing_base_pose,
    shift_duration_s,
    shrink_triangle,
    signed_edge_distance,
)
from gail_footstep.gait.swing import SwingConfig, SwingTrajectory
from sim_bridge.robot.kinematics import fk_all, ik_leg, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES, NUM_LEGS, RobotModel
from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix, rot_y

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""height_at(x, y) -> terrain top-surface z, vectorised (e.g. TerrainGeometry.height_at)."""


@dataclass(frozen=True)
class ControllerConfig:
    """Step controller parameters (the swing and crawl parts have their own configs)."""

    contact_threshold_n: float = 2.0
    """A foot is in contact when its normal force is at least this [N] ("non-zero")."""
    early_contact_phase: float = 0.75
    """A contact after this fraction of the swing duration is a touchdown [-]."""
    early_contact_radius_m: float = 0.03
    """A contact this close (horizontally) to the target is a touchdown at any phase [m]."""
    touchdown_search_depth_m: float = 0.08
    """After the spline ends the foot keeps going into the surface up to this depth [m]."""
    touchdown_search_speed_m_s: float = 0.1
    """Speed of that search [m/s]."""
    swing_timeout_margin_s: float = 0.5
    """Extra time after the search before a step is ended on time-out [s]."""
    stance_press_m: float = 0.005
    """A touched-down foot is held this much below its contact position (keeps it loaded) [m]."""
    stance_search_speed_m_s: float = 0.05
    """A stance foot (not the leg the current shift or swing is for) that reads no contact is
    pressed down at this speed, up to stance_search_depth_m below where it is held, until it
    reads contact again. On a steep climb the base can rise several cm during a pre-swing shift
    with the legs near full extension; feet held where they touched down then hang above their
    treads, the robot stands on too few loaded feet and rolls over when the next leg lifts.
    Reset to 0 when the foot is re-anchored at its measured position [m/s]."""
    stance_search_depth_m: float = 0.03
    """Most extra press of that search below the held stance position [m]."""
    settle_s: float = 0.15
    """Four-foot stance after each touchdown [s]."""
    support_wait_s: float = 1.0
    """Longest wait after a shift for the measured CoM to be inside the support triangle [s]."""
    max_step_length_m: float = 0.45
    """Longer steps are shortened to this [m]."""
    min_step_length_m: float = 0.02
    """Targets closer than this to the foot are not swung [m]. A foot the planner keeps is sent
    at its position when the set was planned; stance feet slide up to ~1.5 cm during a set, and
    a "step" of that slip would still run the full pre-swing shift, a needless shift that can
    end in a fall on a descent."""
    riser_tolerance_m: float = 0.01
    """A target's sphere bottom this far below the terrain surface is "inside a riser" [m]."""
    stance_search_relative: bool = True
    """The stance search presses a foot only relative to the other stance feet (the least-pressed
    one is at 0). Rocking on two diagonal feet unloads every foot in turn; pressing each the full
    stance_search_depth_m lifts the base that much above its command, which on a steep climb,
    with the legs near full extension, ends in a fall [-]."""
    reanchor_keeps_press: bool = True
    """Re-anchoring a stance foot that was being pressed moves the base command by the press, so
    the joint commands do not jump (see StepController._reanchor) [-]."""
    settle_contact_wait_s: float = 0.0
    """After settle_s the next leg waits up to this long for all four feet to read contact (0:
    it does not wait). It is meant for a hind foot that lands hard and bounces the robot onto one
    foot: the next leg's shift is then planned from (and re-anchored at) that one loaded foot
    while the others have slipped and the base is off its commanded yaw. Off by default: on steep
    flights the expert falls more often with the wait (and reanchor_yaw) than without [s]."""
    reanchor_yaw: bool = False
    """Re-anchoring fits the horizontal slip of the loaded feet (two or more) as a rotation about
    z plus a translation (2-D Kabsch) and moves the desired base and the unloaded feet's held
    points by it, so a robot that yawed on slipping feet is not twisted back against its feet
    (see StepController._reanchor). Off by default, not shown to help on steep flights; in a
    bounce onto one foot, the case it is aimed at, the re-anchor right after the bounce sees one
    loaded foot, too few for the fit [-]."""
    end_set_on_refusal: bool = True
    """A set in which a step is refused (the foot kept, or the step shortened) ends after that
    leg: the planner replans from the feet as they stand. The legs after it were planned for a
    stance that did not happen: after a refused hind step (its shift would put a front foot out
    of reach) the front foot on that side can go on far ahead of its hind foot, and no later set
    brings the hind foot up (a stall)."""
    survey_pitch_rad: float = 0.25
    """Start-up survey: before the first set the trunk pitches nose-down by this much and back
    (feet held), so the fixed push-broom laser (pitched 0.8 rad down, its line ~0.4 m ahead of
    the front feet when standing) sweeps the ground between and ahead of the front feet. Without
    it those cells are never scanned (the line only moves forward as the robot walks), and a
    downward edge just ahead of the start stance lies inside that band. 0.25 rad with
    survey_lower_m puts the line ~0.12 m ahead of the nominal front feet (survey_pose). 0 = no
    survey [rad]."""
    survey_lower_m: float = 0.05
    """The base is lowered this much during the survey (the hind legs would otherwise extend
    past reach at the pitch) [m]."""
    survey_duration_s: float = 3.0
    """Down and back up again, a raised cosine in time (zero velocity at both ends) [s]."""

    def __post_init__(self) -> None:
        for name in (
            "contact_threshold_n",
            "early_contact_radius_m",
            "touchdown_search_depth_m",
            "touchdown_search_speed_m_s",
            "swing_timeout_margin_s",
            "stance_press_m",
            "stance_search_speed_m_s",
            "stance_search_depth_m",
            "settle_s",
            "support_wait_s",
            "max_step_length_m",
            "min_step_length_m",
            "riser_tolerance_m",
            "survey_lower_m",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")
        if not self.contact_threshold_n > 0.0:
            raise ValueError(f"contact_threshold_n: must be > 0, got {self.contact_threshold_n}")
        if not self.touchdown_search_speed_m_s > 0.0:
            raise ValueError(f"touchdown_search_speed_m_s: must be > 0, got {self.touchdown_search_speed_m_s}")
        if not 0.0 <= self.early_contact_phase <= 1.0:
            raise ValueError(f"early_contact_phase: must be in [0, 1], got {self.early_contact_phase}")
        if not (np.isfinite(self.survey_pitch_rad) and 0.0 <= self.survey_pitch_rad <= 0.6):
            raise ValueError(f"survey_pitch_rad: must be in [0, 0.6], got {self.survey_pitch_rad}")
        if self.survey_pitch_rad > 0.0 and not (np.isfinite(self.survey_duration_s) and self.survey_duration_s > 0.0):
            raise ValueError(f"survey_duration_s: must be finite and > 0 with a survey, got {self.survey_duration_s}")


@dataclass
class _Phase:
    name: str  # "survey" | "idle" | "shift" | "swing" | "settle"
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


@dataclass
class ControllerStats:
    """Counters for logs and tests."""

    touchdowns: int = 0
    early_touchdowns: int = 0
    timeouts: int = 0
    ignored_contacts: int = 0
    support_waits_expired: int = 0
    settle_waits_expired: int = 0
    refused_targets: int = 0
    shortened_targets: int = 0
    ik_fallbacks: int = 0
    skipped_steps: int = 0
    cut_sets: int = 0
    survey_pitch_rad: float = 0.0
    """The start-up survey's pitch as run (0: none; less than configured when halved for reach)."""
    refusals: list = field(default_factory=list)


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _slerp_R(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation R0 exp(s log(R0^T R1)) (Rodrigues)."""
    dR = R0.T @ R1
    cos_a = np.clip(0.5 * (np.trace(dR) - 1.0), -1.0, 1.0)
    a = float(np.arccos(cos_a))
    if a < 1e-9:
        return R0.copy()
    w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2.0 * np.sin(a))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    b = s * a
    return R0 @ (np.eye(3) + np.sin(b) * K + (1.0 - np.cos(b)) * K @ K)


def shift_pose(
    p_from: np.ndarray, R_from: np.ndarray, p_to: np.ndarray, R_to: np.ndarray, u: float
) -> tuple[np.ndarray, np.ndarray]:
    """The desired base pose at fraction u (0..1) of a shift: smoothstep s(u) in x, y and
    orientation; the height leads on a climb (done at 60 % of the shift, s(u / 0.6)) and lags on a
    descent (starts at 40 %, s((u - 0.4) / 0.6)), so the base origin crosses a riser high, as the
    fall rule (0.25 m above the terrain right below it) needs."""
    s = _smoothstep(u)
    p = p_from + s * (p_to - p_from)
    dz = p_to[2] - p_from[2]
    s_z = _smoothstep(u / 0.6) if dz > 0.0 else _smoothstep((u - 0.4) / 0.6)
    p[2] = p_from[2] + s_z * dz
    return p, _slerp_R(R_from, R_to, s)


def survey_pose(
    p_base: np.ndarray,
    R_base: np.ndarray,
    p_world_feet: np.ndarray,
    config: ControllerConfig,
    model: RobotModel = ANYMAL_B,
    tries: int = 4,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The start-up survey's lowest pose: R_to = R_base R_y(theta) (nose down about the trunk's own
    y axis: R_y(+theta) takes x to (cos, 0, -sin)), p_to = p_base - (0, 0, d), with
    (theta, d) = (survey_pitch_rad, survey_lower_m) halved until every foot (4, 3) is in reach
    of the IK at that pose (at most `tries` times). Returns (p_to, R_to, theta); theta = 0 (and
    the pose unchanged) when the survey is off or no pose within `tries` halvings is reachable."""
    theta, d = float(config.survey_pitch_rad), float(config.survey_lower_m)
    p_base, R_base = np.asarray(p_base, dtype=float), np.asarray(R_base, dtype=float)
    for _ in range(tries if theta > 0.0 else 0):
        R_to = R_base @ rot_y(theta)
        p_to = p_base - np.array([0.0, 0.0, d])
        p_feet_base = (np.asarray(p_world_feet, dtype=float) - p_to) @ R_to  # rows R_to^T (p - p_to)
        if all(ik_leg(p_feet_base[leg], leg, model).ok for leg in range(NUM_LEGS)):
            return p_to, R_to, theta
        theta, d = 0.5 * theta, 0.5 * d
    return p_base.copy(), R_base.copy(), 0.0


def survey_fraction(u: float) -> float:
    """Fraction of the survey pose at time fraction u of the survey: (1 - cos 2 pi u) / 2, 0 at
    both ends and 1 at u = 1/2, zero velocity at the ends and at the bottom."""
    u = min(max(u, 0.0), 1.0)
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * u))


def _angle_between(R0: np.ndarray, R1: np.ndarray) -> float:
    return float(np.arccos(np.clip(0.5 * (np.trace(R0.T @ R1) - 1.0), -1.0, 1.0)))


class StepController:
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
        self.phase = _Phase("idle")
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
        return self.plan is not None or self.phase.name == "survey"

    @property
    def swing_leg(self) -> int:
        return self.phase.leg if self.phase.name == "swing" else -1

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
        if not reason and self.phase.name == "survey":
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

    # ------------------------------------------------------------------ geometry helpers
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
            self._refuse(leg, f"target {np.round(target, 3).tolist()} is inside the terrain (a riser): keeping the foot")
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
            self.phase = _Phase("idle", t0=t)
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
            self.phase = _Phase("survey", t0=t, duration=self.config.survey_duration_s, p_from=p_meas.copy(),
                                R_from=R_meas.copy(), p_to=p_to, R_to=R_to)
            self._events.append({"event": "survey", "pitch_rad": theta, "t": t})

    def _stance_search(self, t: float, contact: np.ndarray) -> None:
        """Press each unloaded stance foot down: d_leg += stance_search_speed * dt while it reads
        no contact (capped at stance_search_depth_m); held while it reads contact. The leg the
        current shift or swing is for is exempt (it unloads by design). stance_search_relative:
        then d_leg -= min over those legs of d, so the least-pressed one is at 0."""
        dt = 0.0 if self._t_last is None else max(t - self._t_last, 0.0)
        self._t_last = t
        active = self.phase.leg if self.phase.name in ("shift", "swing") else -1
        cfg = self.config
        others = [leg for leg in range(NUM_LEGS) if leg != active]
        for leg in others:
            if not contact[leg]:
                self.stance_search_m[leg] = min(self.stance_search_m[leg] + cfg.stance_search_speed_m_s * dt, cfg.stance_search_depth_m)
        if cfg.stance_search_relative:
            # Only the press of one foot relative to the others moves load between them; a press
            # common to every stance foot only lifts the base (see the config's docstring).
            self.stance_search_m[others] -= float(np.min(self.stance_search_m[others]))

    def _swing_point(self, t: float) -> np.ndarray:
        ph = self.phase
        tau = t - ph.t0
        if tau <= ph.traj.duration_s:
            return ph.traj.position(tau)
        depth = min(self.config.touchdown_search_speed_m_s * (tau - ph.traj.duration_s), self.config.touchdown_search_depth_m)
        return ph.target - np.array([0.0, 0.0, depth])

    def _advance(self, t, p_meas, R_meas, p_world_feet, contact) -> None:
        ph, cfg = self.phase, self.config
        if ph.name == "survey":
            u = (t - ph.t0) / ph.duration
            if u >= 1.0:
                self.p_des, self.R_des = ph.p_from.copy(), ph.R_from.copy()
                self.phase = _Phase("idle", t0=t)
                self._events.append({"event": "survey_done", "t": t})
            else:
                s = survey_fraction(u)
                self.p_des = ph.p_from + s * (ph.p_to - ph.p_from)
                self.R_des = _slerp_R(ph.R_from, ph.R_to, s)
        elif ph.name == "shift":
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
        elif ph.name == "swing":
            leg, tau = ph.leg, t - ph.t0
            if not contact[leg]:
                ph.liftoff_seen = True
            timeout = ph.traj.duration_s + cfg.touchdown_search_depth_m / cfg.touchdown_search_speed_m_s + cfg.swing_timeout_margin_s
            if ph.liftoff_seen and contact[leg]:
                near = np.linalg.norm(p_world_feet[leg, :2] - ph.target[:2]) <= cfg.early_contact_radius_m
                late = tau >= cfg.early_contact_phase * ph.traj.duration_s
                if near or late:
                    self._touchdown(t, leg, p_world_feet[leg], early=tau < ph.traj.duration_s, timeout=False)
                else:
                    self.stats.ignored_contacts += 1
            elif tau >= timeout:
                self._touchdown(t, leg, p_world_feet[leg], early=False, timeout=True)
        elif ph.name == "settle":
            waited = t - ph.t0 - ph.duration
            if waited >= 0.0:
                # A robot that bounced at touchdown stands on one or two feet for a moment: the
                # next shift starts only once every foot reads contact again (or after the wait).
                if bool(np.all(contact)) or waited >= cfg.settle_contact_wait_s:
                    if not np.all(contact):
                        self.stats.settle_waits_expired += 1
                    self._next_leg(t)
        elif ph.name == "idle" and self.plan is not None:
            self._next_leg(t)

    def _start_swing(self, t: float, leg: int, target: np.ndarray, p_world_feet: np.ndarray) -> None:
        start = p_world_feet[leg].copy()
        traj = SwingTrajectory.plan(
            start, target, self.swing, z_obstacle_m=self._obstacle_z(start, target), z_trunk=self.R_des[:, 2]
        )
        self.phase = _Phase("swing", leg=leg, t0=t, duration=traj.duration_s, traj=traj, target=target)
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
        self.phase = _Phase("settle", leg=leg, t0=t, duration=self.config.settle_s)

    def _reanchor(self, p_world_feet: np.ndarray, contact: np.ndarray) -> None:
        """Stance feet := measured positions of the loaded feet; the desired base moves by their
        mean slip so the stance commands do not jump (a whole-body slide is absorbed exactly).

        Leg i was commanded to c_i = h_i - d_i z (held point h_i, stance-search press d_i) and is
        held at h'_i = m_i - press z afterwards (m_i measured); its base-frame command is
        unchanged when p_des moves by h'_i - c_i = m_i - h_i - (press - d_i) z, averaged over the
        legs. Without the d_i term (reanchor_keeps_press off) a 3 cm press drops out at once: the
        base falls 3 cm in one tick and hops, all four feet off the ground, and on a climb the
        robot tips backward over the hind feet."""
        legs = [i for i in range(NUM_LEGS) if contact[i]]
        if not legs:
            return
        held_cmd = self.p_world_stance[legs] - np.outer(self.stance_search_m[legs], [0.0, 0.0, 1.0])
        new_held = p_world_feet[legs] - np.array([0.0, 0.0, self.config.stance_press_m])
        slip = new_held - held_cmd
        if not self.config.reanchor_keeps_press:
            slip[:, 2] -= self.stance_search_m[legs]  # reanchor_keeps_press off: the press is dropped at once
        if self.config.reanchor_yaw and len(legs) >= 2:
            # 2-D Kabsch: the yaw theta and translation that best map the commanded feet c_i onto
            # their new held points h'_i (xy): theta = atan2(sum(a x b), sum(a . b)) with a, b the
            # centred c_i and h'_i. The base and every held point move rigidly with it.
            c_xy, h_xy = held_cmd[:, :2], new_held[:, :2]
            a, b = c_xy - c_xy.mean(axis=0), h_xy - h_xy.mean(axis=0)
            theta = float(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b)))
            cz, sz = np.cos(theta), np.sin(theta)
            Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
            pivot = np.append(c_xy.mean(axis=0), 0.0)
            shift = np.append(h_xy.mean(axis=0) - c_xy.mean(axis=0), float(slip[:, 2].mean()))

            def move(p: np.ndarray) -> np.ndarray:
                return (p - pivot) @ Rz.T + pivot + shift

            self.p_des = move(self.p_des)
            self.R_des = Rz @ self.R_des
            others = [i for i in range(NUM_LEGS) if i not in legs]
            if others:
                self.p_world_stance[others] = move(self.p_world_stance[others])
        else:
            self.p_des = self.p_des + slip.mean(axis=0)
        self.p_world_stance[legs] = p_world_feet[legs] - np.array([0.0, 0.0, self.config.stance_press_m])
        self.stance_search_m[legs] = 0.0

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
                float(np.linalg.norm(p_to - self.p_des)), _angle_between(self.R_des, R_to), self.crawl
            )
            self.phase = _Phase(
                "shift", leg=leg, t0=t, duration=duration, p_from=self.p_des.copy(), R_from=self.R_des.copy(),
                p_to=p_to, R_to=R_to, target=target,
            )
            return
        if not self._swung_in_set:
            # No leg moved (every target within min_step_length_m, or refused): still stand
            # settle_s before the set completes, so a planner that keeps asking for the same feet
            # is asked every settle_s, not every tick.
            self._swung_in_set = True
            self.phase = _Phase("settle", t0=t, duration=self.config.settle_s)
            return
        # Set complete.
        self._events.append({"event": "set_complete", "set": self.plan_index, "t": t})
        self.last_completed_index = self.plan_index
        self.completed_sets += 1
        self.plan = None
        self.phase = _Phase("idle", t0=t)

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
