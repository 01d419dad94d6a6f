"""State-action pairs from one bag's arrays (core: numpy only). The two problem statements of the report.

Footstep mode (the report's main statement)
-------------------------------------------
Touchdown rule: foot `leg` touches down at contact sample i when its normal force (force.z of
/contact_forces/<LEG>) goes from "zero" to "non-zero": f[i-1] < contact_threshold_n <= f[i]
(threshold = the swing controller's ControllerConfig.contact_threshold_n, 2 N; PyBullet reports
exactly 0 N in swing), and the foot was off contact for at least min_swing_s (0.25 s) before i (the lift-off is the
first sample of that below-threshold run; shorter dips are contact chatter, not steps), and the foot
moved at least min_step_m (0.02 m) between lift-off and touchdown or rose at least min_lift_m
(0.02 m) above its lift-off height in between. A stance foot unloaded while the crawl shifts its
weight away before the swing drops below the threshold for 0.3 s and reloads where it stood (2-5 mm,
no lift, in the recorded episodes): not a step. Real steps move 0.1-0.38 m; a step in place (a
stalled expert) moves under 2 cm but lifts the foot by the swing height.
The foothold is the foot-sphere centre at the touchdown stamp, in odom:
    p_odom_foot = p_odom_base + R_odom_base @ fk_all(q)[leg]
with q (/joint_states) and the base pose (/odom) the latest samples at or before that stamp.

Set-of-steps rule, from the controller (ExtractConfig.sets_from "auto" when the bag has
/gait_status, or "gait_status"): the sets are the swing controller's own. Its set_complete events
(JSON "t") end set k at t_k; the first boundary t_0 is the start-up survey's end (survey_done), when
the first plan is made. The state is taken at t_k, when the planner plans set k + 1 from the feet it
measures then (M_k). The next footholds F_{k+1} (4, 3): a leg's latest touchdown in (t_k, t_{k+1}]
(by the touchdown rule below), or M_k for a leg that did not step (the planner kept it). Pair k:
action = F_{k+1} - M_k, the set as planned: a touchdown lands within 1 mm of the swing's target,
while the foot-sphere centre, measured later, has rolled forward ~8 mm as the base moved on; so
the next state's M_{k+1} is not the last action's foothold. The scripted expert's next set,
replanned from each stored state, matches these labels to a median under 1 mm (README).

Set-of-steps rule, from touchdowns alone (sets_from "touchdowns", or "auto" on a bag without
/gait_status; the report's rule): touchdowns are taken in time order (ties in leg order LF RF LH
RH); a set is complete when every leg has touched down at least once since the previous set
completed; its footholds F_k (4, 3) are each leg's latest touchdown in the set, its time t_k the
completing touchdown's stamp. A leg the planner keeps does not touch down, so this rule merges a
planned set that keeps a foot with the next one (the expert keeps a foot in about 40 % of its sets
on a staircase). (The bag must begin before the first step, as `gail-footstep record` ensures;
no /footstep_plan is needed.)

Pair k (sets k and k+1 both complete, and a map published at or before t_k):
    state   map: the latest /elevation_map at or before t_k (NaN = unknown kept);
            feet (8,) = (p_odom_foot - p_odom_base) at t_k, (x, z) per leg: [x_LF, z_LF, x_RF, ...];
    action  (8,) = F_{k+1} - F_k (touchdown rule) or F_{k+1} - M_k (controller rule), (x, z) per leg
            in odom (world) axes: the next set's displacement.

A set a person took back on the teaching page (/teach_events undo_set, teach_node) gives no pair
(controller rule; counted as _skipped_undone).

Joint mode (the report's first statement)
-----------------------------------------
On a grid every period_s (0.1 s) of header-stamp time from the first joint state, q(t) being the
latest /joint_states at or before t (zero-order hold):
    state   map: the latest map at or before t; joints (history, 12) = q(t - (history-1) period),
            ..., q(t) oldest first (history = 4);
    action  (12,) = q(t + period) - q(t).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.data.bagread import BagStreams
from gail_footstep.gait.controller import ControllerConfig
from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, RobotModel
from sim_bridge.robot.transforms import quat_to_matrix

SETS_FROM = ("auto", "gait_status", "touchdowns")
_EPS_S = 1e-6  # stamps are ns integers turned into float seconds: "at or before" tolerates this


@dataclass(frozen=True)
class ExtractConfig:
    """How pairs are cut from a bag (see the module docstring for the rules)."""

    contact_threshold_n: float = ControllerConfig.contact_threshold_n
    """A foot is in contact when force.z >= this [N]; below it is "zero"."""
    min_swing_s: float = 0.25
    """A touchdown needs at least this long off contact before it [s]. The swing controller's swings
    last >= SwingConfig.min_duration_s (0.45 s) and an early contact counts after 75 % of it; shorter
    off-contact runs seen in recorded episodes (0.01-0.15 s) are chatter and slips in stance."""
    min_step_m: float = 0.02
    """A touchdown needs the foot-sphere centre to have moved at least this far (3-D, odom) since its
    lift-off [m] (0 = no displacement or lift check) ..."""
    min_lift_m: float = 0.02
    """... or to have risen at least this far above its lift-off height (odom z) in between [m]."""
    period_s: float = 0.1
    """Joint mode: sampling period of states and of the action's horizon [s]."""
    history: int = 4
    """Joint mode: joint-position vectors stacked per state, oldest first [-]."""
    sets_from: str = "auto"
    """Footstep mode: where sets of steps begin and end (module docstring): "gait_status" (the
    controller's set_complete events; an error on a bag without them), "touchdowns" (the contact rule
    alone), or "auto" (gait_status when the bag has set_complete events, else touchdowns)."""

    def __post_init__(self) -> None:
        if not self.contact_threshold_n > 0.0:
            raise ValueError(f"contact_threshold_n: must be > 0, got {self.contact_threshold_n}")
        if not self.min_swing_s >= 0.0:
            raise ValueError(f"min_swing_s: must be >= 0, got {self.min_swing_s}")
        if not self.min_step_m >= 0.0:
            raise ValueError(f"min_step_m: must be >= 0, got {self.min_step_m}")
        if not self.min_lift_m >= 0.0:
            raise ValueError(f"min_lift_m: must be >= 0, got {self.min_lift_m}")
        if not self.period_s > 0.0:
            raise ValueError(f"period_s: must be > 0, got {self.period_s}")
        if not (isinstance(self.history, int) and self.history >= 1):
            raise ValueError(f"history: must be an int >= 1, got {self.history}")
        if self.sets_from not in SETS_FROM:
            raise ValueError(f"sets_from: must be one of {SETS_FROM}, got {self.sets_from!r}")


