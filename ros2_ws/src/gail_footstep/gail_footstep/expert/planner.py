"""The scripted expert: the next set of four footholds from the world's exact geometry.

Privileged, as the report's preselected footholds were: it reads TerrainGeometry (sim_bridge.worlds)
directly. The foothold rule, per set of steps:

1. The next base reference: x advanced by stride_m (shortened on steep stairs, see below); y and yaw
   steered back toward the course centre line (gait.steering).
2. Each foot's desired point is that reference plus the nominal stance offset (rotated by the new
   yaw); on stairs the stance is shortened in x by stance_shorten_per_slope_m * slope so front and
   hind legs stay within reach of the pitched base. A descent within descent_lookahead_m shortens
   the stance early.
3. Its x is moved to the nearest point on a tread at least edge_margin_m from every step edge
   (behind costs behind_cost_factor times more), within the step range and the stance rules of
   gail_footstep.feasibility (step length, same-side span and gap, pair rise, front over hind), its
   y kept within the width minus side_margin_m, its z the tread height plus the foot radius
   (targets are foot-sphere centres). Each candidate must pass the crawl replay
   (feasibility.CrawlReplay: reach and shank clearance at the base poses the controller moves
   through); when the safe point nearest the desired x fails it, the foot steps over the edge
   instead of creeping toward it.
   The set is chosen by a small depth-first search (each leg's first set_branching passing
   candidates, a step shorter_step_m shorter than the first, or keeping the foot; least summed
   cost), not leg by leg: a first step may leave no passing foothold for the later legs. A foothold
   that fails the replay is sent only when no set moves any foot, and only if no shank is deeper
   than fallback_min_clearance_m in the terrain.
4. Stuck (a set that moves the feet's centroid less than min_progress_m): replanned with the hind
   pair leading, a stride ahead of where it stands.
5. Still stuck for stuck.escalate_calls plans in a row (a dead end of the crawl: the front pair at
   the top edge of a lower tread it may reach only one foot at a time, the hind pair held behind
   it, every plan moving a foot by 1-3 cm): the next plans use the relaxed rules of
   ExpertConfig.stuck (StuckRelaxation: smaller reach margins and shank clearance, more span slack; before a drop no
   pair split cost) until a set progresses again.
6. Done (None) once the base is goal_into_final_flat_m into the final flat.
7. Lookahead (lookahead): the set chosen by 3-4 is replanned from, as if executed; when that next
   set would be stuck, the cheapest other complete set of the search whose next set progresses is
   taken instead. The steepest flights (rise near 0.20 m on short treads) hold dead ends of the
   leg-by-leg crawl that no single set undoes (a hind foot left on the floor while the other three
   climbed); a planner that sees only one set walks into them. The replay does not check the
controller's own shift-reach test along the shift from the current desired pose, so the controller
still refuses some steps the replay passed (it then ends the set and the planner replans from the
feet as they stand).

Units: metres, radians; world frame = `odom`; leg order LF RF LH RH.

The module is over 400 lines because the foothold rule, its search over sets, the stuck handling
and the lookahead are one planner with shared state (the kept feet, the stuck count).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from gail_footstep.closed_loop import course_goal_x
from gail_footstep.feasibility import (
    TREAD_CHANGE_M, CrawlReplay, FeasibilityConfig, in_intervals, rules_mask, safe_intervals, step_range,
)
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.gait.steering import SteeringConfig, steering_reference
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel

STUCK_RELAXED_RULES = ("reach_margin_down_m", "reach_margin_out_m", "min_shank_clearance_m", "max_span_slack_m")
"""The FeasibilityConfig fields that StuckRelaxation replaces while the planner is stuck (and
pair_split_cost_m, ExpertConfig's own)."""


@dataclass(frozen=True)
class StuckRelaxation:
    """How the expert gets out of a dead end of the crawl (module doc, step 5): after
    escalate_calls stuck plans in a row, the plans use these values in place of the fields of the
    same name (FeasibilityConfig's, and ExpertConfig.pair_split_cost_m before a drop) until a set
    progresses. ROS parameters `stuck.<field>`."""

    escalate_calls: int = 3
    """Consecutive stuck plans (min_progress_m, after the hind-lead retry) before the relaxed
    values apply; 0 never [-]."""
    pair_split_cost_m: float = 0.0
    """ExpertConfig.pair_split_cost_m while stuck before a drop (descent_lookahead_m): a front foot
    may go a tread down before its partner; on a climb pair_split_cost_m stays [m]."""
    reach_margin_down_m: float = 0.005
    """FeasibilityConfig.reach_margin_down_m while stuck [m]."""
    reach_margin_out_m: float = 0.0
    """FeasibilityConfig.reach_margin_out_m while stuck [m]."""
    min_shank_clearance_m: float = 0.015
    """FeasibilityConfig.min_shank_clearance_m while stuck [m]."""
    max_span_slack_m: float = 0.08
    """FeasibilityConfig.max_span_slack_m while stuck [m]."""

    def __post_init__(self) -> None:
        if not self.escalate_calls >= 0:
            raise ValueError(f"stuck.escalate_calls: must be >= 0, got {self.escalate_calls}")
        for name in STUCK_RELAXED_RULES:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"stuck.{name}: must be >= 0, got {getattr(self, name)}")

    def rules(self, rules: FeasibilityConfig) -> FeasibilityConfig:
        """`rules` with this relaxation's values of STUCK_RELAXED_RULES in place of their fields."""
        return replace(rules, **{name: getattr(self, name) for name in STUCK_RELAXED_RULES})


