"""The step controller's stance: the search that presses an unloaded stance foot down, and the
re-anchoring of the held feet at their measured positions before each leg (gait/controller.py).

StanceHold is a mixin of StepController: it reads and writes the controller's held feet
(p_world_stance), their presses (stance_search_m) and the desired base (p_des).
"""

from __future__ import annotations

import numpy as np

from sim_bridge.robot.model import NUM_LEGS


class StanceHold:
    """The stance search and re-anchoring of StepController (module doc)."""

    def _stance_search(self, t: float, contact: np.ndarray) -> None:
        """Press each unloaded stance foot down: d_leg += stance_search_speed * dt while it reads
        no contact (capped at stance_search_depth_m); held while it reads contact. The leg the
        current shift or swing is for is exempt (it unloads by design). stance_search_relative:
        then d_leg -= min over those legs of d, so the least-pressed one is at 0."""
        dt = 0.0 if self._t_last is None else max(t - self._t_last, 0.0)
        self._t_last = t
        active = self.phase.leg if self.phase.name in ("shift", "swing") else -1
        cfg = self.config
        others = [leg for leg in range(NUM_LEGS) if leg != active]
        for leg in others:
            if not contact[leg]:
                self.stance_search_m[leg] = min(
                    self.stance_search_m[leg] + cfg.stance_search_speed_m_s * dt, cfg.stance_search_depth_m
                )
        if cfg.stance_search_relative:
            # Only the press of one foot relative to the others moves load between them; a press
            # common to every stance foot only lifts the base (see the config's docstring).
            self.stance_search_m[others] -= float(np.min(self.stance_search_m[others]))

    def _reanchor(self, p_world_feet: np.ndarray, contact: np.ndarray) -> None:
        """Stance feet := measured positions of the loaded feet; the desired base moves by their
        mean slip so the stance commands do not jump (a whole-body slide is absorbed exactly).

        Leg i was commanded to c_i = h_i - d_i z (held point h_i, stance-search press d_i) and is
        held at h'_i = m_i - press z afterwards (m_i measured); its base-frame command is
        unchanged when p_des moves by h'_i - c_i = m_i - h_i - (press - d_i) z, averaged over the
        legs. Without the d_i term a 3 cm press would drop out at once: the base would fall 3 cm
        in one tick and hop, all four feet off the ground. The slip's yaw is not fitted: a robot
        that yawed on slipping feet is commanded back toward its desired yaw."""
        legs = [i for i in range(NUM_LEGS) if contact[i]]
        if not legs:
            return
        held_cmd = self.p_world_stance[legs] - np.outer(self.stance_search_m[legs], [0.0, 0.0, 1.0])
        new_held = p_world_feet[legs] - np.array([0.0, 0.0, self.config.stance_press_m])
        self.p_des = self.p_des + (new_held - held_cmd).mean(axis=0)
        self.p_world_stance[legs] = new_held
        self.stance_search_m[legs] = 0.0
