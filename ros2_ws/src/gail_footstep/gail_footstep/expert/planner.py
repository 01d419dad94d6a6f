"""The scripted expert: the next set of four footholds from the world's exact geometry.

Privileged, as the report's preselected footholds were: it reads TerrainGeometry (sim_bridge.worlds)
directly. The foothold rule, per set of steps:

1. The next base reference: x advanced by stride_m (shortened on steep stairs, see below); y and yaw
   steered back toward the course centre line y = 0 and yaw = 0, at most max_lateral_step_m and
   max_yaw_step_rad per set (proportional gains lateral_gain, yaw_gain).
2. Each foot's desired point is that reference plus the nominal stance offset (rotated by the new
   yaw); on stairs the stance is shortened in x by stance_shorten_per_slope_m * slope so front and
   hind legs stay within reach of the pitched base.
3. Its x is moved to the nearest point that is at least edge_margin_m from every step edge and from
   the course's ends, on a tread (the union of the safe intervals [x_start + m, x_end - m]), and no
   farther than max_foot_step_m ahead of (or back_step_m behind) the foot's current x; its y is
   kept within the width minus side_margin_m; its z is the tread height plus the foot radius
   (targets are foot-sphere centres).
   Each candidate must pass a replay of the crawl (reach and shank clearance at the base pose the
   controller moves to before the leg lifts and at the pose fitted to the feet after the step);
   when the safe point nearest the desired x fails it, the foot steps over the edge instead of
   creeping toward it. A descent within descent_lookahead_m shortens the stance early. On a
   climb a hind foothold below its side's front foot stays min_same_side_gap_climb_m behind it,
   and a front foothold is at most max_front_over_hind_m above the lower hind foot.
   The set is chosen by a small depth-first search (each leg's first set_branching passing
   candidates, a step shorter_step_m shorter than the first, or keeping the foot; least summed
   cost), not leg by leg: a first step may leave no passing foothold for the later legs. A foothold
   that fails the replay is sent only when no set moves any foot, and only if no shank is deeper
   than fallback_min_clearance_m in the terrain.
4. Stuck (a set that moves the feet's centroid less than min_progress_m): replanned with the hind
   pair leading, a stride ahead of where it stands (a hind foot stays min_same_side_gap_m behind
   its side's front foot).
5. Still stuck for stuck_escalate_calls plans in a row (a dead end of the crawl: the front pair at
   the top edge of a lower tread it may reach only one foot at a time, the hind pair held
   min_same_side_gap_m behind it, every plan moving a foot by 1-3 cm): the next plans use the
   relaxed rules of the config's stuck_* fields (smaller reach margins and shank clearance, more
   span slack; before a drop no pair split cost) until a set progresses again.
6. Done (None) once the base is goal_into_final_flat_m into the final flat.

Known limits (physics, evaluate --via inproc --max-sim-time 400 --episodes 3 --seed 0 --jobs 2,
measured 2026-12-20 with the controller's start-up survey, shorter_step_m and the front foot's
same-side gap): test.yaml 36 of 36 episodes traversed, train.yaml 108 of 108, no fall, every
touchdown >= 6.0 cm from an edge. Without the front foot's gap train.yaml was 107 of 108 (a fall on
updown17_r179t314s5 e1: a front foot stepped back to 0.16 m ahead of its hind foot at the top of the
descent, and the stance shrank). Without shorter_step_m too: 34 of 36 (stalls on test up03 e0/e2,
one hind foot on the floor) and 106 of 108; on 2026-12-17, before the survey, 36 of 36 and 105 of
108 (3 stalls: updown11_r198t269s7 e1/e2, up09_r192t289s5 e1). Every failure is on a rise >= 0.17 m.
The outcome of these steep worlds is sensitive to the last bits of the base-pose arithmetic (a
rewrite identical to ~1e-13 passed and failed other worlds, with the same totals), so one episode
per world is a draw. The stalls analysed are dead ends of the leg-by-leg crawl that no single set of
steps undoes: on updown11 a hind foot left on the floor while the other three climbed (its step's
base shift puts the other hind shank into the riser ahead, and that foot may not climb a tread past
its partner); on up09 the front pair held by max_front_over_hind_m while the hind pair crept up to
0.22 m behind it. A planner that searched over several sets, not one, would see them coming. The
replay does not check the controller's own shift-reach test along the shift from the current desired
pose, so the controller still refuses steps the replay passed (it then ends the set and the planner
replans from the feet as they stand).

Units: metres, radians; world frame = `odom`; leg order LF RF LH RH.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gail_footstep.gait.clearance import shank_clearance_m
from gail_footstep.gait.crawl import CrawlConfig, base_pose_for_footholds, pre_swing_base_pose
from sim_bridge.robot.kinematics import ik_leg, nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel


STUCK_RELAXED = ("pair_split_cost_m", "reach_margin_down_m", "reach_margin_out_m", "min_shank_clearance_m", "max_span_slack_m")
"""The fields that ExpertConfig.stuck_<field> replaces while the planner is stuck."""

TREAD_CHANGE_M = 0.05
"""Two foot heights further apart than this are on different treads (the suites' risers are >= 0.10 m; jitter
and the soft feet's sink stay well below it) [m]."""


@dataclass(frozen=True)
class ExpertConfig:
    """Parameters of the scripted expert's foothold rule."""

    stride_m: float = 0.16
    """Base advance per set of steps on level ground [m]."""
    steep_stride_m: float = 0.12
    """Base advance per set when the feet span a slope steeper than 0.5 [m]."""
    edge_margin_m: float = 0.075
    """Planned distance of a foot centre from any step edge or course end [m] (>= 0.05 required)."""
    side_margin_m: float = 0.12
    """Planned distance of a foot centre from the course's side edges [m]."""
    lateral_gain: float = 0.5
    """Fraction of the base's y offset removed per set [-]."""
    max_lateral_step_m: float = 0.06
    """Most sideways base correction per set [m]."""
    yaw_gain: float = 0.5
    """Fraction of the base's yaw removed per set [-]."""
    max_yaw_step_rad: float = 0.12
    """Most yaw correction per set [rad]."""
    max_foot_step_m: float = 0.44
    """A foot moves at most this far forward in one step (the controller shortens beyond 0.45).
    0.38 left a hind foot that had stopped ~0.3 m before the first riser (its shank would hit the
    nosing any closer) unable to reach the first tread's safe part: one hind foot climbed, the
    other stayed on the flat (train.yaml up00_r196t338s3, updown14, updown20, updown35) [m]."""
    back_step_m: float = 0.04
    """A foot may be placed at most this far behind its current x to avoid an edge [m]."""
    stance_shorten_per_slope_m: float = 0.19
    """Front and hind feet each move this much x toward the base per unit stair slope (slope
    clipped at 0.8) [m]."""
    min_shank_clearance_m: float = 0.03
    """Each shank must clear the terrain by this much at the base pose fitted to the new footholds
    (else the foot is moved to the nearest safe x that clears) [m]."""
    behind_cost_factor: float = 2.0
    """A candidate foothold behind the desired x costs this many times its distance (ahead: 1x) [-]."""
    max_span_slack_m: float = 0.03
    """A front foot may be at most 2 half-span + this ahead of its side's hind foot. 0.10 let the
    front pair run a tread ahead on steep short-tread flights; the support triangle for the
    lagging hind leg then pulled the base out of reach (train.yaml up12, updown02) [m]."""
    max_candidates: int = 40
    """Most alternative footholds (1 cm grid) tried per leg in the crawl replay [-]."""
    set_branching: int = 2
    """Passing candidates per leg that the search over a set of steps tries (besides keeping the
    foot); 1 is a greedy choice leg by leg [-]."""
    fallback_min_clearance_m: float = -0.03
    """When no set passes the replay, a foothold that fails it is still taken if every foot is
    reachable and no shank is deeper than this in the terrain at its pre-swing pose (see
    ExpertPlanner._fallback) [m]."""
    shorter_step_m: float = 0.06
    """Besides its set_branching cheapest passing candidates, the search tries for each leg the
    cheapest passing one at least this much behind the cheapest (0: none). The cheapest candidates
    are 1 cm apart, so they fail the later legs of a set together: on test.yaml up03 both hind
    feet could step from the floor to 1.52 m alone but not one after the other (the second
    swing's base shift put the first one's shank 3.4 cm into the riser ahead; at 1.45 m it
    cleared by 6 cm). The search then moved one hind foot a tread up alone, set after set, while
    the other stayed on the floor until no set passed [m]."""
    max_set_replays: int = 1500
    """Most crawl replays per set in that search (~0.2 ms each) [-]."""
    min_progress_m: float = 0.02
    """A set that moves the feet's centroid less than this is stuck: replanned with the hind pair
    leading [m]."""
    min_same_side_gap_m: float = 0.20
    """A hind foot stays at least this far (x) behind its own side's front foot. 0.25 kept a
    hind foot off the tread its front foot stood on at the top of a descent while the front foot
    could not go on: every set kept every foot (test.yaml down01 stalled with LH 0.22 m behind
    LF's tread); 0.15 let a hind foot swing down from the landing to 0.15 m behind its front foot,
    out of its reach: it landed 19 cm short and the robot fell (train.yaml down07). The simulator
    has no self-collision between the legs [m]."""
    min_same_side_gap_climb_m: float = 0.30
    """The same gap for a hind foothold more than 5 cm below its side's front foot (a climb). At
    0.20 the hind pair crept up behind a front pair that could not go on until the stance was
    0.2-0.3 m long (0.65 m asked for) and every candidate put a hind shank into the riser ahead:
    test.yaml up03 and train.yaml up09 stalled 2 of 3, updown11 1 of 3. At 0.35 the short treads
    of train.yaml updown02 (0.252 m) left a hind foot only the edge point of the next tread's safe
    part, and it stalled 3 of 3 (0 of 3 at 0.30) [m]."""
    pair_split_cost_m: float = 10.0
    """Cost added to a set per 0.1 m of height difference beyond 5 cm between the two front feet
    where the set ends (ExpertPlanner._splits: 1.5 for one 0.2 m riser), in metres of foothold
    displacement. The crawl moves both front feet in the same set; a set that takes only one of
    them onto the next tread leaves one side a tread ahead, the start of the dead ends of the
    crawl on steep flights (on descents the right front foot, which swings last, led its partner
    by a tread for sets on end: train.yaml updown14, updown17 and down07 stalled). It is larger
    than any per-leg cost (keeping a foot whose desired x is past an edge costs 20x its distance,
    at most 20 x max_foot_step_m = 8.8), so the search takes a set that moves neither front foot
    onto the next tread over one that moves only one. The hind pair is not charged: a hind foot
    that climbs a tread one set before its partner is the normal way up (charging it too stalled
    train.yaml up18 and updown20 at the foot of the flight). 0 disables [m]."""
    max_front_over_hind_m: float = 0.45
    """A front foothold that climbs (more than 5 cm above its foot) is at most this above the
    lower hind foot (inf: off). The front pair three risers above a hind foot that had not climbed
    (0.52 m on train.yaml updown02, 0.59 m on updown11) left that foot a step it could not take:
    the base shift for it pulled a front foot out of reach or a hind shank into the riser ahead,
    and the stance froze. Two risers of the steepest stairs (0.40 m) stay below it [m]."""
    max_pair_rise_m: float = 0.23
    """Most height difference between the two feet of a pair (one riser of <= 0.20 m plus
    jitter) [m]."""
    descent_lookahead_m: float = 0.35
    """A drop within this much ahead of the front feet's reference already shortens the stance
    (by the slope from the feet's centroid to there) [m]."""
    goal_into_final_flat_m: float = 0.7
    """The expert stops when the base is this far into the final flat (traversed needs 0.5) [m]."""
    reach_margin_down_m: float = 0.02
    """The replay needs every foot reachable this much below its point (the controller's stance
    search presses a foot down, and it searches below a target for the touchdown) [m]."""
    reach_margin_out_m: float = 0.015
    """The replay needs every foot reachable this much farther from the base in x (the controller
    re-fits the base pose to the measured feet) [m]."""
    stuck_escalate_calls: int = 3
    """After this many consecutive stuck plans (min_progress_m, after the hind-lead retry) the
    next plans use the stuck_* values below in place of their fields (the crawl's dead ends, see
    ExpertPlanner.plan) until a set progresses; 0 never [-]."""
    stuck_pair_split_cost_m: float = 0.0
    """pair_split_cost_m while stuck before a drop (descent_lookahead_m): a front foot may go a
    tread down before its partner; on a climb pair_split_cost_m stays [m]."""
    stuck_reach_margin_down_m: float = 0.005
    """reach_margin_down_m while stuck [m]."""
    stuck_reach_margin_out_m: float = 0.0
    """reach_margin_out_m while stuck [m]."""
    stuck_min_shank_clearance_m: float = 0.015
    """min_shank_clearance_m while stuck [m]."""
    stuck_max_span_slack_m: float = 0.08
    """max_span_slack_m while stuck [m]."""

    def relaxed(self) -> "ExpertConfig":
        """This config with the stuck_* values in place of their fields."""
        return replace(self, **{name: getattr(self, "stuck_" + name) for name in STUCK_RELAXED})

    def __post_init__(self) -> None:
        for name in ("stride_m", "steep_stride_m", "max_foot_step_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if not self.edge_margin_m >= 0.05:
            raise ValueError(f"edge_margin_m: must be >= 0.05 m (the foothold rule), got {self.edge_margin_m}")
        for name in ("side_margin_m", "back_step_m", "shorter_step_m", "stance_shorten_per_slope_m", "max_lateral_step_m", "max_yaw_step_rad"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.behind_cost_factor >= 1.0:
            raise ValueError(f"behind_cost_factor: must be >= 1, got {self.behind_cost_factor}")
        if not self.max_front_over_hind_m > 0.0:
            raise ValueError(f"max_front_over_hind_m: must be > 0 (inf: off), got {self.max_front_over_hind_m}")
        if not self.max_span_slack_m >= 0.0:
            raise ValueError(f"max_span_slack_m: must be >= 0, got {self.max_span_slack_m}")
        for name in ("set_branching", "max_set_replays"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if not self.stuck_escalate_calls >= 0:
            raise ValueError(f"stuck_escalate_calls: must be >= 0, got {self.stuck_escalate_calls}")
        for name in ("stuck_reach_margin_down_m", "stuck_reach_margin_out_m", "reach_margin_down_m", "reach_margin_out_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.max_candidates >= 1:
            raise ValueError(f"max_candidates: must be >= 1, got {self.max_candidates}")
        for name in ("lateral_gain", "yaw_gain"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be in [0, 1], got {getattr(self, name)}")


def safe_intervals(geometry, margin_m: float) -> np.ndarray:
    """(K, 2) x intervals on treads at least margin_m from every step edge and from the course ends
    (x = 0 and x_end), sorted; treads shorter than 2 margin give none."""
    edges = np.concatenate([np.asarray(geometry.step_edges_x, dtype=float), [0.0, float(geometry.x_end)]])
    out = []
    for tr in geometry.treads:
        a, b = tr.x_start + margin_m, tr.x_end - margin_m
        if b < a:
            continue
        # Remove the neighbourhood of any edge that falls inside (adjacent treads sharing z).
        pieces = [(a, b)]
        for e in edges:
            nxt = []
            for lo, hi in pieces:
                if e + margin_m <= lo or e - margin_m >= hi:
                    nxt.append((lo, hi))
                    continue
                if e - margin_m > lo:
                    nxt.append((lo, e - margin_m))
                if e + margin_m < hi:
                    nxt.append((e + margin_m, hi))
            pieces = nxt
        out.extend(pieces)
    if not out:
        return np.zeros((0, 2))
    arr = np.array(sorted(out))
    return arr


def nearest_in_intervals(x: float, intervals: np.ndarray, lo: float, hi: float) -> float | None:
    """The point of the union of intervals within [lo, hi] nearest to x; None when there is none."""
    best, best_d = None, np.inf
    for a, b in intervals:
        a2, b2 = max(a, lo), min(b, hi)
        if b2 < a2:
            continue
        c = float(np.clip(x, a2, b2))
        if abs(c - x) < best_d:
            best, best_d = c, abs(c - x)
    return best


class ExpertPlanner:
    """plan(feet, base) -> next four footholds (4, 3) or None when the course is done."""

    def __init__(
        self, geometry, config: ExpertConfig = ExpertConfig(), model: RobotModel = ANYMAL_B, crawl: CrawlConfig = CrawlConfig()
    ):
        self.geometry = geometry
        self.crawl = crawl
        self.config = config
        self.model = model
        self.p_base_nominal = nominal_foot_positions(model)
        self.intervals = safe_intervals(geometry, config.edge_margin_m)
        ff = geometry.final_flat
        # Never plan the front feet off the end of a short final flat.
        front_reach = float(np.max(self.p_base_nominal[:, 0])) + config.edge_margin_m + 0.05
        self.goal_x = min(ff.x_start + config.goal_into_final_flat_m, geometry.x_end - front_reach)
        self._kept: np.ndarray | None = None  # the feet of the last call that kept every foot
        self._relaxed = config.relaxed()
        self._relaxed_climb = replace(self._relaxed, pair_split_cost_m=config.pair_split_cost_m)
        self.stuck_calls = 0  # consecutive stuck plans
        self.relaxed_plans = 0  # plans made with the relaxed config (a statistic)

    def reset(self) -> None:
        """Forget the state of the last episode (the kept feet, the stuck count)."""
        self._kept = None
        self.stuck_calls = 0

    def done(self, p_world_base: np.ndarray) -> bool:
        return float(p_world_base[0]) >= self.goal_x

    def _drop(self, x0: float, x1: float) -> float:
        """How much lower the profile is at x1 than at x0 [m]."""
        z = np.asarray(self.geometry.profile(np.array([x0, x1])), dtype=float)
        return float(z[0] - z[1])

    def _slope(self, x_hind: float, x_fore: float) -> float:
        xs = np.linspace(x_hind, x_fore, 9)
        zs = np.asarray(self.geometry.profile(xs), dtype=float)
        return float(abs(zs[-1] - zs[0]) / max(x_fore - x_hind, 1e-6))

    def plan(self, p_world_feet: np.ndarray, p_world_base: np.ndarray, yaw_rad: float) -> np.ndarray | None:
        """Next four foot-centre targets (4, 3) in `odom`, or None when done."""
        cfg = self.config
        feet = np.asarray(p_world_feet, dtype=float)
        if self.done(p_world_base):
            return None
        # The same feet (within 5 mm) as at a call that kept every foot: the same answer, without
        # the search (the controller asks again every settle_s while the robot stands).
        relaxed = cfg.stuck_escalate_calls > 0 and self.stuck_calls >= cfg.stuck_escalate_calls
        if not relaxed and self._kept is not None and np.allclose(feet, self._kept, atol=0.005):
            self.stuck_calls += 1
            return self._kept.copy()
        if relaxed:
            # A dead end of the crawl (every plan for stuck_escalate_calls calls moved the feet's
            # centroid less than min_progress_m; e.g. the front pair at the top edge of a descent
            # whose lower tread it could reach only one foot at a time, and the hind pair held
            # min_same_side_gap_m behind them): plan with the relaxed rules until a set progresses.
            self.relaxed_plans += 1
        try:
            targets = self._plan(feet, yaw_rad, relaxed)
        finally:
            self.config = cfg
        stuck = float(np.mean(targets[:, 0] - feet[:, 0])) < cfg.min_progress_m
        self.stuck_calls = self.stuck_calls + 1 if stuck else 0
        self._kept = feet.copy() if np.allclose(targets, feet) and not relaxed else None
        return targets

    def _plan(self, feet: np.ndarray, yaw_rad: float, relaxed: bool = False) -> np.ndarray:
        cfg = self.config
        # 1. next base reference (steer toward y = 0, yaw = 0).
        # Lateral reference: the feet's centroid (the base sways toward each support triangle).
        y_ref = float(np.mean(feet[:, 1]))
        dy = -float(np.clip(cfg.lateral_gain * y_ref, -cfg.max_lateral_step_m, cfg.max_lateral_step_m))
        dyaw = -float(np.clip(cfg.yaw_gain * yaw_rad, -cfg.max_yaw_step_rad, cfg.max_yaw_step_rad))
        yaw_next = yaw_rad + dyaw
        # Reference x: the feet's centroid (where the base settles), not the swaying base itself.
        x_ref = float(np.mean(feet[:, 0]))
        nom = self.p_base_nominal[:, :2].copy()
        half, slope, descent = self._terrain_ahead(x_ref)
        if relaxed:
            # The split cost is waived only before a drop: a front foot a tread down ahead of its
            # partner is how the dead end at the top of a lower tread opens (train.yaml down07);
            # on a climb the foot a tread up alone was not followed by its partner (test.yaml up03).
            self.config = self._relaxed if descent else self._relaxed_climb
        stride = cfg.steep_stride_m if slope > 0.3 else cfg.stride_m
        x_next = min(x_ref + stride, self.goal_x + 0.5 * stride)
        y_next = y_ref + dy
        # 2. stance offsets, shortened on stairs (front and hind pair closer together, so that the
        # legs of the pitched base stay mid-range: half-span 0.45 m on flat, ~0.30 m at slope 0.8).
        half_x = self._half_stance(half, slope)
        nom[:, 0] = np.sign(nom[:, 0]) * half_x
        c, s = np.cos(yaw_next), np.sin(yaw_next)
        desired = np.array([x_next, y_next]) + nom @ np.array([[c, s], [-s, c]])
        half_w = 0.5 * float(self.geometry.width) - cfg.side_margin_m
        targets = self._choose(feet, desired, half_x, half_w)
        # Stuck (the set moves the feet's centroid less than min_progress_m: the front pair at the
        # last safe spot before a drop it cannot reach yet, or the hind pair before a riser): the
        # hind pair leads -- its desired x a stride ahead of where it stands, the front pair's
        # where it is -- instead of keeping every foot in place.
        if float(np.mean(targets[:, 0] - feet[:, 0])) < cfg.min_progress_m:
            lead = desired.copy()
            lead[2:, 0] = feet[2:, 0] + stride
            lead[:2, 0] = np.maximum(feet[:2, 0], desired[:2, 0])
            alt = self._choose(feet, lead, half_x, half_w)
            if float(np.mean(alt[:, 0])) > float(np.mean(targets[:, 0])):
                targets = alt
        return targets

    def _terrain_ahead(self, x_ref: float) -> tuple[float, float, bool]:
        """(half: the nominal stance's half length [m], slope [-], descent) of the terrain the
        stance at x_ref (the feet's centroid) walks onto next."""
        cfg = self.config
        nom_x = self.p_base_nominal[:, 0]
        half = 0.5 * (np.max(nom_x) - np.min(nom_x))
        slope = self._slope(x_ref - half, x_ref + half + cfg.stride_m)
        # A descent ahead shortens the stance early: the hind feet come up to the top edge before
        # the front feet go down, so the base is over the flight (not held back over the landing,
        # where a front foot on the first tread is either out of reach or rests its shank on the
        # edge behind it).
        x_far = x_ref + half + cfg.stride_m + cfg.descent_lookahead_m
        descent = self._drop(x_ref, x_far) > 0.0
        if descent:
            slope = max(slope, self._slope(x_ref, x_far))
        return half, slope, descent

    def _half_stance(self, half: float, slope: float) -> float:
        """The stance's half length on a slope: half - stance_shorten_per_slope_m min(slope, 0.8)."""
        return half - self.config.stance_shorten_per_slope_m * min(slope, 0.8)

    def next_set(self, p_world_feet: np.ndarray, yaw_rad: float, relaxed: bool = False) -> np.ndarray:
        """One set of footholds (4, 3) by the foothold rule (plan's steps 1-4; relaxed: with the
        stuck_* values), without plan's goal test, kept-feet memory or stuck count: for a caller
        with its own terrain model (learning.stance_guard)."""
        cfg = self.config
        try:
            return self._plan(np.asarray(p_world_feet, dtype=float), float(yaw_rad), relaxed)
        finally:
            self.config = cfg

    def footholds_near(self, p_world_feet: np.ndarray, desired_xy: np.ndarray, fallback: bool = True) -> np.ndarray:
        """The expert's search over a set of steps (_choose) around given desired points (4, 2)
        instead of its own: per leg the safe x nearest the desired x that passes the crawl replay
        and the stance rules (pair rise, climb gap, front over hind, span), or the foot kept. The
        stance guard of learned footholds (learning.stance_guard) calls it on a staircase fitted to
        the robot's map. Returns (4, 3) foot-centre targets. fallback=False: when no set passes,
        the feet as they are (not _fallback's answer)."""
        feet = np.asarray(p_world_feet, dtype=float)
        half, slope, _ = self._terrain_ahead(float(np.mean(feet[:, 0])))
        half_w = 0.5 * float(self.geometry.width) - self.config.side_margin_m
        return self._choose(feet, np.asarray(desired_xy, dtype=float)[:, :2], self._half_stance(half, slope), half_w, fallback)

    def _choose(self, feet: np.ndarray, desired: np.ndarray, half_x: float, half_w: float, fallback: bool = True) -> np.ndarray:
        """The four footholds for desired points (4, 2), legs in crawl order (see plan).

        Per leg (_leg_options): the safe x (on a tread, off the edges) nearest to its desired x --
        a point behind costs behind_cost_factor times more than one ahead -- that passes the crawl
        replay (_replay). Over the set: a depth-first search over each leg's first
        set_branching passing candidates and keeping the foot (always possible: the controller
        does not swing a foot that stays), minimising the summed cost. A greedy choice leg by leg
        let the first hind step block every later leg of the set (a hind foot taken onto the next
        tread pulls the pre-swing poses of the others out of their reach; train.yaml updown11,
        down07), and the least-bad failing candidate it then sent was a fall. At most
        max_set_replays replays; the best complete set found so far is taken."""
        cfg = self.config
        best: list = [np.inf, feet.copy()]
        self._replays = 0

        def search(i: int, stance: np.ndarray, cost: float) -> None:
            if cost >= best[0] or (self._replays >= cfg.max_set_replays and np.isfinite(best[0])):
                return
            if i == len(self.crawl.order):
                cost += cfg.pair_split_cost_m * self._splits(stance)
                if cost < best[0]:
                    best[0], best[1] = cost, stance.copy()
                return
            leg = self.crawl.order[i]
            options, keep_cost = self._leg_options(stance, leg, desired, half_x, half_w)
            for cand, c in options + [(stance[leg].copy(), keep_cost)]:
                nxt = stance.copy()
                nxt[leg] = cand
                search(i + 1, nxt, cost + c)

        search(0, feet.copy(), 0.0)
        if fallback and np.allclose(best[1], feet):
            return self._fallback(feet, desired, half_x, half_w)
        return best[1]

    @staticmethod
    def _splits(stance: np.ndarray) -> float:
        """How far apart the two front feet stand in height, in units of 0.1 m beyond 5 cm (0 on
        the same tread; 1.5 for one 0.2 m riser between them)."""
        return max(abs(float(stance[0, 2] - stance[1, 2])) - TREAD_CHANGE_M, 0.0) / 0.1

    def _fallback(self, feet: np.ndarray, desired: np.ndarray, half_x: float, half_w: float) -> np.ndarray:
        """No set passes the replay (every foot would stay): leg by leg in crawl order the
        candidate with the largest replay score (smallest shank clearance at its pre-swing pose,
        -inf when a foot is out of reach) if that is at least fallback_min_clearance_m, else the
        foot stays. At the top edge of a descent the replay refuses every step that the crawl
        walks (test.yaml down01 stalled without this); a hind foot taken to the next tread with
        the other hind shank 8 cm in the riser ahead was a fall (train.yaml updown11)."""
        cfg = self.config
        stance = feet.copy()
        for leg in self.crawl.order:
            options, _ = self._leg_options(stance, leg, desired, half_x, half_w, scored=True)
            best, best_score = stance[leg].copy(), cfg.fallback_min_clearance_m
            for cand, _, score in options:
                if score >= best_score:
                    best, best_score = cand, score
            stance[leg] = best
        return stance

    def _leg_options(
        self, stance: np.ndarray, leg: int, desired: np.ndarray, half_x: float, half_w: float, scored: bool = False
    ) -> tuple[list, float]:
        """([(foothold (3,), cost)] of the first set_branching candidates for `leg` that pass the
        replay, cheapest first, then the cheapest passing one shorter_step_m or more behind the
        first; the cost of keeping the foot). A front foot stays within
        2 half_x + max_span_slack_m of its own side's hind foot and at least min_same_side_gap_m
        ahead of it. scored: instead every one of the
        first max_candidates with its replay score, [(foothold, cost, score)]."""
        cfg = self.config
        x_cur = float(stance[leg, 0])
        lo, hi = x_cur - cfg.back_step_m, x_cur + cfg.max_foot_step_m
        if leg < 2:  # front: LF pairs with LH (2), RF with RH (3)
            hi = min(hi, float(stance[leg + 2, 0]) + 2.0 * half_x + cfg.max_span_slack_m)
            # ... and stays min_same_side_gap_m ahead of it: the hind foot swings first in the
            # crawl, so a front foot stepping back after it would close the gap the hind rule kept.
            lo = max(lo, float(stance[leg + 2, 0]) + cfg.min_same_side_gap_m)
        else:  # hind: stays min_same_side_gap_m behind its side's front foot (knees, shins)
            hi = min(hi, float(stance[leg - 2, 0]) - cfg.min_same_side_gap_m)
        grid = np.arange(lo, hi + 1e-9, 0.01)
        ok = np.zeros(grid.shape, dtype=bool)
        for a, b in self.intervals:
            ok |= (grid >= a) & (grid <= b)
        # At most one tread above or below the other foot of its pair (LF-RF, LH-RH): a hind
        # foot two treads above the other leaves a stance whose support triangle for the
        # lagging leg's swing pulls the base out of that leg's reach (the lagging foot then
        # never follows; test.yaml updown02, train.yaml updown11/updown23).
        partner = stance[leg ^ 1]
        # z_c: the foot centre's height at each candidate (tread + foot radius).
        z_c = np.asarray(self.geometry.height_at(grid, np.full(grid.shape, desired[leg, 1])), dtype=float)
        z_c = z_c + self.model.foot_radius_m
        ok &= np.abs(z_c - partner[2]) <= cfg.max_pair_rise_m
        if leg < 2 and np.isfinite(cfg.max_front_over_hind_m):
            # A front foot climbs no higher than max_front_over_hind_m above the lower hind foot
            # (the stance that set leaves must still let that hind foot follow).
            climbs = z_c > float(stance[leg, 2]) + TREAD_CHANGE_M
            ok &= ~climbs | (z_c - float(np.min(stance[2:, 2])) <= cfg.max_front_over_hind_m)
        if leg >= 2 and cfg.min_same_side_gap_climb_m > cfg.min_same_side_gap_m:
            front = stance[leg - 2]
            below = z_c < front[2] - TREAD_CHANGE_M
            ok &= ~below | (grid <= float(front[0]) - cfg.min_same_side_gap_climb_m)
        xs = grid[ok]  # the allowed candidates
        d = xs - desired[leg, 0]
        # Desired x inside an edge's unsafe band (no safe point within 1 cm), or the safe point
        # nearest to it fails the replay (a hind shank against the riser ahead, a front shank on
        # the nosing behind): step over the edge (onto the next tread) rather than creep toward
        # it; else nearest, behind costlier.
        in_band = not np.any(np.abs(d) <= 0.01)
        memo: dict = {}  # x -> (foothold, replay): the nearest is replayed again below

        def replay_at(x: float) -> tuple[np.ndarray, tuple[bool, float]]:
            if x in memo:
                self._replays = getattr(self, "_replays", 0) + 1  # counted: max_set_replays cuts as before
            else:
                cand = self._foothold(x, desired[leg, 1], half_w)
                memo[x] = (cand, self._replay(stance, leg, cand))
            return memo[x][0].copy(), memo[x][1]

        if not in_band:
            in_band = replay_at(float(xs[np.argmin(np.abs(d))]))[1][0] is False
        factor = 10.0 * cfg.behind_cost_factor if in_band else cfg.behind_cost_factor

        def cost_of(dx: float) -> float:
            return dx if dx >= 0.0 else -factor * dx

        cost = np.where(d >= 0.0, d, -factor * d)
        order = np.argsort(cost, kind="stable")
        out = []
        # has_shorter: no shorter step is wanted, or one is among the options already.
        has_shorter = not cfg.shorter_step_m > 0.0
        for j in order[: cfg.max_candidates]:
            x = float(xs[j])
            shorter = bool(out) and x <= float(out[0][0][0]) - cfg.shorter_step_m + 1e-9
            if not scored and len(out) >= cfg.set_branching and not shorter:
                continue  # branching enough; only the shorter step is still wanted
            cand, (passed, score) = replay_at(x)
            if scored:
                out.append((cand, float(cost[j]), score))
            elif passed:
                out.append((cand, float(cost[j])))
                has_shorter = has_shorter or shorter
                if len(out) >= cfg.set_branching and has_shorter:
                    break
        return out, cost_of(x_cur - float(desired[leg, 0]))

    def _replay(self, stance: np.ndarray, leg: int, cand: np.ndarray) -> tuple[bool, float]:
        """(passed, score) of moving `leg` to cand: at the base pose the controller moves to before
        the leg lifts, every foot reachable and every shank clear (the swing leg's strictly), and
        at the pose fitted to the feet after this step (where the next legs' shifts go), so that
        a foot that is clear only while it lands (a hind shank over the nosing ahead once the base
        moves on) is not taken. score: the smallest shank clearance at the pre-swing pose."""
        self._replays = getattr(self, "_replays", 0) + 1
        h = self.geometry.height_at
        p_base, R_base, _ = pre_swing_base_pose(stance, leg, cand, self.p_base_nominal, self.crawl, h)
        after = stance.copy()
        after[leg] = cand
        p_fit, R_fit = base_pose_for_footholds(after, self.p_base_nominal, self.crawl, h)
        if all(self._clear(after[i], i, p_base, R_base, strict=i == leg) for i in range(4)) and all(
            self._clear(after[i], i, p_fit, R_fit, strict=False) for i in range(4)
        ):
            return True, np.inf
        return False, min(shank_clearance_m(after[i], i, p_base, R_base, h, self.model) for i in range(4))

    def _foothold(self, x: float, y: float, half_w: float) -> np.ndarray:
        y = float(np.clip(y, -half_w, half_w))
        return np.array([x, y, float(self.geometry.height_at(x, y)) + self.model.foot_radius_m])

    def _clear(self, p_foot: np.ndarray, leg: int, p_base: np.ndarray, R_base: np.ndarray, strict: bool = True) -> bool:
        """Reachable with the shank clear: by min_shank_clearance_m (strict) or just above 0."""
        c = shank_clearance_m(p_foot, leg, p_base, R_base, self.geometry.height_at, self.model)
        if c < (self.config.min_shank_clearance_m if strict else 0.0):
            return False
        # Reach margin: the controller re-fits the pose to measured feet and searches below the
        # target for the touchdown; the target must stay reachable reach_margin_down_m lower and
        # reach_margin_out_m farther out.
        cfg = self.config
        out = cfg.reach_margin_out_m * np.sign(p_foot[0] - p_base[0])
        for dp in ((0.0, 0.0, -cfg.reach_margin_down_m), (out, 0.0, 0.0)):
            if not ik_leg(R_base.T @ (p_foot + np.array(dp) - p_base), leg, self.model).ok:
                return False
        return True