@dataclass(frozen=True)
class ExpertConfig:
    """Parameters of the scripted expert's foothold rule (its feasibility rules: FeasibilityConfig;
    its steering: SteeringConfig)."""

    stride_m: float = 0.16
    """Base advance per set of steps on level ground [m]."""
    steep_stride_m: float = 0.12
    """Base advance per set when the feet span a slope steeper than 0.3 [m]."""
    side_margin_m: float = 0.12
    """Planned distance of a foot centre from the course's side edges [m]."""
    stance_shorten_per_slope_m: float = 0.19
    """Front and hind feet each move this much x toward the base per unit stair slope (slope
    clipped at 0.8) [m]."""
    behind_cost_factor: float = 2.0
    """A candidate foothold behind the desired x costs this many times its distance (ahead: 1x) [-]."""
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
    are 1 cm apart, so they fail the later legs of a set together: two hind feet that can each step
    onto the first tread alone may not both, one after the other (the second swing's base shift
    puts the first one's shank into the riser ahead), where a step 7 cm shorter clears [m]."""
    max_set_replays: int = 1500
    """Most crawl replays per set in that search (~0.2 ms each) [-]."""
    min_progress_m: float = 0.02
    """A set that moves the feet's centroid less than this is stuck: replanned with the hind pair
    leading [m]."""
    pair_split_cost_m: float = 10.0
    """Cost added to a set per 0.1 m of height difference beyond 5 cm between the two front feet
    where the set ends (ExpertPlanner._splits: 1.5 for one 0.2 m riser), in metres of foothold
    displacement. The crawl moves both front feet in the same set; a set that takes only one of
    them onto the next tread leaves one side a tread ahead, the start of the dead ends of the
    crawl on steep flights. It is larger than any per-leg cost (keeping a foot whose desired x is
    past an edge costs 20x its distance, at most 20 x max_foot_step_m = 8.8), so the search takes
    a set that moves neither front foot onto the next tread over one that moves only one. The hind
    pair is not charged: a hind foot that climbs a tread one set before its partner is the normal
    way up. 0 disables [m]."""
    descent_lookahead_m: float = 0.35
    """A drop within this much ahead of the front feet's reference already shortens the stance
    (by the slope from the feet's centroid to there) [m]."""
    goal_into_final_flat_m: float = 0.7
    """The expert stops when the base is this far into the final flat (traversed needs 0.5) [m]."""
    lookahead: bool = True
    """Look one set ahead (ExpertPlanner._look_ahead): when the next set after the chosen one
    would be stuck, take instead the cheapest of the search's other complete sets whose own next
    set progresses. A dead end of the crawl (a hind foot left on the floor below a riser while the
    other three climbed) is made one set before it shows [-]."""
    lookahead_min_slope: float = 0.55
    """The lookahead runs only where the terrain under and ahead of the stance is steeper than
    this (rise over tread; ExpertPlanner._terrain_ahead): the dead ends are those of the steepest
    flights, and the replanning doubles a set's planning time [-]."""
    stuck: StuckRelaxation = field(default_factory=StuckRelaxation)
    """The relaxed rules at a dead end of the crawl (StuckRelaxation)."""

    def relaxed(self) -> "ExpertConfig":
        """This config with stuck.pair_split_cost_m in place of pair_split_cost_m."""
        return replace(self, pair_split_cost_m=self.stuck.pair_split_cost_m)

    def relaxed_rules(self, rules: FeasibilityConfig) -> FeasibilityConfig:
        """`rules` with the stuck values in place of their fields (StuckRelaxation.rules)."""
        return self.stuck.rules(rules)

    def __post_init__(self) -> None:
        for name in ("stride_m", "steep_stride_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("side_margin_m", "shorter_step_m", "stance_shorten_per_slope_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.behind_cost_factor >= 1.0:
            raise ValueError(f"behind_cost_factor: must be >= 1, got {self.behind_cost_factor}")
        for name in ("set_branching", "max_set_replays"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if not self.max_candidates >= 1:
            raise ValueError(f"max_candidates: must be >= 1, got {self.max_candidates}")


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

    def __init__(self, geometry, config: ExpertConfig = ExpertConfig(), model: RobotModel = ANYMAL_B,
                 crawl: CrawlConfig = CrawlConfig(), rules: FeasibilityConfig = FeasibilityConfig(),
                 steering: SteeringConfig = SteeringConfig()):
        self.geometry = geometry
        self.crawl = crawl
        self.config = config
        self.model = model
        self.steering = steering
        self.p_base_nominal = nominal_foot_positions(model)
        self.intervals = safe_intervals(geometry, rules.edge_margin_m)
        self.goal_x = course_goal_x(geometry, config.goal_into_final_flat_m, rules.edge_margin_m, model)
        self._kept: np.ndarray | None = None  # the feet of the last call that kept every foot
        self._base = (config, CrawlReplay(geometry, rules, model, crawl))
        relaxed = CrawlReplay(geometry, config.relaxed_rules(rules), model, crawl)
        self._relaxed = (config.relaxed(), relaxed)
        self._relaxed_climb = (config, relaxed)
        self.config, self.replay = self._base
        self.stuck_calls = 0  # consecutive stuck plans
        self.relaxed_plans = 0  # plans made with the relaxed config (a statistic)
        self.lookahead_changes = 0  # sets the lookahead chose over the search's best (a statistic)
        self.alternatives: list = []  # the chosen search's complete sets, cheapest first

    @property
    def rules(self) -> FeasibilityConfig:
        """The feasibility rules in force (relaxed while stuck)."""
        return self.replay.config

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
        relaxed = cfg.stuck.escalate_calls > 0 and self.stuck_calls >= cfg.stuck.escalate_calls
        if not relaxed and self._kept is not None and np.allclose(feet, self._kept, atol=0.005):
            self.stuck_calls += 1
            return self._kept.copy()
        if relaxed:
            # A dead end of the crawl (every plan for stuck.escalate_calls calls moved the feet's
            # centroid less than min_progress_m; e.g. the front pair at the top edge of a descent
            # whose lower tread it could reach only one foot at a time, and the hind pair held
            # min_same_side_gap_m behind them): plan with the relaxed rules until a set progresses.
            self.relaxed_plans += 1
        try:
            targets = self._plan(feet, yaw_rad, relaxed)
            if cfg.lookahead:
                targets = self._look_ahead(feet, yaw_rad, targets, relaxed)
        finally:
            self.config, self.replay = self._base
        stuck = float(np.mean(targets[:, 0] - feet[:, 0])) < cfg.min_progress_m
        self.stuck_calls = self.stuck_calls + 1 if stuck else 0
        self._kept = feet.copy() if np.allclose(targets, feet) and not relaxed else None
        return targets

    def _progress(self, feet: np.ndarray, targets: np.ndarray) -> float:
        """How far a set moves the feet's centroid along x [m]."""
        return float(np.mean(targets[:, 0] - feet[:, 0]))

    def _look_ahead(self, feet: np.ndarray, yaw_rad: float, targets: np.ndarray, relaxed: bool) -> np.ndarray:
        """`targets`, or, when the set planned from them (as if executed) would be stuck, the
        cheapest other complete set of the same search that progresses and whose next set
        progresses too (ExpertConfig.lookahead); `targets` when there is none."""
        cfg = self.config
        if self._terrain_ahead(float(np.mean(feet[:, 0])))[1] <= cfg.lookahead_min_slope:
            return targets
        alternatives = list(getattr(self, "alternatives", []))
        _, yaw_next = steering_reference(feet, yaw_rad, self.steering)

        def next_progresses(stance: np.ndarray) -> bool:
            mode = self.config, self.replay
            try:
                return self._progress(stance, self._plan(stance, yaw_next, relaxed)) >= cfg.min_progress_m
            finally:
                self.config, self.replay = mode

        if self._progress(feet, targets) < cfg.min_progress_m or next_progresses(targets):
            return targets
        for alt in alternatives:
            if np.array_equal(alt, targets) or self._progress(feet, alt) < cfg.min_progress_m:
                continue
            if next_progresses(alt):
                self.lookahead_changes += 1
                return alt
        return targets

    def _plan(self, feet: np.ndarray, yaw_rad: float, relaxed: bool = False) -> np.ndarray:
        cfg = self.config
        # 1. next base reference (steer toward y = 0, yaw = 0; the feet's centroid as the lateral
        # reference: the base sways toward each support triangle).
        y_next, yaw_next = steering_reference(feet, yaw_rad, self.steering)
        # Reference x: the feet's centroid (where the base settles), not the swaying base itself.
        x_ref = float(np.mean(feet[:, 0]))
        nom = self.p_base_nominal[:, :2].copy()
        half, slope, descent = self._terrain_ahead(x_ref)
        if relaxed:
            # The split cost is waived only before a drop: a front foot a tread down ahead of its
            # partner is how the dead end at the top of a lower tread opens; on a climb a foot a
            # tread up alone is not followed by its partner.
            self.config, self.replay = self._relaxed if descent else self._relaxed_climb
        stride = cfg.steep_stride_m if slope > 0.3 else cfg.stride_m
        x_next = min(x_ref + stride, self.goal_x + 0.5 * stride)
        # 2. stance offsets, shortened on stairs (front and hind pair closer together, so that the
        # legs of the pitched base stay mid-range: half-span 0.45 m on flat, ~0.30 m at slope 0.8).
        half_x = self._half_stance(half, slope)
        nom[:, 0] = np.sign(nom[:, 0]) * half_x
        c, s = np.cos(yaw_next), np.sin(yaw_next)
        desired = np.array([x_next, y_next]) + nom @ np.array([[c, s], [-s, c]])
        half_w = 0.5 * float(self.geometry.width) - cfg.side_margin_m
        targets = self._choose(feet, desired, half_x, half_w)
        self.alternatives = list(self._found)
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
                self.alternatives = list(self._found)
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
        stuck values), without plan's goal test, kept-feet memory or stuck count (a label for
        any state)."""
        try:
            return self._plan(np.asarray(p_world_feet, dtype=float), float(yaw_rad), relaxed)
        finally:
            self.config, self.replay = self._base

    def footholds_near(self, p_world_feet: np.ndarray, desired_xy: np.ndarray, fallback: bool = True) -> np.ndarray:
        """The expert's search over a set of steps (_choose) around given desired points (4, 2)
        instead of its own: per leg the safe x nearest the desired x that passes the crawl replay
        and the stance rules, or the foot kept. Returns (4, 3) foot-centre targets.
        fallback=False: when no set passes, the feet as they are (not _fallback's answer)."""
        feet = np.asarray(p_world_feet, dtype=float)
        half, slope, _ = self._terrain_ahead(float(np.mean(feet[:, 0])))
        half_w = 0.5 * float(self.geometry.width) - self.config.side_margin_m
        return self._choose(
            feet, np.asarray(desired_xy, dtype=float)[:, :2], self._half_stance(half, slope), half_w, fallback
        )

    def _choose(
        self, feet: np.ndarray, desired: np.ndarray, half_x: float, half_w: float, fallback: bool = True
    ) -> np.ndarray:
        """The four footholds for desired points (4, 2), legs in crawl order (see plan).

        Per leg (_leg_options): the safe x (on a tread, off the edges) nearest to its desired x --
        a point behind costs behind_cost_factor times more than one ahead -- that passes the crawl
        replay (_replay). Over the set: a depth-first search over each leg's first
        set_branching passing candidates and keeping the foot (always possible: the controller
        does not swing a foot that stays), minimising the summed cost. A greedy choice leg by leg
        lets the first hind step block every later leg of the set (a hind foot taken onto the next
        tread pulls the pre-swing poses of the others out of their reach), and the least-bad
        failing candidate it then sends can be a fall. At most
        max_set_replays replays; the best complete set found so far is taken."""
        cfg = self.config
        best: list = [np.inf, feet.copy()]
        self._replays = 0
        found: list = []  # every complete set that was the best so far when found: (cost, stance)

        def search(i: int, stance: np.ndarray, cost: float) -> None:
            if cost >= best[0] or (self._replays >= cfg.max_set_replays and np.isfinite(best[0])):
                return
            if i == len(self.crawl.order):
                cost += cfg.pair_split_cost_m * self._splits(stance)
                if cost < best[0]:
                    best[0], best[1] = cost, stance.copy()
                    found.append((cost, best[1]))
                return
            leg = self.crawl.order[i]
            options, keep_cost = self._leg_options(stance, leg, desired, half_x, half_w)
            for cand, c in options + [(stance[leg].copy(), keep_cost)]:
                nxt = stance.copy()
                nxt[leg] = cand
                search(i + 1, nxt, cost + c)

        search(0, feet.copy(), 0.0)
        self._found = [st for _, st in sorted(found, key=lambda cs: cs[0])]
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
        walks, and without this fallback the expert stalls there; a hind foot taken to the next
        tread with the other hind shank 8 cm in the riser ahead falls."""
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
        first; the cost of keeping the foot). The candidates keep the step range and the stance
        rules (feasibility.step_range, rules_mask) and lie on the safe intervals. scored: instead
        every one of the first max_candidates with its replay score, [(foothold, cost, score)]."""
        cfg = self.config
        x_cur = float(stance[leg, 0])
        lo, hi = step_range(stance, leg, half_x, self.rules)
        grid = np.arange(lo, hi + 1e-9, 0.01)
        # z_c: the foot centre's height at each candidate (tread + foot radius).
        z_c = np.asarray(self.geometry.height_at(grid, np.full(grid.shape, desired[leg, 1])), dtype=float)
        z_c = z_c + self.model.foot_radius_m
        ok = in_intervals(grid, self.intervals) & rules_mask(stance, leg, grid, z_c, self.rules, self.geometry)
        xs = grid[ok]  # the allowed candidates
        d = xs - desired[leg, 0]
        # Desired x inside an edge's unsafe band (no safe point within 1 cm), or the safe point
        # nearest to it fails the replay (a hind shank against the riser ahead, a front shank on
        # the nosing behind): step over the edge (onto the next tread) rather than creep toward
        # it; else nearest, behind costlier.
        in_band = not np.any(np.abs(d) <= 0.01)
        memo: dict = {}  # x -> (foothold, replay): the nearest is replayed again below

        def replay_at(x: float) -> tuple[np.ndarray, tuple[bool, float]]:
            self._replays = getattr(self, "_replays", 0) + 1  # a repeat counts too: max_set_replays
            if x not in memo:
                cand = self._foothold(x, desired[leg, 1], half_w)
                memo[x] = (cand, self.replay.step(stance, leg, cand))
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

    def _foothold(self, x: float, y: float, half_w: float) -> np.ndarray:
        y = float(np.clip(y, -half_w, half_w))
        return np.array([x, y, float(self.geometry.height_at(x, y)) + self.model.foot_radius_m])
