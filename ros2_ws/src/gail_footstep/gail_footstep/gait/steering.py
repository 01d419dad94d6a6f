"""The lateral steering rule of the crawl: each set of steps moves the stance's reference back
toward the course centre line y = 0 and heading yaw = 0, a bounded fraction per set.

    y_ref = mean_i y_i,  y' = y_ref - clip(lateral_gain y_ref, +-max_lateral_step_m),
    yaw' = yaw - clip(yaw_gain yaw, +-max_yaw_step_rad).

The scripted expert places its stance on (y', yaw'), and the learned policy's footholds take their
y from the same rule (the policy learns x and z, the report's action). Units: metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SteeringConfig:
    """Gains and limits of the steering rule (module doc)."""

    lateral_gain: float = 0.5
    """Fraction of the stance's y offset removed per set [-]."""
    max_lateral_step_m: float = 0.06
    """Most sideways correction per set [m]."""
    yaw_gain: float = 0.5
    """Fraction of the base's yaw removed per set [-]."""
    max_yaw_step_rad: float = 0.12
    """Most yaw correction per set [rad]."""

    def __post_init__(self) -> None:
        for name in ("lateral_gain", "yaw_gain"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must be in [0, 1], got {getattr(self, name)}")
        for name in ("max_lateral_step_m", "max_yaw_step_rad"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")


def steering_reference(
    p_world_feet: np.ndarray, yaw_rad: float, config: SteeringConfig = SteeringConfig()
) -> tuple[float, float]:
    """(y' [m], yaw' [rad]) of the next stance from the feet (4, 3) and the base yaw (module doc)."""
    y_ref = float(np.mean(np.asarray(p_world_feet, dtype=float)[:, 1]))
    dy = -float(np.clip(config.lateral_gain * y_ref, -config.max_lateral_step_m, config.max_lateral_step_m))
    dyaw = -float(np.clip(config.yaw_gain * yaw_rad, -config.max_yaw_step_rad, config.max_yaw_step_rad))
    return y_ref + dy, yaw_rad + dyaw
