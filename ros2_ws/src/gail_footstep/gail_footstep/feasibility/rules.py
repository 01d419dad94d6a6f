"""The stance rules of the crawl and the safe footholds of a terrain.

A candidate foothold x for leg `leg`, with the other feet standing at `stance` (4, 3), is allowed
when (rules_mask, step_range):
- it lies within [x - back_step_m, x + max_foot_step_m] of the foot's current x;
- a front foot stays within 2 half_x + max_span_slack_m ahead of its own side's hind foot and at
  least min_same_side_gap_m ahead of it; a hind foot stays min_same_side_gap_m behind its side's
  front foot, and min_same_side_gap_climb_m behind it when it ends more than TREAD_CHANGE_M below
  it (a climb: its shank would meet the riser the front foot stands above);
- the two feet of a pair (LF-RF, LH-RH) end at most max_pair_rise_m apart in height (one riser);
- a front foot that climbs ends at most max_front_over_hind_m above the lower hind foot, and at
  most max_front_treads_over_hind treads above the lower hind foot's tread (the stance must still
  let that hind foot follow: on low risers three treads stay under the height limit);
- it is on a tread, at least edge_margin_m from every step edge (safe_intervals).
Units: metres; frame `odom`; leg order LF RF LH RH; footholds are foot-sphere centres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TREAD_CHANGE_M = 0.05
"""Two foot heights further apart than this are on different treads (the suites' risers are
>= 0.10 m; jitter and the soft feet's sink stay well below it) [m]."""


@dataclass(frozen=True)
class FeasibilityConfig:
    """The feasibility rules of one set of steps (module doc; CrawlReplay for the last three)."""

    edge_margin_m: float = 0.075
    """Least distance of a foot centre from any step edge or course end (the foot sphere, r =
    3.1 cm, clear of the riser and the nosing with room for slip) [m]."""
    max_foot_step_m: float = 0.44
    """A foot moves at most this far forward in one step (the controller shortens beyond 0.45 m).
    A hind foot that stops about 0.3 m before a riser (its shank would meet the nosing any closer)
    needs this much to reach the next tread's safe part [m]."""
    back_step_m: float = 0.04
    """A foot may be placed at most this far behind its current x [m]."""
    max_span_slack_m: float = 0.03
    """A front foot may be at most 2 half-span + this ahead of its side's hind foot (a wider span
    lets the front pair run a tread ahead on steep short-tread flights, and the support triangle
    for the lagging hind leg then pulls the base out of reach) [m]."""
    min_same_side_gap_m: float = 0.20
    """A hind foot stays at least this far (x) behind its own side's front foot: closer, a hind
    foot swinging down from a landing ends out of its own reach; the simulator has no
    self-collision between the legs [m]."""
    min_same_side_gap_climb_m: float = 0.30
    """The same gap for a hind foothold more than TREAD_CHANGE_M below its side's front foot (a
    climb): closer, the hind shank meets the riser under the front foot [m]."""
    max_pair_rise_m: float = 0.23
    """Most height difference between the two feet of a pair (one riser of <= 0.20 m plus
    jitter) [m]."""
    max_front_over_hind_m: float = 0.45
    """A front foothold that climbs (more than TREAD_CHANGE_M above its foot) is at most this above
    the lower hind foot (inf: off): three risers above a hind foot that has not climbed leave that
    foot a step it cannot take. Two risers of the steepest stairs (0.40 m) stay below it [m]."""
    max_front_treads_over_hind: int = 2
    """A front foothold that climbs ends at most this many treads above the tread of the lower hind
    foot (0: off). Three risers of 0.15 m (0.45 m) pass max_front_over_hind_m, and a hind foot left
    on the floor below them cannot follow: its step's base shift takes the other legs out of reach
    [treads]."""
    min_shank_clearance_m: float = 0.03
    """The swinging leg's shank must clear the terrain by this much at its pre-swing base pose
    (CrawlReplay) [m]."""
    reach_margin_down_m: float = 0.02
    """The replay needs every foot reachable this much below its point (the controller's stance
    search presses a foot down, and it searches below a target for the touchdown) [m]."""
    reach_margin_out_m: float = 0.015
    """The replay needs every foot reachable this much farther from the base in x (the controller
    re-fits the base pose to the measured feet) [m]."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.edge_margin_m) and self.edge_margin_m >= 0.05):
            raise ValueError(f"edge_margin_m: must be >= 0.05 m (the foothold rule), got {self.edge_margin_m}")
        if not self.max_foot_step_m > 0.0:
            raise ValueError(f"max_foot_step_m: must be > 0, got {self.max_foot_step_m}")
        for name in ("back_step_m", "max_span_slack_m", "min_same_side_gap_m", "min_same_side_gap_climb_m",
                     "max_pair_rise_m", "reach_margin_down_m", "reach_margin_out_m"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.max_front_over_hind_m > 0.0:
            raise ValueError(f"max_front_over_hind_m: must be > 0 (inf: off), got {self.max_front_over_hind_m}")
        if int(self.max_front_treads_over_hind) < 0:
            raise ValueError(
                f"max_front_treads_over_hind: must be >= 0 (0: off), got {self.max_front_treads_over_hind}"
            )


def step_range(stance: np.ndarray, leg: int, half_x: float, cfg: FeasibilityConfig) -> tuple[float, float]:
    """[lo, hi] of the x a foothold of `leg` may take from `stance` (4, 3): the step length and the
    same-side span and gap (module doc); half_x is the stance's half length [m]."""
    x_cur = float(stance[leg, 0])
    lo, hi = x_cur - cfg.back_step_m, x_cur + cfg.max_foot_step_m
    if leg < 2:  # front: LF pairs with LH (2), RF with RH (3)
        hi = min(hi, float(stance[leg + 2, 0]) + 2.0 * half_x + cfg.max_span_slack_m)
        # ... and stays min_same_side_gap_m ahead of it: the hind foot swings first in the crawl,
        # so a front foot stepping back after it would close the gap the hind rule kept.
        lo = max(lo, float(stance[leg + 2, 0]) + cfg.min_same_side_gap_m)
    else:  # hind: stays min_same_side_gap_m behind its side's front foot (knees, shins)
        hi = min(hi, float(stance[leg - 2, 0]) - cfg.min_same_side_gap_m)
    return lo, hi


def tread_index(terrain, xs: np.ndarray) -> np.ndarray:
    """The index of the tread of `terrain` (treads, in x order) each x lies on or after (K,)."""
    starts = np.array([tr.x_start for tr in terrain.treads], dtype=float)
    return np.searchsorted(starts, np.asarray(xs, dtype=float), side="right") - 1


def rules_mask(stance: np.ndarray, leg: int, xs: np.ndarray, z_c: np.ndarray, cfg: FeasibilityConfig,
               terrain=None) -> np.ndarray:
    """Which candidates (xs (K,), foot-centre heights z_c (K,)) of `leg` keep the pair rise, the
    front-over-hind and the climb gap rules against `stance` (4, 3) (module doc); the tread count
    of front over hind needs the terrain (its treads), else it is not checked."""
    xs, z_c = np.asarray(xs, dtype=float), np.asarray(z_c, dtype=float)
    ok = np.abs(z_c - stance[leg ^ 1, 2]) <= cfg.max_pair_rise_m
    if leg < 2:
        climbs = z_c > float(stance[leg, 2]) + TREAD_CHANGE_M
        low = int(np.argmin(stance[2:, 2])) + 2  # the lower hind foot
        if np.isfinite(cfg.max_front_over_hind_m):
            ok &= ~climbs | (z_c - float(stance[low, 2]) <= cfg.max_front_over_hind_m)
        if cfg.max_front_treads_over_hind > 0 and terrain is not None:
            above = tread_index(terrain, xs) - int(tread_index(terrain, np.array([stance[low, 0]]))[0])
            ok &= ~climbs | (above <= cfg.max_front_treads_over_hind)
    if leg >= 2 and cfg.min_same_side_gap_climb_m > cfg.min_same_side_gap_m:
        front = stance[leg - 2]
        below = z_c < front[2] - TREAD_CHANGE_M
        ok &= ~below | (xs <= float(front[0]) - cfg.min_same_side_gap_climb_m)
    return ok


def safe_intervals(terrain, margin_m: float) -> np.ndarray:
    """(K, 2) x intervals on the treads of `terrain` (treads, step_edges_x, x_end) at least
    margin_m from every step edge and from the course ends (x = 0 and x_end), sorted; treads
    shorter than 2 margin give none."""
    edges = np.concatenate([np.asarray(terrain.step_edges_x, dtype=float), [0.0, float(terrain.x_end)]])
    out = []
    for tr in terrain.treads:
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
    return np.array(sorted(out)) if out else np.zeros((0, 2))


def in_intervals(xs: np.ndarray, intervals: np.ndarray) -> np.ndarray:
    """Which xs lie in the union of the intervals (K, 2)."""
    xs = np.asarray(xs, dtype=float)
    ok = np.zeros(xs.shape, dtype=bool)
    for a, b in intervals:
        ok |= (xs >= a) & (xs <= b)
    return ok
