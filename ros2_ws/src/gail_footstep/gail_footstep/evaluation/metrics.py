"""Episode metrics (shared/DESIGN.md, "An episode and its numbers"), policy-agnostic, no rclpy.

An `EpisodeMonitor` is fed samples of the robot's state (sim time, base pose, foot-sphere centres,
foot contact forces, the simulator's fall flag) and the controller's touchdowns, and answers the
per-world record of `gail-footstep evaluate`:

- fell: the trunk touches the terrain, |roll| or |pitch| > 0.8 rad, or the base is less than
  0.25 m above the terrain below it (the simulator's fall_status(), or the same rule from the pose
  when no simulator flag is given);
- stalled: no progress (the base's best x grew by less than progress_eps_m) for stall_s of sim time;
- ascended: at some time all four feet in contact on a tread at the highest level;
- descended (only worlds with a descending riser, else None): at some time all four feet in
  contact on the final flat;
- traversed: the base passed 0.5 m into the final flat without a fall;
- per touchdown: distance along x from the contact point (below the foot-sphere centre) to the
  nearest step edge (TerrainGeometry.edge_distance); the touchdowns are the controller's events,
  or, where no controller runs (joint mode), ContactTouchdowns: a contact (normal force >=
  contact_threshold_n) after at least MIN_SWING_S = 0.25 s off contact;
- smoothness (issue 7, every mode): `command(t, q_cmd)` is fed the commanded joint targets every
  control tick; they are sampled on a JERK_PERIOD_S = 0.1 s grid (the joint mode's decision period,
  the same grid for every mode) and joint_jerk_rms_rad_s3 = sqrt(mean over samples k and the 12
  joints of ((q[k+3] - 3 q[k+2] + 3 q[k+1] - q[k]) / T^3)^2) [rad/s^3] (None with < 4 samples);
- drift: lateral_drift_m = |y_last - y_first| of the base, forward_progress_m = x_last - x_first,
  lateral_drift_m_per_m = lateral_drift_m / max(forward_progress_m, DRIFT_MIN_PROGRESS_M = 0.1 m).

`summarize` aggregates records: rates over worlds (descended_rate over the worlds that go down),
edge_distance_p01_m = the 1st percentile of all touchdowns' edge distances, median_sim_time_s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.robot.model import ANYMAL_B, RobotModel
from sim_bridge.robot.transforms import matrix_to_rpy, quat_to_matrix

TRAVERSE_INTO_FINAL_FLAT_M = 0.5
STALL_S = 20.0
JERK_PERIOD_S = 0.1
DRIFT_MIN_PROGRESS_M = 0.1
MIN_SWING_S = 0.25
"""A contact touchdown needs this long off contact before it [s] (data.extract.ExtractConfig.min_swing_s)."""


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the episode metrics (defaults: shared/DESIGN.md)."""

    traverse_into_final_flat_m: float = TRAVERSE_INTO_FINAL_FLAT_M
    """The base must pass this far into the final flat [m]."""
    stall_s: float = STALL_S
    """No progress for this long is a stall [s of sim time]."""
    progress_eps_m: float = 0.02
    """Progress = the base's best x grew by at least this [m]."""
    contact_threshold_n: float = 2.0
    """A foot stands on a surface when its normal force is at least this [N]."""
    level_tolerance_m: float = 0.02
    """A foot is on a level when its contact point is within this of the level's z [m]."""

    def __post_init__(self) -> None:
        for name in (
            "traverse_into_final_flat_m",
            "stall_s",
            "progress_eps_m",
            "contact_threshold_n",
            "level_tolerance_m",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")


class EpisodeMonitor:
    """Accumulates one episode's metrics; see the module docstring."""

    def __init__(self, geometry, config: MonitorConfig = MonitorConfig(), model: RobotModel = ANYMAL_B):
        self.geometry = geometry
        self.config = config
        self.model = model
        self.goes_down = any(r.direction < 0 for r in geometry.risers)
        self.final_flat = geometry.final_flat
        self.top_z = geometry.highest_level_z
        self.fell = False
        self.fall_reason = ""
        self.stalled = False
        self.ascended = False
        self.descended = False
        self.traversed = False
        self.touchdowns: list[dict] = []
        self.sim_time_s = 0.0
        self._best_x = -np.inf
        self._t_progress = 0.0
        self._q_cmd_grid: list[np.ndarray] = []
        self._t_next_cmd: float | None = None
        self._xy_first: np.ndarray | None = None
        self._xy_last: np.ndarray | None = None

    def fall_from_pose(self, p_world_base: np.ndarray, q_world_base: np.ndarray) -> tuple[bool, str]:
        """The pose part of the fall rule (the trunk-contact part needs the simulator)."""
        roll, pitch, _ = matrix_to_rpy(quat_to_matrix(np.asarray(q_world_base, dtype=float)))
        m = self.model
        if abs(roll) > m.fall_max_tilt_rad:
            return True, f"|roll| {abs(roll):.2f} rad > {m.fall_max_tilt_rad}"
        if abs(pitch) > m.fall_max_tilt_rad:
            return True, f"|pitch| {abs(pitch):.2f} rad > {m.fall_max_tilt_rad}"
        clearance = float(p_world_base[2]) - float(self.geometry.height_at(p_world_base[0], p_world_base[1]))
        if clearance < m.fall_min_base_height_m:
            return True, f"base {clearance:.3f} m above the terrain < {m.fall_min_base_height_m}"
        return False, ""

    def sample(
        self,
        t: float,
        p_world_base: np.ndarray,
        q_world_base: np.ndarray,
        p_world_feet: np.ndarray,
        contact_forces_n: np.ndarray,
        fell: bool | None = None,
        fall_reason: str = "",
    ) -> None:
        self.sim_time_s = float(t)
        if fell is None:
            fell, fall_reason = self.fall_from_pose(p_world_base, q_world_base)
        if fell and not self.fell:
            self.fell, self.fall_reason = True, fall_reason
        x = float(p_world_base[0])
        self._xy_last = np.asarray(p_world_base, dtype=float)[:2].copy()
        if self._xy_first is None:
            self._xy_first = self._xy_last.copy()
        if x > self._best_x + self.config.progress_eps_m or not np.isfinite(self._best_x):
            self._best_x, self._t_progress = x, t
        elif t - self._t_progress >= self.config.stall_s:
            self.stalled = True
        feet = np.asarray(p_world_feet, dtype=float)
        loaded = np.asarray(contact_forces_n, dtype=float) >= self.config.contact_threshold_n
        z_contact = feet[:, 2] - self.model.foot_radius_m
        tol = self.config.level_tolerance_m
        if not self.ascended and np.all(loaded) and np.all(np.abs(z_contact - self.top_z) <= tol):
            self.ascended = True
        ff = self.final_flat
        on_final = (feet[:, 0] >= ff.x_start) & (feet[:, 0] <= ff.x_end) & (np.abs(z_contact - ff.z) <= tol)
        if self.goes_down and not self.descended and np.all(loaded) and np.all(on_final):
            self.descended = True
        if not self.fell and x >= ff.x_start + self.config.traverse_into_final_flat_m:
            self.traversed = True

    def touchdown(self, leg: str, p_world_foot: np.ndarray, t: float) -> None:
        p = np.asarray(p_world_foot, dtype=float)
        self.touchdowns.append(
            {
                "leg": leg,
                "t": float(t),
                "x": float(p[0]),
                "z": float(p[2]),
                "edge_distance_m": float(self.geometry.edge_distance(p[0])),
            }
        )

    def command(self, t: float, q_cmd: np.ndarray) -> None:
        """A commanded joint-target vector (12,) at sim time t (kept on the JERK_PERIOD_S grid)."""
        if self._t_next_cmd is None or t >= self._t_next_cmd - 1e-9:
            self._q_cmd_grid.append(np.asarray(q_cmd, dtype=float).reshape(-1).copy())
            self._t_next_cmd = (float(t) if self._t_next_cmd is None else self._t_next_cmd) + JERK_PERIOD_S

    def smoothness_drift(self) -> dict:
        """joint_jerk_rms_rad_s3, lateral_drift_m, forward_progress_m, lateral_drift_m_per_m (module doc)."""
        out = {"joint_jerk_rms_rad_s3": None, "lateral_drift_m": None, "forward_progress_m": None,
               "lateral_drift_m_per_m": None}
        if len(self._q_cmd_grid) >= 4:
            q = np.stack(self._q_cmd_grid)
            d3 = (q[3:] - 3.0 * q[2:-1] + 3.0 * q[1:-2] - q[:-3]) / JERK_PERIOD_S**3
            out["joint_jerk_rms_rad_s3"] = round(float(np.sqrt(np.mean(d3**2))), 4)
        if self._xy_first is not None:
            lat = abs(float(self._xy_last[1] - self._xy_first[1]))
            fwd = float(self._xy_last[0] - self._xy_first[0])
            out.update(lateral_drift_m=round(lat, 4), forward_progress_m=round(fwd, 4),
                       lateral_drift_m_per_m=round(lat / max(fwd, DRIFT_MIN_PROGRESS_M), 4))
        return out

    @property
    def progress_x_m(self) -> float:
        """The farthest base x reached so far [m] (for progress displays)."""
        return float(self._best_x) if np.isfinite(self._best_x) else 0.0

    @property
    def finished(self) -> bool:
        return self.fell or self.stalled or self.traversed

    def record(self, wall_time_s: float) -> dict:
        d = [t["edge_distance_m"] for t in self.touchdowns if np.isfinite(t["edge_distance_m"])]
        return {
            "name": self.geometry.name,
            "traversed": bool(self.traversed and not self.fell),
            "ascended": bool(self.ascended),
            "descended": bool(self.descended) if self.goes_down else None,
            "fell": bool(self.fell),
            "stalled": bool(self.stalled),
            "touchdowns": len(self.touchdowns),
            "min_edge_distance_m": float(min(d)) if d else None,
            "sim_time_s": round(float(self.sim_time_s), 4),
            "wall_time_s": round(float(wall_time_s), 3),
            **self.smoothness_drift(),
        }


class ContactTouchdowns:
    """Touchdowns from contact forces alone (no controller events): update(t, forces) -> the legs
    (indices, LF RF LH RH) whose contact (force >= threshold_n) starts after >= min_swing_s off it."""

    def __init__(self, threshold_n: float, min_swing_s: float = MIN_SWING_S):
        self.threshold_n, self.min_swing_s = float(threshold_n), float(min_swing_s)
        self._t_liftoff: list[float | None] = [None] * 4

    def update(self, t: float, contact_forces_n: np.ndarray) -> list[int]:
        on = np.asarray(contact_forces_n, dtype=float) >= self.threshold_n
        down = []
        for leg in range(len(self._t_liftoff)):
            if not on[leg] and self._t_liftoff[leg] is None:
                self._t_liftoff[leg] = float(t)
            elif on[leg] and self._t_liftoff[leg] is not None:
                if t - self._t_liftoff[leg] >= self.min_swing_s:
                    down.append(leg)
                self._t_liftoff[leg] = None
        return down


def summarize(records: list[dict], edge_distances_m: list[float]) -> dict:
    """The JSON `summary` from per-world records and every touchdown's edge distance."""
    n = len(records)

    def rate(key: str) -> float | None:
        vals = [r[key] for r in records if r[key] is not None]
        return float(np.mean(vals)) if vals else None

    d = np.asarray([v for v in edge_distances_m if np.isfinite(v)], dtype=float)
    return {
        "worlds": n,
        "traversed_rate": rate("traversed") if n else None,
        "ascended_rate": rate("ascended") if n else None,
        "descended_rate": rate("descended") if n else None,
        "fall_rate": rate("fell") if n else None,
        "edge_distance_p01_m": float(np.percentile(d, 1)) if d.size else None,
        "median_sim_time_s": float(np.median([r["sim_time_s"] for r in records])) if n else None,
        **{f"{k}_median": _median_of(records, k) for k in ("joint_jerk_rms_rad_s3", "lateral_drift_m_per_m")},
    }


def _median_of(records: list[dict], key: str) -> float | None:
    vals = [r[key] for r in records if r.get(key) is not None]
    return float(np.median(vals)) if vals else None


def summarize_safety(records: list[dict]) -> dict:
    """Over the records that carry a safety layer's counts (learning.safety.SafetyStats.to_dict):
    {"safety_sets": {outcome: n}, "footholds_changed_fraction", "foothold_move_median_m"}; {} when
    none does (the expert)."""
    stats = [r["safety"] for r in records if isinstance(r.get("safety"), dict)]
    if not stats:
        return {}
    sets: dict = {}
    for st in stats:
        for k, v in st.get("sets", {}).items():
            sets[k] = sets.get(k, 0) + int(v)
    footholds = sum(int(st.get("footholds", 0)) for st in stats)
    changed = sum(int(st.get("footholds_changed", 0)) for st in stats)
    moves = [m for st in stats for m in st.get("moves_m", [])]
    return {"safety_sets": sets, "footholds_changed_fraction": changed / footholds if footholds else 0.0,
            "foothold_move_median_m": float(np.median(moves)) if moves else 0.0}
