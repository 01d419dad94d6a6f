"""The stance guard: learned footholds checked by the expert's own feasibility rules, on a staircase
fitted to the robot's map (nothing privileged).

The scripted expert succeeds in physics because every foothold it sends passes a replay of the
crawl (gail_footstep.expert.planner: the base pose the controller shifts to before the leg lifts,
every foot reachable there with the shank clear of the terrain, and again at the pose after the
step) and a few stance rules (the two feet of a pair at most one riser apart, a hind foot below its
front foot kept 0.30 m behind it, a front foot at most 0.45 m above the lower hind foot). Learned
footholds break these: on worlds/test.yaml up03 the GAIL policy took a hind foot a tread up where
the expert held it, and the robot pitched past 0.8 rad two steps later.

The guard gives the learned targets to ExpertPlanner.footholds_near on a MapTerrain instead of
the world's geometry:

    profile:  h(x), the median of the known cells within half_band_m of the feet's mean y
              (map_profile.band_profile; rows under a stance foot that the map lacks take its
              contact height);
    treads:   the known rows cut into level intervals, a row joining the current one while its
              height is within step_threshold_m of the interval's median
              (map_profile.profile_levels: a riser smeared into a ramp is still cut), each at
              the median of its heights; a level of <= max_dip_rows rows lower than both of its
              (equal) neighbours is noise inside one tread and merged into it
              (map_profile.merge_dips); the cuts are the edges, an up-edge rise_offset_cells
              into the first higher row; a level is a tread (footholds allowed) with at least
              min_tread_rows known rows or a stance foot on it;
    z(x, y):  piecewise constant in x (the higher side at an edge), independent of y.

Per leg in crawl order the result is the learned x when it passes (on the 1 cm grid), else the
nearest passing x on a tread at least edge_margin_m from every mapped edge (behind costs more), or
the foot kept; a keep costs what the learned step would have moved. The policy still decides
where each foot goes and which feet move; the guard only moves a target that the expert's own
replay refuses (the search runs without the expert's all-refused fallback: no_search_fallback).
A set that leaves the trailing foot of a pair out of one step's reach of its partner's tread is
searched again with that foot pulled forward (trailing_reach_m). When that leaves a set that
does not progress (< min_progress_m, 2 cm), the expert's foothold rule plans the set on the
fitted staircase instead (plan_when_stuck), then the guard's search runs with the expert's stuck
relaxation (relax_when_stuck), then the search and the rule on the staircase with its up-edges
2 cm later (stuck_rise_shift_m: the fitted ones lie early), and only when these fail too is the learned set sent as it is
(yield_when_stuck), if it keeps the expert's stance rules (yield_needs_stance_rules); else the
robot holds. `stats` counts which of these each set was, so that an evaluation says how much of
the walk the policy chose.
Everything reads the robot's map, feet and model.

Units: metres; frame `odom`; leg order LF RF LH RH; targets are foot-sphere centres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gail_footstep.expert.planner import TREAD_CHANGE_M, ExpertConfig, ExpertPlanner
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.learning.map_profile import band_profile, merge_dips, profile_levels
from sim_bridge.robot.model import ANYMAL_B, RobotModel
from sim_bridge.worlds.geometry import piecewise_top


@dataclass(frozen=True)
class StanceGuardConfig:
    """The stance guard's parameters (footholds.refine_on_map applies it last)."""

    enabled: bool = True
    """Apply the guard (off: the refined learned targets as they are, for ablations) [-]."""
    edge_margin_m: float = 0.08
    """Least distance of a guarded foothold from a mapped edge (the expert's 0.075 m from the true
    edges, plus the map's edge location error of about a cell) [m]."""
    step_threshold_m: float = 0.04
    """Height jump between known map rows that marks an edge (EdgeAvoidConfig's) [m]."""
    max_foot_step_m: float = 0.40
    """A guarded foot moves at most this far in x (the expert's 0.44 with a 0.2 m rise is a step
    longer than the controller's 0.45 m: worlds/test.yaml down01 and updown05 in the fast env) [m]."""
    plan_when_stuck: bool = True
    """When the guarded set would move the feet's centroid less than the expert's min_progress_m,
    the expert's own foothold rule plans the set on the fitted staircase (then with its stuck
    relaxation): the guard has no memory, and a policy that asks again and again for a step the
    replay refuses stands for ever (worlds/test.yaml up00 in the fast env: a front foot a tread up
    refused 20 sets in a row, the hind feet asked to stay) [-]."""
    yield_when_stuck: bool = True
    """When neither the guarded set nor the planned one moves the feet's centroid min_progress_m
    and the learned set does, the learned set is sent as it is (the last resort: a fitted
    staircase that refuses everything) [-]."""
    no_search_fallback: bool = True
    """The guard's searches run without the expert's fallback (ExpertPlanner._fallback: when no
    set passes the replay, any foothold that passes for one leg, or the best-scoring failing one,
    whatever the desired points). That fallback serves the expert at the top of a descent; in the
    guard it moved feet the policy kept, away from every learned target: on worlds/test.yaml
    updown02 it sent RF a tread up alone with RH, and no set moved the robot after that. Without
    it such a set keeps every foot, and the expert's rule plans the set (plan_when_stuck) [-]."""
    relax_when_stuck: bool = True
    """When neither the guarded set nor the planned one progresses, the guard's search is run
    again around the learned targets with the expert's stuck relaxation (ExpertConfig.relaxed:
    smaller reach margins and shank clearance, more span slack; the pair split cost kept) before
    the learned set is yielded [-]."""
    yield_needs_stance_rules: bool = True
    """The learned set is yielded only when it keeps the expert's stance rules on the targets'
    own heights: the two feet of a pair at most max_pair_rise_m apart, and the two pairs' splits
    toward the same side no more than that together (LF and LH a riser above RF and RH rolled the
    base past 0.8 rad on up03), a front foot at most max_front_over_hind_m above the lower hind
    foot. Otherwise the guarded set is sent (the
    robot holds; the next map may free it). Yields that broke them were the falls and stalls of
    worlds/test.yaml up03 and updown02: a hind foot 0.37 m above its partner, a front foot 0.56 m
    above the lower hind foot; no set moved the robot after either [-]."""
    half_band_m: float = 0.3
    """The profile is the median of the known cells within this of the feet's mean y (the
    staircase spans the course; a single column through the body's centre line held only two
    riser-face cells at the start of worlds/test.yaml up03) [m]."""
    min_tread_rows: int = 3
    """A level with fewer known rows is not a tread (no foothold on it), unless a stance foot
    stands on it: a riser face seen from below fills one or two rows at heights between the two
    treads [-]."""
    smear_high: bool = True
    """A non-tread level between two others (a riser face smeared over a cell or two, often lower
    than the tread above it) takes the higher neighbour's height [-]."""
    max_dip_rows: int = 2
    """A level of at most this many known rows that lies lower than both its neighbours, while
    they are within step_threshold_m of each other, is a noisy row inside one tread, not a level:
    it is merged into its neighbours. On worlds/test.yaml up03 single rows 0.06-0.11 m low, 2-4 cm
    past an up-edge (the riser face under the nosing), cut the treads in two; the safe part of
    the tread beyond shrank to 6 cm and the expert's own rule on the fitted staircase stalled
    there (0: no merging) [rows]."""
    rise_offset_cells: float = 1.0
    """An up-edge is put this many cells past the lower boundary of the first map row of the
    higher level (1: at that row's far boundary; 0: at its lower one). The map's keep-the-highest
    fusion and the nosing move the upper height into the rows before the riser, so the fitted
    up-edges lie early: 1.8 cm before the true ones (median) at the row's lower boundary, on the
    expert's walks of test.yaml up03 and updown02, and still 0.2-1.8 cm before them (6 edges of
    updown02 e1) at the row's centre (0.5, the value until 2026-12-22). A hind foot before a riser
    then fails the replay's shank clearance on the fitted staircase where it passes on the true
    one: at 0.5 the fronts of test updown02 e1 could not step up from a tread (RH 8.6 cm before a
    fitted edge 1.6 cm early), every later set went through the guard's last resorts and the
    robot stalled; at 1.0 the three episodes of updown02 traversed. On a map that samples the
    surface at the cell centres exactly the edge lies within half a cell of the row's lower
    boundary, so 1.0 puts it 1-3 cm late there (the tests' perfect maps; on the fast env's map the
    guard then moves more of the expert's own footholds: README, Benchmarks) [cells]."""
    trailing_reach_m: float = 0.35
    """Where the two feet of a pair end a set on different levels, the trailing one (the smaller
    x) must be at most this short of the first safe point of the leading one's level (its start
    + edge_margin_m): a step it can still take (< max_foot_step_m 0.40). Otherwise the trailing
    foot's desired x is pulled forward to that distance, else the leading foot is asked to stay,
    and the guard's search runs again (inf: off). On worlds/test.yaml up03 (0.2 m risers) the
    learned sets took RH a tread up while LH stayed 0.43 m short of that tread's safe part; four
    sets later no set moved it and the robot pitched over. The expert moves LH 0.10 m along the
    floor in the set that takes RH up [m]."""
    stuck_rise_shift_m: float = 0.02
    """When nothing above moves the robot (the guarded, planned and relaxed sets all progress
    < min_progress_m), the guard's search and then the expert's foothold rule run once more on the
    fitted staircase with every up-edge this much later, before the learned set is yielded (0:
    off). The fitted up-edges lie 0.4-2.2 cm before the true ones (test updown02 e0, 6 edges, with
    rise_offset_cells 0.5), and there the guard held the robot for ever: the expert's rule on the
    fitted staircase moved nothing, 2 cm later it moved the feet 11.7 cm. A foothold
    edge_margin_m (8 cm) from a shifted edge is still >= 6 cm from the true one [m]."""
    behind_m: float = 0.8
    """The fitted profile starts this far behind the hindmost foot [m]."""
    ahead_m: float = 1.2
    """... and ends this far ahead of the foremost foot [m]."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.edge_margin_m) and self.edge_margin_m >= 0.05):
            raise ValueError(f"edge_margin_m: must be >= 0.05 m (the foothold rule), got {self.edge_margin_m}")
        if not (np.isfinite(self.rise_offset_cells) and 0.0 <= self.rise_offset_cells <= 1.0):
            raise ValueError(f"rise_offset_cells: must be in [0, 1] cells, got {self.rise_offset_cells}")
        if not self.max_dip_rows >= 0:
            raise ValueError(f"max_dip_rows: must be >= 0, got {self.max_dip_rows}")
        if not self.min_tread_rows >= 1:
            raise ValueError(f"min_tread_rows: must be >= 1, got {self.min_tread_rows}")
        if not (np.isfinite(self.stuck_rise_shift_m) and 0.0 <= self.stuck_rise_shift_m <= 0.05):
            raise ValueError(f"stuck_rise_shift_m: must be in [0, 0.05] m, got {self.stuck_rise_shift_m}")
        if not self.trailing_reach_m > 0.0:
            raise ValueError(f"trailing_reach_m: must be > 0 (inf: off), got {self.trailing_reach_m}")
        for name in ("step_threshold_m", "max_foot_step_m", "half_band_m", "behind_m", "ahead_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {v}")


@dataclass(frozen=True)
class MapTread:
    """A level interval of the fitted staircase (the fields of sim_bridge's Tread that the expert
    reads)."""

    x_start: float
    x_end: float
    z: float


class MapTerrain:
    """A piecewise-constant staircase along x fitted to the robot's map (module doc): the
    TerrainGeometry interface the expert's replay reads (height_at, profile, step_edges_x, treads,
    final_flat, x_end, width). No side limit: width is 1 km (the map does not bound the course)."""

    width = 1000.0

    def __init__(self, breaks_x: np.ndarray, levels_z: np.ndarray, footable: np.ndarray | None = None):
        """breaks_x (K + 1,) increasing [m], levels_z (K,) [m]: z = levels_z[k] on
        breaks_x[k] <= x <= breaks_x[k + 1]; footable (K,) which levels are treads a foot may use
        (default all; the others, a riser face's smear, still shape the terrain)."""
        self._px = np.asarray(breaks_x, dtype=float)
        self._pz = np.asarray(levels_z, dtype=float)
        if self._px.ndim != 1 or self._px.size != self._pz.size + 1 or self._pz.size < 1:
            raise ValueError(f"MapTerrain: need K + 1 breakpoints for K >= 1 levels, got {self._px.size} and {self._pz.size}")
        if np.any(np.diff(self._px) <= 0.0) or not np.isfinite(self._pz).all():
            raise ValueError("MapTerrain: breakpoints must increase and every level be finite")
        use = np.ones(self._pz.size, dtype=bool) if footable is None else np.asarray(footable, dtype=bool)
        self._footable = use.copy()
        self.step_edges_x = self._px[1:-1].copy()
        self.treads = tuple(MapTread(float(a), float(b), float(z))
                            for a, b, z, ok in zip(self._px[:-1], self._px[1:], self._pz, use) if ok)
        if not self.treads:
            raise ValueError("MapTerrain: no level is a tread")
        self.x_end = float(self._px[-1])

    @classmethod
    def from_map(cls, map_elevation: np.ndarray, map_centre_xy, p_odom_feet: np.ndarray, resolution_m: float = 0.02,
                 config: StanceGuardConfig = StanceGuardConfig(), model: RobotModel = ANYMAL_B) -> "MapTerrain | None":
        """The staircase under and ahead of the feet (4, 3); None when the profile has fewer than
        two known rows or no tread."""
        feet = np.asarray(p_odom_feet, dtype=float)
        x0 = float(np.min(feet[:, 0])) - config.behind_m
        x1 = float(np.max(feet[:, 0])) + config.ahead_m
        x_rows, h = band_profile(map_elevation, map_centre_xy, x0, x1, float(np.mean(feet[:, 1])), config.half_band_m,
                                 feet, resolution_m, model.foot_radius_m)
        if int(np.isfinite(h).sum()) < 2:
            return None
        breaks, z, known = profile_levels(x_rows, h, config.step_threshold_m)
        breaks, z, known = merge_dips(breaks, z, known, config.max_dip_rows, config.step_threshold_m)
        if config.rise_offset_cells > 0.0 and z.size > 1:
            rise = np.concatenate([[False], z[1:] > z[:-1], [False]])
            # ... but a level of one row keeps its up-edge at the row's centre (the cut must stay
            # before the next one: a one-row level at 1 cell would have no width)
            nxt = np.concatenate([breaks[1:], [np.inf]])
            moved = np.minimum(breaks + config.rise_offset_cells * resolution_m, nxt - 0.5 * resolution_m)
            breaks = np.where(rise, moved, breaks)  # >= the break: every level is >= a row wide
        footable = known >= config.min_tread_rows
        # A level a stance foot stands on is a tread, however few of its rows the map knows: at the
        # start the map has not scanned the floor between the hind and front feet, so the floor's
        # only known rows are the two under the feet (worlds/test.yaml up03: no tread to step on,
        # every set of the first steps went out unguarded).
        contact = feet[:, 2] - model.foot_radius_m
        for k in range(z.size):
            on = (feet[:, 0] >= breaks[k]) & (feet[:, 0] < breaks[k + 1]) & (np.abs(contact - z[k]) <= config.step_threshold_m)
            footable[k] |= bool(on.any())
        if config.smear_high:
            # A short level between two others is a riser face's smear: the terrain there is one of
            # its neighbours, so the higher one is taken (the shank clearance errs safe).
            for k in np.nonzero(~footable)[0]:
                nb = [z[j] for j in (k - 1, k + 1) if 0 <= j < z.size]
                if len(nb) == 2:
                    z[k] = max(z[k], max(nb))
        if breaks[0] > x_rows[0] + 1e-9:
            # Before the first known row nothing is known (the floor the hind feet have left is
            # behind the scan line): the first level's height, no foothold (a hind foot 1.4 cm past
            # the first riser's edge on worlds/test.yaml updown08 in the fast env without this).
            breaks, z, footable = np.concatenate([[x_rows[0]], breaks]), np.concatenate([[z[0]], z]), np.concatenate([[False], footable])
        return cls(breaks, z, footable) if footable.any() else None

    def rises_shifted(self, dx_m: float) -> "MapTerrain":
        """The same staircase with every up-edge (a break to a higher level) dx_m later in x (a
        break that would pass its neighbour stays where it is)."""
        px = self._px.copy()
        rise = np.concatenate([[False], self._pz[1:] > self._pz[:-1], [False]])
        for k in np.nonzero(rise)[0]:
            if px[k] + dx_m < px[k + 1] - 1e-6:
                px[k] += dx_m
        return MapTerrain(px, self._pz, self._footable)

    @property
    def final_flat(self) -> MapTread:
        return self.treads[-1]

    def height_at(self, x, y):
        """z [m] at (x, y), vectorised; y is ignored; beyond the ends the end treads continue."""
        out = piecewise_top(self._px, self._pz, np.asarray(x, dtype=float) + 0.0 * np.asarray(y, dtype=float))
        return float(out) if np.ndim(out) == 0 else out

    def profile(self, xs):
        return self.height_at(xs, 0.0)


def guard_footholds(p_odom_targets: np.ndarray, p_odom_feet: np.ndarray, map_elevation: np.ndarray, map_centre_xy,
                    resolution_m: float = 0.02, config: StanceGuardConfig = StanceGuardConfig(),
                    known_margin_m: float = 0.01, expert: ExpertConfig = ExpertConfig(),
                    crawl: CrawlConfig = CrawlConfig(), model: RobotModel = ANYMAL_B,
                    stats: dict | None = None) -> np.ndarray:
    """Targets (4, 3) through the guard (module doc). A moved target's z is the fitted tread's
    height + foot radius + known_margin_m (TargetHeightConfig's: the map's noise stays inside the
    controller's window); a kept foot is the foot itself; a target that passed keeps its z.
    Unchanged when disabled or when the map row has too few known rows. stats, when given, counts
    each call's outcome: passed (every learned target as it was), moved (some moved or kept),
    planned (the expert's rule on the fitted staircase), relaxed (the search with the expert's
    stuck relaxation), shifted (a search on the staircase with its up-edges stuck_rise_shift_m
    later), yielded (the learned set sent as it is), unguarded (no staircase could be fitted)."""
    t = np.asarray(p_odom_targets, dtype=float).copy()
    feet = np.asarray(p_odom_feet, dtype=float)
    if not config.enabled or not np.isfinite(t).all():
        return t
    terrain = MapTerrain.from_map(map_elevation, map_centre_xy, feet, resolution_m, config, model)
    if terrain is None:
        _count(stats, "unguarded")
        return t
    planner = ExpertPlanner(terrain, replace(expert, edge_margin_m=config.edge_margin_m, max_foot_step_m=config.max_foot_step_m), model, crawl)
    g = planner.footholds_near(feet, t[:, :2], fallback=not config.no_search_fallback)
    if np.isfinite(config.trailing_reach_m):
        g = _keep_trailing_in_reach(planner, terrain, feet, t[:, :2], g, config)

    def progress(p: np.ndarray) -> float:
        return float(np.mean(p[:, 0] - feet[:, 0]))

    how = "guarded"
    if progress(g) < expert.min_progress_m:
        # The learned set cannot go on (every passing variant moves the feet's centroid < 2 cm):
        # the expert's own foothold rule on the fitted staircase, then its stuck relaxation.
        yaw = _heading(feet)
        for relaxed in (False, True) if config.plan_when_stuck else ():
            alt = planner.next_set(feet, yaw, relaxed)
            if progress(alt) >= expert.min_progress_m:
                g, how = alt, "planned"
                break
        else:
            # The expert's stuck relaxation (smaller reach margins and shank clearance) around the
            # learned targets, before the learned set itself.
            alt = g
            if config.relax_when_stuck:
                relaxed = ExpertPlanner(terrain, replace(planner.config.relaxed(), pair_split_cost_m=planner.config.pair_split_cost_m),
                                        model, crawl)
                alt = relaxed.footholds_near(feet, t[:, :2], fallback=not config.no_search_fallback)
            late = None
            if progress(alt) < expert.min_progress_m and config.stuck_rise_shift_m > 0.0:
                late = _shifted_set(terrain.rises_shifted(config.stuck_rise_shift_m), planner.config, model, crawl,
                                    feet, t, config, lambda p: progress(p) >= expert.min_progress_m)
            if progress(alt) >= expert.min_progress_m:
                g, how = alt, "relaxed"
            elif late is not None:
                g, how = late, "shifted"
            elif (config.yield_when_stuck and progress(t) >= expert.min_progress_m
                  and (not config.yield_needs_stance_rules or _stance_rules_ok(t, expert))):
                _count(stats, "yielded")
                return t
    out = t.copy()
    moved = False
    for leg in range(4):
        if np.allclose(g[leg], feet[leg]):
            out[leg] = feet[leg]  # kept
            moved |= not np.allclose(t[leg], feet[leg], atol=0.005)
        elif abs(g[leg, 0] - t[leg, 0]) <= 0.005 + 1e-9 and abs(g[leg, 1] - t[leg, 1]) <= 1e-9:
            continue  # passed: the learned target (the grid is 1 cm)
        else:
            out[leg] = g[leg]
            out[leg, 2] += known_margin_m
            moved = True
    _count(stats, how if how in ("planned", "relaxed", "shifted") else ("moved" if moved else "passed"))
    return out


def _shifted_set(terrain: MapTerrain, expert: ExpertConfig, model: RobotModel, crawl: CrawlConfig, feet: np.ndarray,
                 targets: np.ndarray, config: StanceGuardConfig, progresses) -> np.ndarray | None:
    """On `terrain` (the fitted staircase, its up-edges later: stuck_rise_shift_m), the guard's
    search around the learned targets, else the expert's foothold rule: the first set that
    progresses, or None."""
    planner = ExpertPlanner(terrain, expert, model, crawl)
    g = planner.footholds_near(feet, targets[:, :2], fallback=not config.no_search_fallback)
    if progresses(g):
        return g
    g = planner.next_set(feet, _heading(feet))
    return g if progresses(g) else None


def _trailing_gaps(terrain: MapTerrain, stance: np.ndarray, config: StanceGuardConfig) -> list[tuple[int, int, float]]:
    """[(trailing leg, leading leg, x it must reach)] for each pair (LF-RF, LH-RH) whose feet
    stand on different levels (> TREAD_CHANGE_M apart) with the trailing foot more than
    trailing_reach_m short of the first safe point of the leading foot's tread."""
    out = []
    for a, b in ((2, 3), (0, 1)):
        if abs(stance[a, 2] - stance[b, 2]) <= TREAD_CHANGE_M:
            continue
        trail, lead = (a, b) if stance[a, 0] < stance[b, 0] else (b, a)
        x_lead = float(stance[lead, 0])
        tread = next((tr for tr in terrain.treads if tr.x_start <= x_lead <= tr.x_end), None)
        if tread is None:
            continue
        need = tread.x_start + config.edge_margin_m
        if need - float(stance[trail, 0]) > config.trailing_reach_m + 1e-9:
            out.append((trail, lead, need))
    return out


def _keep_trailing_in_reach(planner: ExpertPlanner, terrain: MapTerrain, feet: np.ndarray, desired: np.ndarray,
                            g: np.ndarray, config: StanceGuardConfig) -> np.ndarray:
    """g, or the guard's search rerun with the trailing foot of a pair pulled forward (then with
    the leading foot kept) when g leaves the trailing foot out of reach of its partner's tread
    (StanceGuardConfig.trailing_reach_m); g when neither rerun mends it."""
    gaps = _trailing_gaps(terrain, g, config)
    if not gaps:
        return g
    pull = np.array(desired, dtype=float)
    for trail, _, need in gaps:
        pull[trail, 0] = max(pull[trail, 0], need - config.trailing_reach_m)
    alt = planner.footholds_near(feet, pull, fallback=not config.no_search_fallback)
    if len(_trailing_gaps(terrain, alt, config)) < len(gaps):
        return alt
    base = _trailing_gaps(terrain, feet, config)
    keep = np.array(desired, dtype=float)
    for trail, lead, _ in gaps:
        if not any(t == trail for t, _, _ in base):  # the set opened this gap: the leading foot stays
            keep[lead] = feet[lead, :2]
    if np.array_equal(keep, desired):
        return g  # every gap was there before the set: the same search again would give g
    alt = planner.footholds_near(feet, keep, fallback=not config.no_search_fallback)
    return alt if len(_trailing_gaps(terrain, alt, config)) < len(gaps) else g


def _stance_rules_ok(targets: np.ndarray, expert: ExpertConfig) -> bool:
    """The expert's stance rules on targets (4, 3) by their own heights (StanceGuardConfig
    .yield_needs_stance_rules)."""
    z = targets[:, 2]
    if abs(z[0] - z[1]) > expert.max_pair_rise_m + 1e-9 or abs(z[2] - z[3]) > expert.max_pair_rise_m + 1e-9:
        return False
    if abs((z[0] - z[1]) + (z[2] - z[3])) > expert.max_pair_rise_m + 1e-9:
        return False  # both pairs a riser apart toward the same side: the base rolls over
    return bool(np.max(z[:2]) - np.min(z[2:]) <= expert.max_front_over_hind_m + 1e-9)


def _heading(feet: np.ndarray) -> float:
    """Yaw [rad] of the line from the hind pair's midpoint to the front pair's."""
    d = 0.5 * (feet[0] + feet[1]) - 0.5 * (feet[2] + feet[3])
    return float(np.arctan2(d[1], d[0]))


def _count(stats: dict | None, key: str) -> None:
    if stats is not None:
        stats[key] = stats.get(key, 0) + 1
