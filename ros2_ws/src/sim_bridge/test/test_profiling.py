"""sim_bridge.profiling.StageTimes against hand-computed per-tick figures."""

from __future__ import annotations

import pytest

from sim_bridge.profiling import StageTimes


def test_stage_times_sum_within_a_tick_and_average_over_ticks():
    p = StageTimes(("physics", "wait"), window=2)
    # tick 0: physics 1 ms + 2 ms (two chunks), wait 4 ms; tick 1: physics 3 ms; tick 2: wait 10 ms
    p.add("physics", 0.001)
    p.add("physics", 0.002)
    p.add("wait", 0.004)
    p.tick()
    p.add("physics", 0.003)
    p.tick()
    p.add("wait", 0.010)
    p.tick()
    s = p.summary()
    # means over the 3 ticks: physics (3 + 3 + 0) / 3 = 2 ms, wait (4 + 0 + 10) / 3 = 4.667 ms
    assert s["physics"][0] == pytest.approx(2.0) and s["wait"][0] == pytest.approx(14.0 / 3.0)
    # the window holds the last 2 ticks: physics [0 (tick 2), 3 (tick 1)] -> p95 = 0 + 0.95 * 3 = 2.85 ms
    assert s["physics"][1] == pytest.approx(2.85) and s["wait"][1] == pytest.approx(9.5)
    assert p.key_values()[:3] == [("ticks", "3"), ("physics mean_ms", "2.0000"), ("physics p95_ms", "2.8500")]
    assert p.line().startswith("3 ticks; physics 2.000 ms (p95 2.850), wait 4.667 ms")


def test_stage_times_refuse_bad_stages_and_report_zero_before_a_tick():
    with pytest.raises(ValueError):
        StageTimes(("a", "a"))
    with pytest.raises(ValueError):
        StageTimes(("a",), window=0)
    assert StageTimes(("a",)).summary() == {"a": (0.0, 0.0)}
