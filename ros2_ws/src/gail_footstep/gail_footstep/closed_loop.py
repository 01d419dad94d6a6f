"""The closed loop's ROS-free logic: node configs, input synchronisation, the plan trigger, the
controller's terrain from the robot's own map.

swing_controller_node, expert_planner_node and the evaluation monitor (nodes/ros_runner.py)
are thin adapters over these; they are unit-tested here without spinning.

Timing model (all sim time, from message stamps, never wall time): sim_node publishes
/joint_states, /contact_forces/<LEG> and /odom with one stamp per state tick (100 Hz of sim time),
in that order. `InputSync` declares a tick due when all six inputs carry the newest stamp (the state
of one physics instant), or, when some input was dropped or is late, once /joint_states is
max_input_skew_s ahead of the last tick (the latest of each input is used then). With
real_time_factor 0 the simulator does not wait for the controller: a command computed from the
state at t reaches the physics a little later in sim time (the crawl is quasi-static, so this lag
only changes timings, not outcomes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.feasibility.map_terrain import MapTerrain, MapTerrainConfig
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.robot.model import ANYMAL_B, NUM_LEGS, RobotModel


def course_goal_x(geometry, into_final_flat_m: float = 0.7, edge_margin_m: float = 0.075,
                  model: RobotModel = ANYMAL_B) -> float:
    """The base x at which a planner is done: into_final_flat_m into the final flat, but never so
    far that the front feet would be planned off the end of a short final flat (the nominal front
    foot x + edge_margin_m + 5 cm before the course end) [m]."""
    ff = geometry.final_flat
    front_reach = float(np.max(nominal_foot_positions(model)[:, 0])) + edge_margin_m + 0.05
    return min(ff.x_start + into_final_flat_m, float(geometry.x_end) - front_reach)


@dataclass(frozen=True)
class SwingControllerNodeConfig:
    """What swing_controller_node adds to the controller, swing and crawl configs."""

    frame_id: str = "odom"
    """Frame every /footstep_plan must be in (header.frame_id) [-]."""
    control_period_s: float = 0.01
    """Least sim time between two control ticks (one tick per state stamp at 100 Hz) [s]."""
    max_input_skew_s: float = 0.03
    """Tick with the latest inputs when /joint_states is this far ahead of the last tick although
    odom/contacts of its stamp did not all arrive [s of sim time]."""
    status_period_s: float = 0.1
    """/gait_status is published at least this often, and at once on every event [s of sim time]."""
    map_timeout_s: float = 1.5
    """A set accepted when the newest /elevation_map is older than this (sim time) runs with no
    terrain: swing apexes at the swing config's height over the start and target, no riser
    check (MapTerrainSource) [s]."""
    log_throttle_s: float = 1.0
    """At most one log line per kind of bad input per this many wall seconds [s]."""

    def __post_init__(self) -> None:
        for name in ("control_period_s", "max_input_skew_s", "status_period_s", "map_timeout_s", "log_throttle_s"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {getattr(self, name)}")
        if not self.frame_id:
            raise ValueError("frame_id: must not be empty")


@dataclass(frozen=True)
class PlannerNodeConfig:
    """What every footstep planner node (the expert's and the policy's) takes."""

    frame_id: str = "odom"
    """Frame of the published /footstep_plan [-]."""
    retry_s: float = 2.0
    """Re-send a plan when the controller is still idle this long after the last one (lost or
    refused) [s of sim time]."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.retry_s) and self.retry_s > 0.0):
            raise ValueError(f"retry_s: must be finite and > 0, got {self.retry_s}")
        if not self.frame_id:
            raise ValueError("frame_id: must not be empty")


@dataclass(frozen=True)
class ExpertPlannerNodeConfig(PlannerNodeConfig):
    """What expert_planner_node adds: the world whose exact geometry the demonstrator plans on (only
    sim_node and the expert read the world; the robot's own nodes see the map)."""

    suite: str = "test.yaml"
    """Suite YAML (path, or installed name resolved by sim_bridge.worlds.spec.resolve_suite_path)."""
    world: str = ""
    """World name in the suite ("" = the suite's first)."""


class InputSync:
    """Decides when a state tick is due from the stamps [ns] of the six state inputs.

    Inputs: "joints", "odom", and the legs 0..3 (contact forces). See the module docstring.
    """

    def __init__(self, period_s: float, max_skew_s: float):
        self.period_ns = int(round(period_s * 1e9))
        self.max_skew_ns = int(round(max_skew_s * 1e9))
        self.stamps: dict = {"joints": None, "odom": None, **{leg: None for leg in range(NUM_LEGS)}}
        self.last_tick_ns: int | None = None
        self.skewed_ticks = 0

    def update(self, key, stamp_ns: int) -> int | None:
        """Record an input's stamp; returns the tick's stamp [ns] when a tick is due, else None."""
        self.stamps[key] = int(stamp_ns)
        if any(s is None for s in self.stamps.values()):
            return None
        t = self.stamps["joints"]
        # Tolerance of 1 us against stamp rounding (stamps are sim time on a fixed step).
        if self.last_tick_ns is not None and t - self.last_tick_ns < self.period_ns - 1000:
            return None
        if all(s == t for s in self.stamps.values()):
            self.last_tick_ns = t
            return t
        ref = self.last_tick_ns if self.last_tick_ns is not None else min(self.stamps.values())
        if t - ref >= self.max_skew_ns:
            self.last_tick_ns = t
            self.skewed_ticks += 1
            return t
        return None


