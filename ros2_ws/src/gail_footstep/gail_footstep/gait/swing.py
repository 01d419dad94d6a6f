"""Free-gait swing trajectories: knots of a profile, segment timing, a cubic Hermite spline.

Reproduces the reference step executor (shared/reference/free_gait.md, leggedrobotics/free_gait
`FootstepCompleter` / `Footstep::generateProfile...`):

- knots of a profile, with "top" = max(z_start, z_target, z_obstacle) + height:
    straight  : start -> target
    triangle  : start -> (xy midpoint, top) -> target
    square    : start -> (start xy, top) -> (target xy, top) -> target
    trapezoid : start -> (10 % point, z_start + h) -> (midpoint, top) -> (90 % point, z_target + h)
                -> target
  (for the trapezoid the 10 % / 90 % knots are lifted to the top as well when an obstacle between
  start and target is higher, so the foot never passes through it).
- segment i lasts |knot_{i+1} - knot_i| / average_velocity; when the sum is below the minimum
  duration every segment is stretched by the same factor.
- a cubic Hermite spline through the knots; inner tangents are Catmull-Rom,
  m_i = (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1}); the start tangent is liftoff_speed upward
  (along +z, the foot was in support), the end tangent touchdown_speed into the surface
  (-surface_normal).

All positions are foot-sphere centres in one fixed frame (`odom`), metres; times in seconds from
the start of the swing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PROFILES = ("straight", "triangle", "square", "trapezoid")


@dataclass(frozen=True)
class SwingConfig:
    """Swing trajectory parameters (free gait defaults except where noted)."""

    profile: str = "square"
    """One of PROFILES. free gait's default is "triangle"; "square" keeps the foot clear of risers
    and nosings on stairs (the foot rises vertically before it moves forward)."""
    height_m: float = 0.08
    """Clearance of the apex above max(z_start, z_target, z_obstacle) [m]."""
    average_velocity_m_s: float = 0.65
    """Average foot speed along the knot polyline [m/s]."""
    liftoff_speed_m_s: float = 0.1
    """Start tangent, straight up [m/s]."""
    touchdown_speed_m_s: float = 0.2
    """End tangent, into the surface [m/s]."""
    min_duration_s: float = 0.45
    """Lower bound of the whole swing's duration [s]."""
    trapezoid_fraction: float = 0.1
    """Where along start->target the trapezoid's shoulder knots lie (fraction, 0..0.5)."""
    lift_along_trunk: float = 0.0
    """The square profile lifts and lowers the foot along up = normalize((1 - f) e_z + f z_trunk)
    with this f, z_trunk the trunk's z axis in the world (not free gait: it lifts along world z).
    On a stair the trunk is pitched ~0.5 rad; a foot lifted straight up in world z comes within
    ~0.1 m of its hip (hind leg climbing) and out of reach mid-swing; along the trunk's z axis
    it keeps its base-frame x and the top segment follows the flight [-]."""

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ValueError(f"profile: {self.profile!r} is not one of {PROFILES}")
        for name in ("height_m", "liftoff_speed_m_s", "touchdown_speed_m_s"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be finite and >= 0, got {getattr(self, name)}")
        if not self.average_velocity_m_s > 0.0:
            raise ValueError(f"average_velocity_m_s: must be > 0, got {self.average_velocity_m_s}")
        if not self.min_duration_s > 0.0:
            raise ValueError(f"min_duration_s: must be > 0, got {self.min_duration_s}")
        if not 0.0 <= self.lift_along_trunk <= 1.0:
            raise ValueError(f"lift_along_trunk: must be in [0, 1], got {self.lift_along_trunk}")
        if not 0.0 < self.trapezoid_fraction < 0.5:
            raise ValueError(f"trapezoid_fraction: must be in (0, 0.5), got {self.trapezoid_fraction}")


def swing_knots(
    p_start: np.ndarray,
    p_target: np.ndarray,
    profile: str,
    height_m: float,
    z_obstacle_m: float = -np.inf,
    trapezoid_fraction: float = 0.1,
    up: np.ndarray = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """Knots (K, 3) of a swing profile from p_start (3,) to p_target (3,).

    z_obstacle_m: the highest foot-centre height the swing must pass over between start and target
    (e.g. a nosing plus the foot radius); the apex is at max(z_start, z_target, z_obstacle) + height.
    up (3,), square profile only: the direction of the lift and of the final descent (unit, up_z >
    0): the inner knots are start + a up and target + b up with a = (top - z_start) / up_z,
    b = (top - z_target) / up_z, so both lie at z = top (up = e_z: free gait's square).
    """
    p0 = np.asarray(p_start, dtype=float)
    p1 = np.asarray(p_target, dtype=float)
    z_top = max(p0[2], p1[2], z_obstacle_m) + height_m
    if profile == "straight":
        return np.stack([p0, p1])
    if profile == "triangle":
        mid = 0.5 * (p0 + p1)
        return np.stack([p0, [mid[0], mid[1], z_top], p1])
    if profile == "square":
        u = np.asarray(up, dtype=float)
        u = u / np.linalg.norm(u)
        if not u[2] > 0.1:
            raise ValueError(f"up: must point upward (z > 0.1 after normalising), got {u.tolist()}")
        return np.stack([p0, p0 + (z_top - p0[2]) / u[2] * u, p1 + (z_top - p1[2]) / u[2] * u, p1])
    if profile == "trapezoid":
        f = trapezoid_fraction
        a = p0 + f * (p1 - p0)
        b = p0 + (1.0 - f) * (p1 - p0)
        mid = 0.5 * (p0 + p1)
        # free gait lifts the shoulders by h over their own end; never below an obstacle's top.
        z_a = max(p0[2] + height_m, z_obstacle_m + height_m if np.isfinite(z_obstacle_m) else -np.inf)
        z_b = max(p1[2] + height_m, z_obstacle_m + height_m if np.isfinite(z_obstacle_m) else -np.inf)
        return np.stack([p0, [a[0], a[1], z_a], [mid[0], mid[1], z_top], [b[0], b[1], z_b], p1])
    raise ValueError(f"profile: {profile!r} is not one of {PROFILES}")


def knot_times(knots: np.ndarray, average_velocity_m_s: float, min_duration_s: float) -> np.ndarray:
    """Times (K,) of the knots: t_0 = 0, t_{i+1} - t_i = |k_{i+1} - k_i| / v, scaled up uniformly
    so that t_{K-1} >= min_duration_s. A zero-length swing lasts min_duration_s, evenly split."""
    seg = np.linalg.norm(np.diff(knots, axis=0), axis=1) / average_velocity_m_s
    total = float(seg.sum())
    if total <= 1e-9:
        seg = np.full(len(seg), min_duration_s / max(len(seg), 1))
    elif total < min_duration_s:
        seg = seg * (min_duration_s / total)
    return np.concatenate([[0.0], np.cumsum(seg)])


def hermite_tangents(
    knots: np.ndarray, times: np.ndarray, v_start: np.ndarray, v_end: np.ndarray
) -> np.ndarray:
    """Tangents (K, 3): v_start, Catmull-Rom (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1}) inside, v_end."""
    m = np.zeros_like(knots, dtype=float)
    m[0] = v_start
    m[-1] = v_end
    for i in range(1, len(knots) - 1):
        m[i] = (knots[i + 1] - knots[i - 1]) / (times[i + 1] - times[i - 1])
    return m


class SwingTrajectory:
    """A cubic Hermite spline p(t) through knots at times with tangents (all (K, 3) / (K,)).

    On segment [t_i, t_{i+1}] with h = t_{i+1} - t_i and s = (t - t_i) / h:
      p(t) = h00(s) p_i + h10(s) h m_i + h01(s) p_{i+1} + h11(s) h m_{i+1}
      h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2.
    Before t=0 it holds the start, after the end it holds the target.
    """

    def __init__(self, knots: np.ndarray, times: np.ndarray, tangents: np.ndarray):
        self.knots = np.asarray(knots, dtype=float)
        self.times = np.asarray(times, dtype=float)
        self.tangents = np.asarray(tangents, dtype=float)
        if not (len(self.knots) == len(self.times) == len(self.tangents) >= 2):
            raise ValueError("knots, times and tangents must have the same length >= 2")

    @classmethod
    def plan(
        cls,
        p_start: np.ndarray,
        p_target: np.ndarray,
        config: SwingConfig,
        z_obstacle_m: float = -np.inf,
        surface_normal: np.ndarray = (0.0, 0.0, 1.0),
        liftoff: bool = True,
        z_trunk: np.ndarray = (0.0, 0.0, 1.0),
    ) -> "SwingTrajectory":
        """The free-gait swing for one footstep. liftoff=False (the leg was not in support) starts
        with a zero tangent. z_trunk (3,): the trunk's z axis in the world (see lift_along_trunk)."""
        f = config.lift_along_trunk
        up = (1.0 - f) * np.array([0.0, 0.0, 1.0]) + f * np.asarray(z_trunk, dtype=float)
        knots = swing_knots(
            p_start, p_target, config.profile, config.height_m, z_obstacle_m, config.trapezoid_fraction, up
        )
        times = knot_times(knots, config.average_velocity_m_s, config.min_duration_s)
        n = np.asarray(surface_normal, dtype=float)
        n = n / np.linalg.norm(n)
        v_start = np.array([0.0, 0.0, config.liftoff_speed_m_s]) if liftoff else np.zeros(3)
        v_end = -config.touchdown_speed_m_s * n
        return cls(knots, times, hermite_tangents(knots, times, v_start, v_end))

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    def _segment(self, t: float) -> tuple[int, float, float]:
        i = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        h = self.times[i + 1] - self.times[i]
        return i, h, (t - self.times[i]) / h

    def position(self, t: float) -> np.ndarray:
        """p(t) (3,)."""
        if t <= 0.0:
            return self.knots[0].copy()
        if t >= self.duration_s:
            return self.knots[-1].copy()
        i, h, s = self._segment(t)
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        return (
            h00 * self.knots[i] + h10 * h * self.tangents[i] + h01 * self.knots[i + 1] + h11 * h * self.tangents[i + 1]
        )

    def velocity(self, t: float) -> np.ndarray:
        """dp/dt (3,); zero outside [0, duration]."""
        if t < 0.0 or t > self.duration_s:
            return np.zeros(3)
        i, h, s = self._segment(min(t, self.duration_s - 1e-12))
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        return (d00 * self.knots[i] + d01 * self.knots[i + 1]) / h + d10 * self.tangents[i] + d11 * self.tangents[i + 1]
