"""The desired base motion between stances: the shift's pose along the way and the start-up
survey's pose (gait/controller.py runs them; gait/crawl.py fits the poses at each end).

Units: metres, radians; world frame `odom`.
"""

from __future__ import annotations

import numpy as np

from gail_footstep.gait.controller_config import ControllerConfig
from sim_bridge.robot.kinematics import ik_leg
from sim_bridge.robot.model import ANYMAL_B, NUM_LEGS, RobotModel
from sim_bridge.robot.transforms import rot_y


def smoothstep(s: float) -> float:
    """3 s^2 - 2 s^3 on s clipped to [0, 1]: 0 and 1 at the ends, zero slope at both."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def slerp_R(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation R0 exp(s log(R0^T R1)) (Rodrigues)."""
    dR = R0.T @ R1
    cos_a = np.clip(0.5 * (np.trace(dR) - 1.0), -1.0, 1.0)
    a = float(np.arccos(cos_a))
    if a < 1e-9:
        return R0.copy()
    w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2.0 * np.sin(a))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    b = s * a
    return R0 @ (np.eye(3) + np.sin(b) * K + (1.0 - np.cos(b)) * K @ K)


def shift_pose(
    p_from: np.ndarray, R_from: np.ndarray, p_to: np.ndarray, R_to: np.ndarray, u: float
) -> tuple[np.ndarray, np.ndarray]:
    """The desired base pose at fraction u (0..1) of a shift: smoothstep s(u) in x, y and
    orientation; the height leads on a climb (done at 60 % of the shift, s(u / 0.6)) and lags on a
    descent (starts at 40 %, s((u - 0.4) / 0.6)), so the base origin crosses a riser high, as the
    fall rule (0.25 m above the terrain right below it) needs."""
    s = smoothstep(u)
    p = p_from + s * (p_to - p_from)
    dz = p_to[2] - p_from[2]
    s_z = smoothstep(u / 0.6) if dz > 0.0 else smoothstep((u - 0.4) / 0.6)
    p[2] = p_from[2] + s_z * dz
    return p, slerp_R(R_from, R_to, s)


def survey_pose(
    p_base: np.ndarray,
    R_base: np.ndarray,
    p_world_feet: np.ndarray,
    config: ControllerConfig,
    model: RobotModel = ANYMAL_B,
    tries: int = 4,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The start-up survey's lowest pose: R_to = R_base R_y(theta) (nose down about the trunk's own
    y axis: R_y(+theta) takes x to (cos, 0, -sin)), p_to = p_base - (0, 0, d), with
    (theta, d) = (survey_pitch_rad, survey_lower_m) halved until every foot (4, 3) is in reach
    of the IK at that pose (at most `tries` times). Returns (p_to, R_to, theta); theta = 0 (and
    the pose unchanged) when the survey is off or no pose within `tries` halvings is reachable."""
    theta, d = float(config.survey_pitch_rad), float(config.survey_lower_m)
    p_base, R_base = np.asarray(p_base, dtype=float), np.asarray(R_base, dtype=float)
    for _ in range(tries if theta > 0.0 else 0):
        R_to = R_base @ rot_y(theta)
        p_to = p_base - np.array([0.0, 0.0, d])
        p_feet_base = (np.asarray(p_world_feet, dtype=float) - p_to) @ R_to  # rows R_to^T (p - p_to)
        if all(ik_leg(p_feet_base[leg], leg, model).ok for leg in range(NUM_LEGS)):
            return p_to, R_to, theta
        theta, d = 0.5 * theta, 0.5 * d
    return p_base.copy(), R_base.copy(), 0.0


def survey_fraction(u: float) -> float:
    """Fraction of the survey pose at time fraction u of the survey: (1 - cos 2 pi u) / 2, 0 at
    both ends and 1 at u = 1/2, zero velocity at the ends and at the bottom."""
    u = min(max(u, 0.0), 1.0)
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * u))


def angle_between(R0: np.ndarray, R1: np.ndarray) -> float:
    """The rotation angle of R0^T R1 [rad]: arccos((tr(R0^T R1) - 1) / 2)."""
    return float(np.arccos(np.clip(0.5 * (np.trace(R0.T @ R1) - 1.0), -1.0, 1.0)))
