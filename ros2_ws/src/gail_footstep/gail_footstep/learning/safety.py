"""The safety layer between a learned footstep policy and the controller: a verifier that only vetoes.

The policy proposes; the layer never does. Per set of steps it gets the policy's proposals (its
most likely set first, then sets sampled from its action distribution, ranked by the policy's own
log-likelihood; learning.policy.FootstepPolicy) and, with mode "verifier":

1. fits a staircase to the robot's own map (feasibility.MapTerrain); when none can be fitted (too
   few known rows) the most likely set goes out unverified;
2. checks each proposal in likelihood order with verify_set: per leg in crawl order, a moving foot
   must keep the step range and the stance rules (feasibility.rules), lie on a fitted tread at
   least edge_margin_m from a mapped edge, and pass the crawl replay (feasibility.CrawlReplay:
   reach and shank clearance at the controller's pre-swing and after-step poses) on the fitted
   staircase;
3. sends the first proposal that passes ("passed" when it is the most likely one, "chosen" when a
   later one), or, when none does, holds every foot ("held": the controller executes an empty set
   and the policy is asked again, from a new map and new samples). After max_holds holds in a row
   only the most likely set is checked until one passes: a hold is asked again at once (the
   controller has nothing to execute), and resampling at the control rate would turn the layer
   into a random search of its own.

Mode "none" sends the most likely set as it is. Every outcome is counted (SafetyStats), with how
many footholds the layer changed against the most likely set and how far, so that an evaluation
says how much of the walk the policy chose. Everything reads the robot's map, feet and model;
nothing here imports the scripted expert.
Units: metres; frame `odom`; leg order LF RF LH RH; targets are foot-sphere centres (4, 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gail_footstep.feasibility import (
    CrawlReplay, FeasibilityConfig, MapTerrain, MapTerrainConfig, in_intervals, rules_mask, safe_intervals, step_range,
)
from gail_footstep.gait.crawl import CrawlConfig
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, RobotModel

SAFETY_MODES = ("none", "verifier")
"""none: the policy's most likely set as it is; verifier: the veto-only verifier (module doc)."""

OUTCOMES = ("passed", "chosen", "held", "unverified", "unchecked")
"""What the layer did with one set: the most likely set passed, a later proposal was chosen,
every foot was held, no staircase could be fitted (the most likely set sent), or mode none."""


@dataclass(frozen=True)
class VerifierConfig:
    """The verifier's parameters (module doc)."""

    samples: int = 16
    """Sets drawn from the policy's distribution besides its most likely one (duplicates dropped);
    the verifier never looks at more than these [-]."""
    edge_margin_m: float = 0.08
    """Least distance of a verified foothold from a mapped edge: the planner's 0.075 m from true
    edges plus about half a cell for the map's edge location [m]."""
    rules: FeasibilityConfig = field(default_factory=FeasibilityConfig)
    """The stance rules and the crawl replay's margins (its edge_margin_m is replaced by the one
    above) [-]."""
    terrain: MapTerrainConfig = field(default_factory=MapTerrainConfig)
    """How the staircase is fitted to the map [-]."""
    same_foot_m: float = 0.005
    """A target within this of its foot keeps the foot; a sent foothold this close to the most
    likely one is unchanged [m]."""
    max_holds: int = 5
    """Holds in a row after which the layer stops sampling: only the most likely set is checked
    until one passes (module doc) [-]."""

    def __post_init__(self) -> None:
        if int(self.samples) < 0:
            raise ValueError(f"samples: must be >= 0, got {self.samples}")
        if int(self.max_holds) < 1:
            raise ValueError(f"max_holds: must be >= 1, got {self.max_holds}")
        if not (np.isfinite(self.edge_margin_m) and self.edge_margin_m >= 0.05):
            raise ValueError(f"edge_margin_m: must be >= 0.05 m, got {self.edge_margin_m}")
        if not self.same_foot_m > 0.0:
            raise ValueError(f"same_foot_m: must be > 0, got {self.same_foot_m}")


@dataclass(frozen=True)
class SetCheck:
    """verify_set's answer: ok, and for a refused set the first leg that failed and why."""

    ok: bool
    leg: int = -1
    reason: str = ""


