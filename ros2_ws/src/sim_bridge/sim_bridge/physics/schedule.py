"""Which outputs fall due after which physics step: integer step counting, no float drift.

Every output (the clock, the robot state, the laser scan) has a period that is a whole number of
physics steps, so "due at step k" is simply `k % period == 0`. The simulator's clients (sim_node,
the benchmark) step the physics in chunks from one due step to the next and read what is due there.
"""

from __future__ import annotations


def period_steps(rate_hz: float, time_step_s: float, name: str) -> int:
    """Period of an output of `rate_hz` in physics steps of `time_step_s`; it must divide exactly.

    Raises ValueError naming `name` when 1 / (rate_hz * time_step_s) is not a positive integer.
    """
    if not rate_hz > 0.0:
        raise ValueError(f"{name}: rate must be > 0 Hz, got {rate_hz}")
    ratio = 1.0 / (rate_hz * time_step_s)
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-6 * ratio:
        raise ValueError(
            f"{name}: {rate_hz} Hz is not the physics rate {1.0 / time_step_s:g} Hz divided by a whole number"
        )
    return steps


class OutputSchedule:
    """Step chunks between due outputs.

    `periods` maps output names to periods in physics steps. `next_chunk(k)` answers, for a
    simulator at step count k, how many steps to take to reach the next step at which at least
    one output is due, and the names due there.
    """

    def __init__(self, periods: dict[str, int]):
        if not periods or any(p < 1 for p in periods.values()):
            raise ValueError(f"periods must be >= 1 step each, got {periods}")
        self.periods = dict(periods)
        self._items = tuple(self.periods.items())

    def next_chunk(self, step_count: int) -> tuple[int, tuple[str, ...]]:
        # Next due step: the smallest multiple of any period strictly after step_count.
        target = min((step_count // p + 1) * p for _, p in self._items)
        due = tuple(name for name, p in self._items if target % p == 0)
        return target - step_count, due
