"""Joint mode (issue 7, the report's first formulation): the 4-frame joint stack and how a 12-D
Delta q becomes joint position targets. numpy only; shared by the joint physics env, JointPolicy
and footstep_policy_node in joint mode, so that all three execute an action identically.

State (one decision every period_s = 0.1 s):
  map   observation.policy_view of the elevation map around the base (the footstep mode's view);
  feet  the joint stack: q(t - 0.3), q(t - 0.2), q(t - 0.1), q(t) (oldest first, JOINT_NAMES order,
        12 each) flattened to (48,) [rad]. The key is "feet" so that the same ActorCritic /
        Discriminator / normaliser code runs both modes (it is "the vector part of the state").
        stack = "q+contact+attitude" (the "better stack"): each frame is q (12) [rad], the four
        contact flags (1 when the foot's normal force >= 2 N, LF RF LH RH) and the base roll, pitch
        [rad] (from /odom), 18 per frame, (72,) in all: the crawl's phase (which foot is up) and
        the tilt, which a joint-only stack cannot see.
Action: Delta q (12,) [rad], the expert's q(t + 0.1) - q(t) (data.extract.joint_pairs).

Execution of one action (JointExecutor.target), the footstep controller's joint-target path:
  1. smoothing: dq_s = (1 - a) dq + a dq_s_prev (a = smoothing, 0 = off), each coordinate clipped
     to +- max_abs_delta_rad;
  2. q_want = q_anchor + dq_s, q_anchor = the measured q(t) ("measured", the literal formulation)
     or the previous commanded target ("command": integrates the demonstrated motion on the
     command, so the PD tracking offset of loaded stance legs does not feed back as sag);
  3. p_base_foot = fk_all(q_want) (4, 3): the FK of each RRR leg, foot-sphere centres in `base`;
  4. per leg StepController._ik_clamped (the controller's own output stage): IK; a point the IK
     cannot reach within the joint limits is pulled toward the leg's nominal foot position along
     the straight line until it can (bisection, 12 halvings);
  5. clip to model.joint_limits() (the controller's final clip).
The env/node then moves the commanded targets linearly from the previous target to this one over
the next 100 ms of control ticks (100 Hz), so the position command is continuous.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from sim_bridge.robot.kinematics import fk_all
from sim_bridge.robot.model import ANYMAL_B, NUM_LEGS, RobotModel

NUM_JOINTS = 12
ANCHORS = ("measured", "command")
STACKS = ("q", "q+contact+attitude")
CONTACT_THRESHOLD_N = 2.0
"""A foot is in contact when its normal force is at least this [N] (ControllerConfig's)."""


@dataclass(frozen=True)
class JointModeConfig:
    """How the joint-mode policy's Delta q is stacked and executed (module doc)."""

    history: int = 4
    """Joint vectors stacked per state, oldest first [-] (data.extract.ExtractConfig.history)."""
    period_s: float = 0.1
    """Time between decisions and between stacked frames [s]."""
    max_abs_delta_rad: float = 0.5
    """Each Delta q coordinate is clipped to +- this per decision [rad]."""
    smoothing: float = 0.0
    """EMA weight a of the previous (smoothed) Delta q: dq_s = (1 - a) dq + a dq_s_prev [-], 0 = off."""
    anchor: str = "measured"
    """'measured' (q_want = q_meas + dq) or 'command' (q_want = previous target + dq) [-]."""
    stack: str = "q"
    """Frame content: 'q' (12) or 'q+contact+attitude' (18; module doc) [-]."""

    def __post_init__(self) -> None:
        if not (isinstance(self.history, int) and self.history >= 1):
            raise ValueError(f"history: must be an int >= 1, got {self.history!r}")
        if not (np.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f"period_s: must be finite and > 0, got {self.period_s}")
        if not (np.isfinite(self.max_abs_delta_rad) and self.max_abs_delta_rad > 0.0):
            raise ValueError(f"max_abs_delta_rad: must be finite and > 0, got {self.max_abs_delta_rad}")
        if not 0.0 <= self.smoothing < 1.0:
            raise ValueError(f"smoothing: must be in [0, 1), got {self.smoothing}")
        if self.anchor not in ANCHORS:
            raise ValueError(f"anchor: must be one of {ANCHORS}, got {self.anchor!r}")
        if self.stack not in STACKS:
            raise ValueError(f"stack: must be one of {STACKS}, got {self.stack!r}")

    @property
    def frame_dim(self) -> int:
        return NUM_JOINTS if self.stack == "q" else NUM_JOINTS + 6

    @property
    def state_dim(self) -> int:
        return self.history * self.frame_dim

    def to_dict(self) -> dict:
        return asdict(self)


def frame_vector(q: np.ndarray, contact_forces_n=None, roll_pitch_rad=None, stack: str = "q") -> np.ndarray:
    """One stacked frame: q (12,), or q + contact flags (4,) + (roll, pitch) for the better stack."""
    q = np.asarray(q, dtype=float).reshape(NUM_JOINTS)
    if stack == "q":
        return q
    flags = (np.asarray(contact_forces_n, dtype=float).reshape(4) >= CONTACT_THRESHOLD_N).astype(float)
    return np.concatenate([q, flags, np.asarray(roll_pitch_rad, dtype=float).reshape(2)])


class JointStack:
    """The last `history` frames (frame_vector) at the decision grid, oldest first; before the first
    `history` pushes the oldest known frame fills the missing ones (a robot standing still)."""

    def __init__(self, history: int = 4, frame_dim: int = NUM_JOINTS):
        self.history, self.frame_dim = int(history), int(frame_dim)
        self.frames: list[np.ndarray] = []

    def reset(self, q: np.ndarray | None = None) -> None:
        self.frames = []
        if q is not None:
            self.push(q)

    def push(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=float).reshape(self.frame_dim)
        if not np.isfinite(q).all():
            raise ValueError("JointStack.push: q must be finite")
        self.frames = (self.frames + [q.copy()])[-self.history:]

    def vector(self) -> np.ndarray:
        """(history * 12,) float32, oldest first."""
        if not self.frames:
            raise ValueError("JointStack.vector: no frame pushed yet")
        pad = [self.frames[0]] * (self.history - len(self.frames))
        return np.concatenate(pad + self.frames).astype(np.float32)


def clamp_to_workspace(q_want: np.ndarray, controller) -> tuple[np.ndarray, np.ndarray]:
    """Steps 3-5 of the module doc: (q_target (12,), p_base_feet (4, 3) the FK of q_want).
    `controller` is a gait.controller.StepController (its _ik_clamped and joint limits)."""
    q_want = np.asarray(q_want, dtype=float).reshape(NUM_JOINTS)
    p_base_feet = fk_all(q_want, controller.model)
    q = np.empty(NUM_JOINTS)
    for leg in range(NUM_LEGS):
        q[3 * leg:3 * leg + 3] = controller._ik_clamped(p_base_feet[leg], leg)
    return np.clip(q, controller.q_lo, controller.q_hi), p_base_feet


class JointExecutor:
    """Stateful steps 1-5 of the module doc; reset(q) at the episode start (q = the standing
    command), then target(q_meas, dq) once per decision."""

    def __init__(self, config: JointModeConfig = JointModeConfig(), model: RobotModel = ANYMAL_B):
        from gail_footstep.gait.controller import StepController  # core, no ROS

        self.config = config
        self.controller = StepController(model=model)
        self.q_cmd: np.ndarray | None = None
        self.dq_prev = np.zeros(NUM_JOINTS)
        self.last_p_base_feet: np.ndarray | None = None

    def reset(self, q_cmd: np.ndarray) -> None:
        self.q_cmd = np.asarray(q_cmd, dtype=float).reshape(NUM_JOINTS).copy()
        self.dq_prev = np.zeros(NUM_JOINTS)

    def target(self, q_meas: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The next joint position target (12,) [rad]; a non-finite dq holds the previous target."""
        q_meas = np.asarray(q_meas, dtype=float).reshape(NUM_JOINTS)
        if self.q_cmd is None:
            self.reset(q_meas)
        dq = np.asarray(dq, dtype=float).reshape(NUM_JOINTS)
        if not np.isfinite(dq).all():
            return self.q_cmd.copy()
        c = self.config
        dq = np.clip(dq, -c.max_abs_delta_rad, c.max_abs_delta_rad)
        dq = (1.0 - c.smoothing) * dq + c.smoothing * self.dq_prev
        self.dq_prev = dq
        anchor = q_meas if c.anchor == "measured" else self.q_cmd
        self.q_cmd, self.last_p_base_feet = clamp_to_workspace(anchor + dq, self.controller)
        return self.q_cmd.copy()


def interpolate_targets(q_from: np.ndarray, q_to: np.ndarray, n_ticks: int) -> np.ndarray:
    """(n_ticks, 12): q_from + (k + 1) / n_ticks (q_to - q_from), k = 0..n_ticks-1 (ends at q_to)."""
    s = (np.arange(1, int(n_ticks) + 1, dtype=float) / int(n_ticks))[:, None]
    return np.asarray(q_from, dtype=float)[None, :] + s * (np.asarray(q_to, dtype=float) - q_from)[None, :]