def _at_or_before(t_samples: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the latest sample with stamp <= t (-1 where none)."""
    return np.searchsorted(t_samples, np.asarray(t, dtype=float) + _EPS_S, side="right") - 1


def swings(t: np.ndarray, f: np.ndarray, config: ExtractConfig) -> tuple[np.ndarray, np.ndarray]:
    """(lift-off stamps, touchdown stamps) of one leg's off-contact runs that pass the zero -> non-zero
    rule with the min_swing_s debounce (no displacement check: that needs the poses)."""
    on = np.asarray(f, dtype=float) >= config.contact_threshold_n
    out_lift, out_td = [], []
    liftoff = None
    for i in range(1, len(on)):
        if not on[i] and on[i - 1]:
            liftoff = t[i]
        elif on[i] and not on[i - 1]:
            if liftoff is None:  # the stream began off contact: lift-off time unknown, take the start
                liftoff = t[0]
            if t[i] - liftoff >= config.min_swing_s - _EPS_S:
                out_lift.append(liftoff)
                out_td.append(t[i])
            liftoff = None
    return np.asarray(out_lift, dtype=float), np.asarray(out_td, dtype=float)


def touchdowns(t: np.ndarray, f: np.ndarray, config: ExtractConfig) -> np.ndarray:
    """Stamps of one leg's touchdowns by the contact rule alone (see swings())."""
    return swings(t, f, config)[1]


def feet_odom(
    bag: BagStreams, t: np.ndarray, model: RobotModel = ANYMAL_B
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_odom_feet (n, 4, 3), p_odom_base (n, 3), q_odom_base (n, 4)) at stamps t (latest samples <= t)."""
    ij = _at_or_before(bag.t_joints, t)
    io = _at_or_before(bag.t_odom, t)
    if np.any(ij < 0) or np.any(io < 0):
        raise ValueError("a stamp precedes the first joint state or odometry")
    p_base_feet = fk_all(bag.q_joints[ij], model)  # (n, 4, 3) base frame
    R = quat_to_matrix(bag.q_odom_base[io])  # (n, 3, 3) odom <- base
    p_base = bag.p_odom_base[io]
    # p_odom_foot = p_odom_base + R_odom_base p_base_foot
    return p_base[:, None, :] + np.einsum("nij,nkj->nki", R, p_base_feet), p_base, bag.q_odom_base[io]


def _lifted(bag: BagStreams, t_lift, t_td, z_lift, leg: int, min_lift_m: float, model: RobotModel) -> np.ndarray:
    """Per swing: did the foot rise >= min_lift_m above z_lift at a joint-state stamp in (t_lift, t_td)?"""
    out = np.zeros(len(t_td), bool)
    for k, (a, b) in enumerate(zip(t_lift, t_td)):
        i0, i1 = np.searchsorted(bag.t_joints, [a, b])
        if i1 > i0:
            p, _, _ = feet_odom(bag, bag.t_joints[i0:i1], model)
            out[k] = p[:, leg, 2].max() - z_lift[k] >= min_lift_m
    return out


def step_events(bag: BagStreams, config: ExtractConfig, model: RobotModel = ANYMAL_B) -> tuple[list, np.ndarray]:
    """The steps by the touchdown rule: ([(stamp, leg)] in time order (ties in leg order), the
    feet in odom at each stamp (n, 4, 3); the stepping leg's row is its foothold)."""
    events = []
    t0 = max(bag.t_joints[0], bag.t_odom[0])
    for leg in range(4):
        t_lift, t_td = swings(bag.t_contact[leg], bag.f_contact[leg], config)
        keep = t_td + _EPS_S >= t0  # a foothold needs a joint state and a pose at or before it
        t_lift, t_td = np.maximum(t_lift[keep], t0), t_td[keep]
        if config.min_step_m > 0.0 and len(t_td):
            p_lift, _, _ = feet_odom(bag, t_lift, model)
            p_td, _, _ = feet_odom(bag, t_td, model)
            moved = np.linalg.norm(p_td[:, leg] - p_lift[:, leg], axis=1) >= config.min_step_m
            t_td = t_td[moved | _lifted(bag, t_lift, t_td, p_lift[:, leg, 2], leg, config.min_lift_m, model)]
        events += [(t, leg) for t in t_td]
    events.sort()
    if not events:
        return [], np.zeros((0, 4, 3))
    p_feet, _, _ = feet_odom(bag, np.array([e[0] for e in events]), model)
    return events, p_feet


def steps_and_sets(bag: BagStreams, config: ExtractConfig, model: RobotModel = ANYMAL_B, steps=None):
    """(number of touchdowns, set times (K,), set footholds (K, 4, 3)) per the touchdown rule;
    steps: step_events(bag, config, model) when the caller has them already."""
    events, p_feet = steps if steps is not None else step_events(bag, config, model)
    if not events:
        return 0, np.zeros(0), np.zeros((0, 4, 3))
    set_t, set_f = [], []
    pending: dict[int, np.ndarray] = {}
    for (t, leg), p in zip(events, p_feet):
        pending[leg] = p[leg]  # the latest touchdown of a leg in the set counts
        if len(pending) == 4:
            set_t.append(t)
            set_f.append(np.stack([pending[i] for i in range(4)]))
            pending = {}
    return len(events), np.asarray(set_t, float), np.asarray(set_f, float).reshape(-1, 4, 3)


def set_rule(bag: BagStreams, config: ExtractConfig) -> str:
    """"gait_status" or "touchdowns": the set-of-steps rule config.sets_from picks for this bag."""
    has_status = len(bag.t_set_complete) > 0
    if config.sets_from == "gait_status" and not has_status:
        raise ValueError(
            f"{bag.path}: sets_from='gait_status' but the bag has no /gait_status set_complete events "
            "(recorded before /gait_status was written, or without it): use sets_from 'touchdowns' or 'auto'"
        )
    if config.sets_from == "touchdowns" or not has_status:
        return "touchdowns"
    return "gait_status"


def controller_sets(bag: BagStreams, config: ExtractConfig, model: RobotModel = ANYMAL_B, steps=None):
    """The controller's sets: (boundary times t_k (K,), feet measured there (K, 4, 3), the footholds
    that follow each boundary but the last (K - 1, 4, 3)). Boundaries: the survey's end (when the
    bag has it), then every set_complete. A leg's foothold after t_k is its latest touchdown in
    (t_k, t_{k+1}], or, when it did not step, its position measured at t_k (kept)."""
    t = bag.t_set_complete
    if bag.t_survey_done is not None and (len(t) == 0 or bag.t_survey_done < t[0]):
        t = np.concatenate([[bag.t_survey_done], t])
    t = t[t + _EPS_S >= max(bag.t_joints[0], bag.t_odom[0])]  # a pose and a joint state at or before each
    if not len(t):
        return np.zeros(0), np.zeros((0, 4, 3)), np.zeros((0, 4, 3))
    p_meas, _, _ = feet_odom(bag, t, model)
    nxt = p_meas[:-1].copy()
    events, p_ev = steps if steps is not None else step_events(bag, config, model)
    for (t_ev, leg), p in zip(events, p_ev):
        k = int(np.searchsorted(t, t_ev - _EPS_S, side="left")) - 1  # t_k < t_ev <= t_{k+1}
        if 0 <= k < len(nxt):
            nxt[k, leg] = p[leg]  # time order: the latest touchdown in the set stays
    return t, p_meas, nxt


def footstep_pairs(bag: BagStreams, config: ExtractConfig = ExtractConfig(), model: RobotModel = ANYMAL_B) -> dict:
    """Footstep-mode arrays of one bag (map_index indexes this bag's map_elevation rows)."""
    steps = step_events(bag, config, model)  # the touchdowns, once for both rules
    n_steps, set_t, set_f = steps_and_sets(bag, config, model, steps)
    rule = set_rule(bag, config)
    if rule == "gait_status":
        set_t, set_f, set_next = controller_sets(bag, config, model, steps)
    else:
        set_next = set_f[1:]
    k = np.arange(max(0, len(set_t) - 1))
    im = _at_or_before(bag.t_map, set_t[k]) if len(k) else np.zeros(0, int)
    keep = im >= 0
    # a set the person took back on the teaching page is no demonstration: pair k's set is the one
    # that completed at t_{k+1} (controller rule)
    undone = np.zeros(k.shape, bool)
    if rule == "gait_status" and len(k) and bag.t_undone.size:
        undone = np.min(np.abs(set_t[k + 1][:, None] - bag.t_undone[None, :]), axis=1) < _EPS_S
    skipped_undone = int((keep & undone).sum())
    keep &= ~undone
    k, im = k[keep], im[keep]
    t_k = set_t[k]
    if len(k):
        p_feet, p_base, q_base = feet_odom(bag, t_k, model)
    else:
        p_feet, p_base, q_base = np.zeros((0, 4, 3)), np.zeros((0, 3)), np.zeros((0, 4))
    rel = p_feet - p_base[:, None, :]  # p_odom_foot - p_odom_base, odom axes
    disp = set_next[k] - set_f[k] if len(k) else np.zeros((0, 4, 3))
    return {
        "map_elevation": bag.map_elevation[im],
        "map_variance": bag.map_variance[im],
        "map_centre_xy": bag.map_centre_xy[im].astype(np.float32),
        "map_stamp_s": bag.t_map[im],
        "feet": rel[:, :, [0, 2]].reshape(-1, 8).astype(np.float32),
        "action": disp[:, :, [0, 2]].reshape(-1, 8).astype(np.float32),
        "footholds_odom": set_f[k].astype(np.float32),
        "next_footholds_odom": set_next[k].astype(np.float32) if len(k) else np.zeros((0, 4, 3), np.float32),
        "base_pose": np.concatenate([p_base, q_base], axis=1).astype(np.float32),
        "t_s": t_k,
        "set_index": k.astype(np.int64),
        "_steps": n_steps,
        "_sets": len(set_t),
        "_set_rule": rule,
        "_skipped_no_map": int((~keep).sum()) - skipped_undone,
        "_skipped_undone": skipped_undone,
    }


def joint_pairs(bag: BagStreams, config: ExtractConfig = ExtractConfig()) -> dict:
    """Joint-mode arrays of one bag; maps deduplicated (map_index (N,) into map_elevation (M, H, W))."""
    h, period = config.history, config.period_s
    t_first, t_last = bag.t_joints[0], bag.t_joints[-1]
    n = int(np.floor((t_last - t_first - h * period) / period + _EPS_S)) + 1 if len(bag.t_joints) else 0
    t_grid = t_first + (h - 1) * period + period * np.arange(max(n, 0))
    im = _at_or_before(bag.t_map, t_grid)
    keep = im >= 0
    t_grid, im = t_grid[keep], im[keep]
    offsets = period * np.arange(-(h - 1), 2)  # -(h-1) .. 0 (state) and +1 (action horizon)
    idx = _at_or_before(bag.t_joints, t_grid[:, None] + offsets[None, :])
    q = bag.q_joints[idx]  # (N, h + 1, 12)
    used, map_index = np.unique(im, return_inverse=True)
    return {
        "map_elevation": bag.map_elevation[used],
        "map_variance": bag.map_variance[used],
        "map_centre_xy": bag.map_centre_xy[used].astype(np.float32),
        "map_stamp_s": bag.t_map[used],
        "map_index": map_index.astype(np.int64),
        "joints": q[:, :h].astype(np.float32),
        "action": (q[:, h] - q[:, h - 1]).astype(np.float32),
        "t_s": t_grid,
        "_steps": len(t_grid),
        "_sets": 0,
        "_skipped_no_map": int((~keep).sum()),
    }