def verify_set(targets: np.ndarray, p_odom_feet: np.ndarray, terrain, rules: FeasibilityConfig,
               replay: CrawlReplay, intervals: np.ndarray, crawl: CrawlConfig = CrawlConfig(),
               model: RobotModel = ANYMAL_B, same_foot_m: float = 0.005) -> SetCheck:
    """Check one set (module doc, step 2) on `terrain` (height_at), whose safe intervals are
    `intervals` (feasibility.safe_intervals). A moving foot is replayed at the terrain's height
    under it (the controller finds the contact); a target within same_foot_m of its foot stays."""
    t = np.asarray(targets, dtype=float)
    stance = np.asarray(p_odom_feet, dtype=float).copy()
    nom = nominal_foot_positions(model)
    half_x = 0.5 * float(np.max(nom[:, 0]) - np.min(nom[:, 0]))
    for leg in crawl.order:
        if np.all(np.abs(t[leg] - stance[leg]) <= same_foot_m):
            continue
        x, y = float(t[leg, 0]), float(t[leg, 1])
        if not np.isfinite(t[leg]).all():
            return SetCheck(False, leg, "not finite")
        lo, hi = step_range(stance, leg, half_x, rules)
        if not lo - 1e-9 <= x <= hi + 1e-9:
            return SetCheck(False, leg, f"step range: x {x:.3f} outside [{lo:.3f}, {hi:.3f}]")
        if not in_intervals(np.array([x]), intervals)[0]:
            return SetCheck(False, leg, f"edge: x {x:.3f} off a tread or within {rules.edge_margin_m:.3f} m of an edge")
        cand = np.array([x, y, float(terrain.height_at(x, y)) + model.foot_radius_m])
        if not rules_mask(stance, leg, np.array([x]), np.array([cand[2]]), rules, terrain)[0]:
            return SetCheck(False, leg, "stance rules (pair rise, front over hind or climb gap)")
        passed, score = replay.step(stance, leg, cand)
        if not passed:
            return SetCheck(False, leg, f"crawl replay: reach or shank clearance ({score:.3f} m)")
        stance[leg] = cand
    return SetCheck(True)


class SafetyStats:
    """Counts over an episode: sets per outcome, footholds, footholds the layer changed against the
    most likely set, and each change's distance [m]."""

    def __init__(self):
        self.sets = {k: 0 for k in OUTCOMES}
        self.footholds = 0
        self.changed = 0
        self.moves_m: list[float] = []

    def add(self, outcome: str, proposed: np.ndarray, sent: np.ndarray, same_foot_m: float) -> None:
        self.sets[outcome] += 1
        d = np.linalg.norm(np.asarray(sent, dtype=float) - np.asarray(proposed, dtype=float), axis=1)
        self.footholds += int(d.size)
        moved = d > same_foot_m
        self.changed += int(moved.sum())
        self.moves_m.extend(float(v) for v in d[moved])

    def to_dict(self) -> dict:
        """{"sets": {outcome: n}, "footholds", "footholds_changed", "changed_fraction",
        "move_median_m", "moves_m"} (JSON-ready)."""
        return {"sets": dict(self.sets), "footholds": self.footholds, "footholds_changed": self.changed,
                "changed_fraction": self.changed / self.footholds if self.footholds else 0.0,
                "move_median_m": float(np.median(self.moves_m)) if self.moves_m else 0.0,
                "moves_m": [round(m, 4) for m in self.moves_m]}


class SafetyLayer:
    """choose(proposals, feet, map, centre) -> targets (module doc)."""

    def __init__(self, mode: str = "verifier", config: VerifierConfig = VerifierConfig(), model: RobotModel = ANYMAL_B,
                 crawl: CrawlConfig = CrawlConfig()):
        if mode not in SAFETY_MODES:
            raise ValueError(f"safety: must be one of {SAFETY_MODES}, got {mode!r}")
        from dataclasses import replace

        self.mode, self.config, self.model, self.crawl = mode, config, model, crawl
        self.rules = replace(config.rules, edge_margin_m=config.edge_margin_m)
        self.stats = SafetyStats()
        self.holds = 0
        """Holds in a row (VerifierConfig.max_holds)."""
        self.last: SetCheck | None = None
        """The check of the most likely set in the last choose() (None: not checked)."""

    def reset(self) -> None:
        """A new episode: counts cleared."""
        self.stats, self.holds, self.last = SafetyStats(), 0, None

    @property
    def samples(self) -> int:
        """How many sampled sets the layer wants besides the most likely one now."""
        if self.mode != "verifier" or self.holds >= self.config.max_holds:
            return 0
        return int(self.config.samples)

    def choose(self, proposals: list[np.ndarray], p_odom_feet: np.ndarray, map_elevation: np.ndarray,
               map_centre_xy, resolution_m: float = 0.02) -> tuple[np.ndarray, str]:
        """(targets (4, 3), outcome) for proposals (most likely first, each (4, 3))."""
        feet = np.asarray(p_odom_feet, dtype=float)
        first = np.asarray(proposals[0], dtype=float)
        self.last = None
        if self.mode == "none":
            return self._done("unchecked", first, first)
        terrain = MapTerrain.from_map(map_elevation, map_centre_xy, feet, resolution_m, self.config.terrain, self.model)
        if terrain is None:
            return self._done("unverified", first, first)
        replay = CrawlReplay(terrain, self.rules, self.model, self.crawl)
        intervals = safe_intervals(terrain, self.rules.edge_margin_m)
        for i, p in enumerate(proposals):
            check = verify_set(p, feet, terrain, self.rules, replay, intervals, self.crawl, self.model,
                               self.config.same_foot_m)
            if i == 0:
                self.last = check
            if check.ok:
                return self._done("passed" if i == 0 else "chosen", first, np.asarray(p, dtype=float))
        return self._done("held", first, feet.copy())

    def _done(self, outcome: str, first: np.ndarray, sent: np.ndarray) -> tuple[np.ndarray, str]:
        self.stats.add(outcome, first, sent, self.config.same_foot_m)
        self.holds = self.holds + 1 if outcome == "held" else 0
        return sent, outcome
