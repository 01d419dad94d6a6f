"""A person's footstep planning, one set at a time (core: numpy only; teach_node is its ROS adapter).

The person picks each leg's next foothold x (or keeps the foot); the target is decoded the way a
learned policy's action is (learning.footholds.decode_action: y by the crawl's steering rule, z
from the robot's own map), so that a person's demonstration is the same kind of action as the
expert's and the policy's: dx per leg, z from the map.

Every pick is checked before anything is sent, by the safety verifier of learning.safety
(verify_set on the staircase fitted to the robot's map: step range, edge distance, stance rules,
the crawl replay's reach and shank clearance). A candidate for leg L is checked in the set made of
the picks of the legs before L in crawl order, L's candidate, and the later legs kept: the
verifier walks the crawl order, so that is the stance L's swing starts from. A set the verifier
refuses is not sent; where no staircase can be fitted (too little of the map known) a set is
"unverified" and may be sent, marked so.

Arrays: feet / targets (4, 3) foot-sphere centres in `odom`, leg order LF RF LH RH, metres; the
map (n, n) rows along x and columns along y, NaN = unknown.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field, replace

import numpy as np

from gail_footstep.feasibility import CrawlReplay, MapTerrain, safe_intervals
from gail_footstep.feasibility.map_profile import map_row_profile
from gail_footstep.gait.crawl import CrawlConfig
from gail_footstep.gait.steering import SteeringConfig
from gail_footstep.learning.footholds import KEEP_DX_M, TargetHeightConfig, decode_action
from gail_footstep.learning.safety import SetCheck, VerifierConfig, verify_set
from sim_bridge.robot.model import ANYMAL_B, LEG_NAMES, RobotModel

UNKNOWN_MM = -32768
"""The int16 of an unknown map cell in view()'s map grid."""


@dataclass(frozen=True)
class TeachConfig:
    """What the teaching page offers and how its picks are checked."""

    strip_behind_m: float = 0.10
    """The candidate strip of a leg starts this far behind its foot [m]."""
    strip_ahead_m: float = 0.45
    """... and ends this far ahead of it (the step range's reach) [m]."""
    strip_step_m: float = 0.02
    """Spacing of the strip's candidates, each checked by the verifier (a crawl replay, ~6 ms) [m]."""
    check_refresh_s: float = 3.0
    """While the feet stand, the picks are checked on the map of the first check in this stance,
    replaced by a newer one once it is this much newer: a standing robot's map changes little, and
    a new map means the strips are checked anew [s of sim time]."""
    profile_behind_m: float = 0.8
    """The side profile starts this far behind the rearmost foot [m]."""
    profile_ahead_m: float = 1.6
    """... and ends this far ahead of the foremost one [m]."""
    verifier: VerifierConfig = field(default_factory=VerifierConfig)
    """The safety verifier's parameters (learning.safety): the same checks as the learned policy's."""
    steering: SteeringConfig = field(default_factory=SteeringConfig)
    """The crawl's steering rule that sets each target's y."""
    height: TargetHeightConfig = field(default_factory=TargetHeightConfig)
    """How a target's z is taken from the map."""

    def __post_init__(self) -> None:
        for name in ("strip_behind_m", "strip_ahead_m", "profile_behind_m", "profile_ahead_m"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name}: must be >= 0 m, got {getattr(self, name)}")
        if not self.check_refresh_s >= 0.0:
            raise ValueError(f"check_refresh_s: must be >= 0 s, got {self.check_refresh_s}")
        if not 0.002 <= self.strip_step_m <= 0.1:
            raise ValueError(f"strip_step_m: must be in [0.002, 0.1] m, got {self.strip_step_m}")


@dataclass
class Candidate:
    """A leg's pick and the verifier's word on it: status "ok", "refused" (reason says why),
    "unverified" (no staircase fitted) or "keep"."""

    x: float
    status: str
    reason: str = ""

    def to_dict(self) -> dict:
        return {"x": round(float(self.x), 4), "status": self.status, "reason": self.reason}


