"""The step controller's parameters (ControllerConfig) and counters (ControllerStats).

The swing (gait/swing.py) and the crawl (gait/crawl.py) have their own configs; the controller
itself is gait/controller.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ControllerConfig:
    """Step controller parameters (the swing and crawl parts have their own configs)."""

    contact_threshold_n: float = 2.0
    """A foot is in contact when its normal force is at least this [N] ("non-zero")."""
    early_contact_phase: float = 0.75
    """A contact after this fraction of the swing duration is a touchdown [-]."""
    early_contact_radius_m: float = 0.03
    """A contact this close (horizontally) to the target is a touchdown at any phase [m]."""
    touchdown_search_depth_m: float = 0.08
    """After the spline ends the foot keeps going into the surface up to this depth [m]."""
    touchdown_search_speed_m_s: float = 0.1
    """Speed of that search [m/s]."""
    swing_timeout_margin_s: float = 0.5
    """Extra time after the search before a step is ended on time-out [s]."""
    stance_press_m: float = 0.005
    """A touched-down foot is held this much below its contact position (keeps it loaded) [m]."""
    stance_search_speed_m_s: float = 0.05
    """A stance foot (not the leg the current shift or swing is for) that reads no contact is
    pressed down at this speed, up to stance_search_depth_m below where it is held, until it
    reads contact again. On a steep climb the base can rise several cm during a pre-swing shift
    with the legs near full extension; feet held where they touched down then hang above their
    treads, the robot stands on too few loaded feet and rolls over when the next leg lifts.
    Reset to 0 when the foot is re-anchored at its measured position [m/s]."""
    stance_search_depth_m: float = 0.03
    """Most extra press of that search below the held stance position [m]."""
    settle_s: float = 0.15
    """Four-foot stance after each touchdown [s]."""
    support_wait_s: float = 1.0
    """Longest wait after a shift for the measured CoM to be inside the support triangle [s]."""
    max_step_length_m: float = 0.45
    """Longer steps are shortened to this [m]."""
    min_step_length_m: float = 0.02
    """Targets closer than this to the foot are not swung [m]. A foot the planner keeps is sent
    at its position when the set was planned; stance feet slide up to ~1.5 cm during a set, and
    a "step" of that slip would still run the full pre-swing shift, a needless shift that can
    end in a fall on a descent."""
    riser_tolerance_m: float = 0.01
    """A target's sphere bottom this far below the terrain surface is "inside a riser" [m]."""
    stance_search_relative: bool = True
    """The stance search presses a foot only relative to the other stance feet (the least-pressed
    one is at 0). Rocking on two diagonal feet unloads every foot in turn; pressing each the full
    stance_search_depth_m lifts the base that much above its command, which on a steep climb,
    with the legs near full extension, ends in a fall [-]."""
    settle_contact_wait_s: float = 0.0
    """After settle_s the next leg waits up to this long for all four feet to read contact (0:
    it does not wait). It is meant for a hind foot that lands hard and bounces the robot onto one
    foot: the next leg's shift is then planned from (and re-anchored at) that one loaded foot
    while the others have slipped and the base is off its commanded yaw. Off by default: on steep
    flights the expert falls more often with the wait than without [s]."""
    end_set_on_refusal: bool = True
    """A set in which a step is refused (the foot kept, or the step shortened) ends after that
    leg: the planner replans from the feet as they stand. The legs after it were planned for a
    stance that did not happen: after a refused hind step (its shift would put a front foot out
    of reach) the front foot on that side can go on far ahead of its hind foot, and no later set
    brings the hind foot up (a stall)."""
    survey_pitch_rad: float = 0.25
    """Start-up survey: before the first set the trunk pitches nose-down by this much and back
    (feet held), so the fixed push-broom laser (pitched 0.8 rad down, its line ~0.4 m ahead of
    the front feet when standing) sweeps the ground between and ahead of the front feet. Without
    it those cells are never scanned (the line only moves forward as the robot walks), and a
    downward edge just ahead of the start stance lies inside that band. 0.25 rad with
    survey_lower_m puts the line ~0.12 m ahead of the nominal front feet (survey_pose). 0 = no
    survey [rad]."""
    survey_lower_m: float = 0.05
    """The base is lowered this much during the survey (the hind legs would otherwise extend
    past reach at the pitch) [m]."""
    survey_duration_s: float = 3.0
    """Down and back up again, a raised cosine in time (zero velocity at both ends) [s]."""

    def __post_init__(self) -> None:
        for name in (
            "contact_threshold_n",
            "early_contact_radius_m",
            "touchdown_search_depth_m",
            "touchdown_search_speed_m_s",
            "swing_timeout_margin_s",
            "stance_press_m",
            "stance_search_speed_m_s",
            "stance_search_depth_m",
            "settle_s",
            "support_wait_s",
            "max_step_length_m",
            "min_step_length_m",
            "riser_tolerance_m",
            "survey_lower_m",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")
        if not self.contact_threshold_n > 0.0:
            raise ValueError(f"contact_threshold_n: must be > 0, got {self.contact_threshold_n}")
        if not self.touchdown_search_speed_m_s > 0.0:
            raise ValueError(f"touchdown_search_speed_m_s: must be > 0, got {self.touchdown_search_speed_m_s}")
        if not 0.0 <= self.early_contact_phase <= 1.0:
            raise ValueError(f"early_contact_phase: must be in [0, 1], got {self.early_contact_phase}")
        if not (np.isfinite(self.survey_pitch_rad) and 0.0 <= self.survey_pitch_rad <= 0.6):
            raise ValueError(f"survey_pitch_rad: must be in [0, 0.6], got {self.survey_pitch_rad}")
        if self.survey_pitch_rad > 0.0 and not (np.isfinite(self.survey_duration_s) and self.survey_duration_s > 0.0):
            raise ValueError(f"survey_duration_s: must be finite and > 0 with a survey, got {self.survey_duration_s}")


@dataclass
class ControllerStats:
    """Counters for logs and tests."""

    touchdowns: int = 0
    early_touchdowns: int = 0
    timeouts: int = 0
    ignored_contacts: int = 0
    support_waits_expired: int = 0
    settle_waits_expired: int = 0
    refused_targets: int = 0
    shortened_targets: int = 0
    ik_fallbacks: int = 0
    skipped_steps: int = 0
    cut_sets: int = 0
    survey_pitch_rad: float = 0.0
    """The start-up survey's pitch as run (0: none; less than configured when halved for reach)."""
    refusals: list = field(default_factory=list)