class PlanTrigger:
    """When the planner publishes the next set: the controller is ready and idle, and either it
    completed a set since the last plan (or none was sent), or retry_s passed without it starting.

    Statuses that the middleware received before the last plan was published predate it (they
    queue up while a slow planner computes, and an idle one among them is not a refusal): they
    never trigger. The retry counts from the first status received after the publish, i.e. from
    the controller's sim time when the plan was on its way. Stamps are the subscription's
    MessageInfo received_timestamp and time.time_ns() at the publish [ns, system clock]; a status
    without one (None or 0) is taken as received after the publish.
    """

    def __init__(self, retry_s: float):
        self.retry_s = retry_s
        self.sent = 0
        self.completed_at_send: int | None = None
        self.t_sent: float | None = -np.inf
        self.sent_ns: int | None = None
        self.stale_statuses = 0
        """Statuses ignored because they were received before the last plan was published [-]."""
        self.done = False

    def due(self, status: dict, received_ns: int | None = None) -> bool:
        if self.sent_ns is not None and received_ns and received_ns < self.sent_ns:
            self.stale_statuses += 1
            return False
        t, completed = float(status["t"]), int(status["completed_sets"])
        if self.t_sent is None:
            self.t_sent = t
        if self.done or not status.get("ready") or status.get("busy"):
            return False
        if self.completed_at_send is None or completed > self.completed_at_send:
            return True
        return t - self.t_sent >= self.retry_s

    def mark_sent(self, status: dict, sent_ns: int | None = None) -> None:
        """A plan computed from `status` was published at sent_ns [ns, system clock; None: the
        retry counts from status["t"], for callers without message stamps]."""
        self.sent += 1
        self.completed_at_send = int(status["completed_sets"])
        self.sent_ns = sent_ns
        self.t_sent = None if sent_ns is not None else float(status["t"])


def feet_in_odom(p_odom_base: np.ndarray, R_odom_base: np.ndarray, p_base_feet: np.ndarray) -> np.ndarray:
    """p_odom_foot = p_odom_base + R_odom_base p_base_foot, for (4, 3) foot centres."""
    return np.asarray(p_odom_base, dtype=float) + np.asarray(p_base_feet, dtype=float) @ np.asarray(R_odom_base).T


class MapTerrainSource:
    """The step controller's terrain (its height_fn: riser checks, swing apexes, the base's height
    floor) from the robot's own elevation map, never from the world: at every accepted set the
    staircase of feasibility.MapTerrain is fitted to the newest map and the stance feet, the same
    fit the safety verifier replays the crawl on. A map older than max_age_s, or one the fit
    cannot read (fewer than two known rows, no tread), gives None: the set runs without terrain.

    Under the fit, z(x, y) is piecewise constant in x and the end treads continue past the known
    rows, so a flight the laser has not seen yet reads as the last seen tread (a descent's lower
    treads are "higher" than they are until they are mapped: the swing apexes err high)."""

    def __init__(self, max_age_s: float = 1.5, config: MapTerrainConfig = MapTerrainConfig(),
                 model: RobotModel = ANYMAL_B):
        self.max_age_s, self.config, self.model = float(max_age_s), config, model
        self.map: tuple | None = None
        self.fits = 0
        """Sets that got a terrain [-]."""
        self.misses: dict[str, int] = {"no_map": 0, "stale_map": 0, "no_fit": 0}
        """Sets that ran without one, by reason [-]."""

    def update(self, elevation: np.ndarray, centre_xy, resolution_m: float, stamp_s: float) -> None:
        """The newest map: elevation (N, N) [m, NaN unknown] centred at centre_xy in odom [m]."""
        self.map = (elevation, (float(centre_xy[0]), float(centre_xy[1])), float(resolution_m), float(stamp_s))

    def height_fn(self, p_odom_stance: np.ndarray, t_s: float):
        """(height_fn or None, reason): the fitted terrain's height_at for a set starting at sim
        time t_s with these stance feet (4, 3); reason is "" or one of self.misses' keys."""
        if self.map is None:
            reason = "no_map"
        elif t_s - self.map[3] > self.max_age_s:
            reason = "stale_map"
        else:
            elevation, centre, res, _ = self.map
            terrain = MapTerrain.from_map(elevation, centre, p_odom_stance, res, self.config, self.model)
            if terrain is not None:
                self.fits += 1
                return terrain.height_at, ""
            reason = "no_fit"
        self.misses[reason] += 1
        return None, reason