class TeachSession:
    """The state of one teaching episode: the robot's latest map, feet and controller status, the
    picks of the set being composed and the sets sent. Not thread-safe: the node holds a lock."""

    def __init__(self, config: TeachConfig = TeachConfig(), model: RobotModel = ANYMAL_B,
                 crawl: CrawlConfig = CrawlConfig()):
        self.config, self.model, self.crawl = config, model, crawl
        self.rules = replace(config.verifier.rules, edge_margin_m=config.verifier.edge_margin_m)
        self.map: tuple[np.ndarray, tuple[float, float], float, float] | None = None
        """(elevation (n, n), centre (x, y), stamp [s], resolution [m])."""
        self.feet: np.ndarray | None = None
        self.p_base: np.ndarray | None = None
        self.yaw = 0.0
        self.t = 0.0
        self.ready = self.busy = False
        self.completed_sets = 0
        self.last_completed_set = -1
        """The controller's index of the last set it completed (-1: none)."""
        self.undone: list[int] = []
        """Set indices the person took back (undo_set): their pairs leave the dataset."""
        self.picks: dict[int, float] = {}
        """leg -> picked x [m] of the set being composed (a leg not in it keeps its foot)."""
        self.pick_order: list[int] = []
        self.sent: list[dict] = []
        """Every set sent: {"t", "feet", "targets", "picks", "check"}."""
        self.touchdowns: list[dict] = []
        """The controller's touchdown events: {"leg", "x", "y", "z", "t"} in odom."""
        self.waiting_since_sent = False
        """A set was sent and the controller has not yet reported it started or completed."""
        self.plans_refused = 0
        self.controller_refusals = 0
        """Sets the controller refused since the session began (its plans_refused count)."""
        self.version = 0
        """Incremented at every change the page should redraw."""
        self._frame = None  # (terrain, replay, intervals) for the current map and feet
        self._frame_key = None
        self._check_map = None
        self._strips: dict = {}  # strip() by (leg, map stamp, feet, the picks before the leg)

    # ------------------------------------------------------------------ inputs
    def update_map(self, elevation: np.ndarray, centre_xy, stamp_s: float, resolution_m: float) -> None:
        self.map = (np.asarray(elevation, dtype=float), (float(centre_xy[0]), float(centre_xy[1])), float(stamp_s),
                    float(resolution_m))
        self.version += 1

    def update_robot(self, p_base: np.ndarray, yaw_rad: float, p_odom_feet: np.ndarray) -> None:
        """The base position, yaw and feet now. While the controller is idle the feet stand, so the
        set being composed keeps the feet of the moment it went idle (update_status)."""
        self.p_base, self.yaw = np.asarray(p_base, dtype=float), float(yaw_rad)
        if self.feet is None or self.busy or not self.ready:
            self.feet = np.asarray(p_odom_feet, dtype=float).copy()

    def update_status(self, status: dict, p_odom_feet: np.ndarray | None = None) -> None:
        """A /gait_status of swing_controller_node: ready, busy, completed_sets, events (touchdowns).
        A field of the wrong type raises TypeError or ValueError before anything changes."""
        t = float(status.get("t", self.t))
        completed = int(status.get("completed_sets", self.completed_sets))
        last = int(status.get("last_completed_set", self.last_completed_set))
        refused = int(status.get("plans_refused", self.plans_refused))
        touchdowns = []
        for ev in status.get("events", ()):
            if isinstance(ev, dict) and ev.get("event") == "touchdown" and ev.get("leg") in LEG_NAMES:
                p = [float(v) for v in ev.get("p_world_foot", ())]
                if len(p) == 3:
                    touchdowns.append({"leg": ev["leg"], "x": p[0], "y": p[1], "z": p[2], "t": float(ev.get("t", t))})
        was_idle, was = self.ready and not self.busy, (self.ready, self.busy)
        self.t = t
        self.ready, self.busy = bool(status.get("ready")), bool(status.get("busy"))
        if touchdowns or was != (self.ready, self.busy) or completed != self.completed_sets:
            self.version += 1  # the page redraws the feet, the touchdowns and the controller's state
        self.last_completed_set = last
        self.touchdowns.extend(touchdowns)
        if self.busy or completed != self.completed_sets or refused > self.plans_refused:
            self.waiting_since_sent = False
        if refused > self.plans_refused:
            self.controller_refusals += refused - self.plans_refused
        self.plans_refused = refused
        self.completed_sets = completed
        if self.ready and not self.busy and not was_idle:
            if p_odom_feet is not None:
                self.feet = np.asarray(p_odom_feet, dtype=float).copy()
            self._frame_key = self._check_map = None  # new stance: the checks are redone on the newest map
            self.version += 1

    @property
    def idle(self) -> bool:
        """The controller waits for a set and none is on its way."""
        return self.ready and not self.busy and not self.waiting_since_sent

    # ------------------------------------------------------------------ picks
    def pick(self, leg: int, x: float) -> Candidate:
        """Leg `leg`'s next foothold at x [m] in odom (a pick within KEEP_DX_M of the foot keeps it)."""
        self._check_leg(leg)
        if not np.isfinite(x):
            raise ValueError(f"x: must be finite, got {x}")
        if self.feet is not None and abs(float(x) - float(self.feet[leg, 0])) < KEEP_DX_M:
            return self.keep(leg)
        self.picks[leg] = float(x)
        self._touch(leg)
        return self.candidate(leg, float(x))

    def keep(self, leg: int) -> Candidate:
        self._check_leg(leg)
        self.picks.pop(leg, None)
        self._touch(leg)
        return Candidate(float(self.feet[leg, 0]) if self.feet is not None else np.nan, "keep")

    def undo(self) -> int | None:
        """Takes the last pick or keep back (that leg keeps its foot); returns the leg, or None."""
        if not self.pick_order:
            return None
        leg = self.pick_order.pop()
        self.picks.pop(leg, None)
        self.version += 1
        return leg

    def undo_set(self) -> tuple[int | None, str]:
        """Takes the last completed set back as a demonstration (the robot stays where it stepped;
        the set's pair leaves the dataset): (its index, "") or (None, why not)."""
        if not self.idle:
            return None, "the controller is still executing a set"
        j = self.last_completed_set
        if j < 0:
            return None, "no set completed yet"
        if j in self.undone:
            return None, f"set {j} is already taken back"
        self.undone.append(j)
        self.version += 1
        return j, ""

    def clear(self) -> None:
        self.picks.clear()
        self.pick_order.clear()
        self.version += 1

    def _touch(self, leg: int) -> None:
        if leg in self.pick_order:
            self.pick_order.remove(leg)
        self.pick_order.append(leg)
        self.version += 1

    @staticmethod
    def _check_leg(leg: int) -> None:
        if not (isinstance(leg, (int, np.integer)) and 0 <= int(leg) < len(LEG_NAMES)):
            raise ValueError(f"leg: must be 0-3 ({', '.join(LEG_NAMES)}), got {leg!r}")

    # ------------------------------------------------------------------ targets and checks
    def targets(self, picks: dict[int, float] | None = None) -> np.ndarray:
        """(4, 3) the targets of `picks` (default: the set being composed), decoded as an action."""
        if self.feet is None or self.map is None:
            raise ValueError("no feet or map yet")
        picks = self.picks if picks is None else picks
        action = np.zeros((4, 2))
        for leg, x in picks.items():
            action[leg, 0] = x - self.feet[leg, 0]
        elevation, centre, _stamp, res = self.checked_map()
        return decode_action(action.reshape(8), self.feet, self.yaw, elevation, centre, res, self.config.height,
                             self.config.steering, self.model)

    def checked_map(self):
        """The map the picks are decoded and checked on (TeachConfig.check_refresh_s)."""
        if self.map is None:
            return None
        if self._check_map is None or self.map[2] - self._check_map[2] >= self.config.check_refresh_s:
            self._check_map = self.map
        return self._check_map

    def _terrain(self):
        m = self.checked_map()
        if self.feet is None or m is None:
            return None
        key = (m[2], self.feet.tobytes())
        if key != self._frame_key:
            terrain = MapTerrain.from_map(m[0], m[1], self.feet, m[3], self.config.verifier.terrain, self.model)
            self._frame = None if terrain is None else (
                terrain, CrawlReplay(terrain, self.rules, self.model, self.crawl),
                safe_intervals(terrain, self.rules.edge_margin_m))
            self._frame_key = key
        return self._frame

    def _verify(self, picks: dict[int, float]) -> SetCheck | None:
        frame = self._terrain()
        if frame is None:
            return None
        terrain, replay, intervals = frame
        return verify_set(self.targets(picks), self.feet, terrain, self.rules, replay, intervals, self.crawl,
                          self.model, self.config.verifier.same_foot_m)

    def candidate(self, leg: int, x: float) -> Candidate:
        """The verifier's word on leg `leg` at x, in the stance its swing starts from (module doc)."""
        order = list(self.crawl.order)
        before = order[:order.index(leg)]
        picks = {k: v for k, v in self.picks.items() if k in before}
        picks[leg] = float(x)
        check = self._verify(picks)
        if check is None:
            return Candidate(x, "unverified", "no staircase fitted to the map yet")
        if not check.ok and check.leg == leg:
            return Candidate(x, "refused", check.reason)
        if not check.ok:
            return Candidate(x, "refused", f"{LEG_NAMES[check.leg]} before it: {check.reason}")
        return Candidate(x, "ok")

    def check(self) -> tuple[str, str]:
        """The set being composed: ("ok" | "refused" | "unverified", reason)."""
        check = self._verify(self.picks)
        if check is None:
            return "unverified", "no staircase fitted to the map yet"
        if check.ok:
            return "ok", ""
        return "refused", f"{LEG_NAMES[check.leg]}: {check.reason}"

    def strip(self, leg: int) -> list[dict]:
        """The candidates of leg `leg` from strip_behind_m behind its foot to strip_ahead_m ahead,
        every strip_step_m, each with the verifier's status (for the page's coloured strip)."""
        if self.feet is None or self.map is None:
            return []
        order = list(self.crawl.order)
        before = tuple(sorted((k, v) for k, v in self.picks.items() if order.index(k) < order.index(leg)))
        key = (leg, self.checked_map()[2], self.feet.tobytes(), before)
        if key in self._strips:
            return self._strips[key]
        if len(self._strips) > 64:
            self._strips.clear()
        c = self.config
        xs = self.feet[leg, 0] + np.arange(-c.strip_behind_m, c.strip_ahead_m + 1e-9, c.strip_step_m)
        self._strips[key] = [self.candidate(leg, float(x)).to_dict() for x in xs
                             if abs(x - self.feet[leg, 0]) >= KEEP_DX_M]
        return self._strips[key]

    def step(self) -> tuple[np.ndarray | None, str]:
        """(targets, "") for the set being composed when it may be sent, else (None, why not). On
        success the set is logged in `sent` and the picks are cleared."""
        if not self.ready:
            return None, "the controller is not ready yet (start-up survey)"
        if self.busy or self.waiting_since_sent:
            return None, "the controller is still executing the last set"
        if self.feet is None or self.map is None:
            return None, "no map yet"
        status, reason = self.check()
        if status == "refused":
            return None, f"refused by the verifier: {reason}"
        targets = self.targets()
        self.sent.append({"t": self.t, "feet": self.feet.tolist(), "targets": targets.tolist(),
                          "picks": {LEG_NAMES[k]: v for k, v in self.picks.items()}, "check": status})
        self.waiting_since_sent = True
        self.clear()
        return targets, ""

    # ------------------------------------------------------------------ the page's view
    def view(self, with_map: bool = True, with_strips: bool = True) -> dict:
        """Everything the page draws, JSON-ready (the page's state event)."""
        out: dict = {"version": self.version, "t": round(self.t, 3), "ready": self.ready, "busy": self.busy,
                     "idle": self.idle, "completed_sets": self.completed_sets, "sets_sent": len(self.sent),
                     "controller_refusals": self.controller_refusals, "undone_sets": list(self.undone),
                     "legs": list(LEG_NAMES), "crawl_order": [int(k) for k in self.crawl.order]}
        if self.p_base is not None:
            out["base"] = {"x": float(self.p_base[0]), "y": float(self.p_base[1]), "z": float(self.p_base[2]),
                           "yaw": self.yaw}
        if self.feet is not None:
            out["feet"] = np.round(self.feet, 4).tolist()
        out["picks"] = {str(k): self.candidate(k, x).to_dict() if self.map is not None else
                        Candidate(x, "unverified").to_dict() for k, x in self.picks.items()}
        out["touchdowns"] = self.touchdowns[-16:]
        out["last_sent"] = self.sent[-1] if self.sent else None
        if self.map is None or self.feet is None:
            return out
        elevation, centre, stamp, res = self.map
        out["check"] = dict(zip(("status", "reason"), self.check()))
        c = self.config
        x0, x1 = float(self.feet[:, 0].min()) - c.profile_behind_m, float(self.feet[:, 0].max()) + c.profile_ahead_m
        profiles = {}
        for side, legs in (("left", (0, 2)), ("right", (1, 3))):
            y = float(np.mean(self.feet[list(legs), 1]))
            xr, h = map_row_profile(elevation, centre, x0, x1, y, res)
            profiles[side] = {"y": y, "x0": float(xr[0]) + 0.5 * res if xr.size else x0, "dx": res,
                              "z": [None if not np.isfinite(v) else round(float(v), 4) for v in h]}
        out["profiles"] = profiles
        frame = self._terrain()
        if frame is not None:
            terrain = frame[0]
            out["staircase"] = {"treads": [[t.x_start, t.x_end, t.z] for t in terrain.treads],
                                "safe": np.round(frame[2], 4).tolist()}
        if self.idle and with_strips:
            out["strips"] = {str(k): self.strip(k) for k in range(len(LEG_NAMES))}
        if with_map:
            mm = np.where(np.isfinite(elevation), np.clip(np.round(elevation * 1000.0), -32767, 32767), UNKNOWN_MM)
            out["map"] = {"n": int(elevation.shape[0]), "resolution": res, "centre": list(centre), "stamp": stamp,
                          "unknown": UNKNOWN_MM,
                          "mm_b64": base64.b64encode(mm.astype("<i2").tobytes()).decode("ascii")}
        return out
