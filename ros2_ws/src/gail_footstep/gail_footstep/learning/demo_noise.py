"""Demonstrations with the noise of a person's (core: numpy only).

A person picking footholds on the teaching page is neither precise nor consistent: a foothold lands
a few centimetres from where the scripted expert would put it, and now and then a leg that could
step is kept. perturb_actions gives the expert's labels that noise, to measure what it costs a
learned policy (`gail-footstep perturb`, docs/RESULTS.md):
- each stepping leg (|dx| >= KEEP_DX_M) is kept with probability keep_prob: its action becomes
  (0, 0), the foot stays;
- otherwise its dx moves by s * u, s = +-1 with equal odds, u ~ U(noise_min_m, noise_max_m): a
  foothold 2-4 cm off, the dz left as it is (the policy's target z comes from the map);
- a leg the expert kept stays kept (a person keeps what needs no step).
Only the labels change: the states are the expert's episodes, not the states a noisy person's own
footholds would have led to.
Arrays: action (N, 8) = (dx, dz) per leg LF RF LH RH [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.learning.footholds import KEEP_DX_M


@dataclass(frozen=True)
class NoiseConfig:
    """The noise of a person's footholds (module doc)."""

    noise_min_m: float = 0.02
    """Least offset of a perturbed foothold in x [m]."""
    noise_max_m: float = 0.04
    """Largest offset [m]."""
    keep_prob: float = 0.15
    """Probability that a stepping leg is kept instead [-]."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.noise_min_m <= self.noise_max_m <= 0.2:
            raise ValueError(f"noise: need 0 <= noise_min_m <= noise_max_m <= 0.2 m, got "
                             f"{self.noise_min_m}, {self.noise_max_m}")
        if not 0.0 <= self.keep_prob <= 1.0:
            raise ValueError(f"keep_prob: must be in [0, 1], got {self.keep_prob}")


def perturb_actions(action: np.ndarray, rng: np.random.Generator, config: NoiseConfig = NoiseConfig()
                    ) -> tuple[np.ndarray, dict]:
    """(noisy actions (N, 8), counts {"legs_stepping", "kept", "moved"}) of the expert's (N, 8)."""
    a = np.asarray(action, dtype=np.float64).reshape(-1, 4, 2).copy()
    stepping = np.abs(a[:, :, 0]) >= KEEP_DX_M
    keep = stepping & (rng.random(stepping.shape) < config.keep_prob)
    offset = rng.choice((-1.0, 1.0), size=stepping.shape) * rng.uniform(config.noise_min_m, config.noise_max_m,
                                                                       size=stepping.shape)
    move = stepping & ~keep
    a[:, :, 0] += np.where(move, offset, 0.0)
    a[keep] = 0.0
    counts = {"legs_stepping": int(stepping.sum()), "kept": int(keep.sum()), "moved": int(move.sum())}
    return a.reshape(-1, 8).astype(np.asarray(action).dtype), counts
