"""Wall time per stage of a node's loop, for the lockstep tick profile (docs/BENCHMARKS.md).

A node adds the wall seconds of each stage as it runs (`add`), counts its ticks (`tick`), and
reports per tick: the mean over the run and the p95 over the last `window` values of each stage
[ms]. The stages of one tick need not be contiguous or exhaustive; a stage that runs several
times per tick (a callback per input) sums into its tick's value. Pure Python, no ROS: the nodes
publish `key_values()` on /diagnostics (sim_bridge.nodes.diagnostics) and log `line()` at exit.

    t_tick = sum over stages s of the stage's time in that tick; mean_ms[s] = 1e3 * total_s[s] / ticks
"""

from __future__ import annotations

import numpy as np


class StageTimes:
    """Per-tick wall time of named stages (module doc)."""

    def __init__(self, stages: tuple[str, ...] | list[str], window: int = 4096):
        if not stages or len(set(stages)) != len(stages):
            raise ValueError(f"stages: expected distinct names, got {stages!r}")
        if window < 1:
            raise ValueError(f"window: must be >= 1, got {window}")
        self.stages = tuple(stages)
        self.window = int(window)
        self.ticks = 0
        self.total_s = dict.fromkeys(self.stages, 0.0)
        self._current = dict.fromkeys(self.stages, 0.0)
        self._recent = {s: np.zeros(self.window) for s in self.stages}

    def add(self, stage: str, seconds: float) -> None:
        """Count `seconds` of wall time to `stage` in the current tick."""
        self._current[stage] += seconds
        self.total_s[stage] += seconds

    def tick(self) -> None:
        """Close the current tick: its stage sums go into the recent window."""
        k = self.ticks % self.window
        for s in self.stages:
            self._recent[s][k] = self._current[s]
            self._current[s] = 0.0
        self.ticks += 1

    def summary(self) -> dict[str, tuple[float, float]]:
        """stage -> (mean [ms per tick] over the run, p95 [ms] over the last `window` ticks)."""
        n = min(self.ticks, self.window)
        return {
            s: (1e3 * self.total_s[s] / self.ticks if self.ticks else 0.0,
                1e3 * float(np.percentile(self._recent[s][:n], 95)) if n else 0.0)
            for s in self.stages
        }

    def key_values(self) -> list[tuple[str, str]]:
        """[("ticks", N), ("<stage> mean_ms", ...), ("<stage> p95_ms", ...), ...] as strings."""
        out = [("ticks", str(self.ticks))]
        for s, (mean, p95) in self.summary().items():
            out += [(f"{s} mean_ms", f"{mean:.4f}"), (f"{s} p95_ms", f"{p95:.4f}")]
        return out

    def line(self) -> str:
        """One log line: 'N ticks; physics 0.41 ms (p95 0.52), ...'."""
        parts = [f"{s} {mean:.3f} ms (p95 {p95:.3f})" for s, (mean, p95) in self.summary().items()]
        return f"{self.ticks} ticks; " + ", ".join(parts)
