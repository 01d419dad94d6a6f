"""The stance guard (learning.stance_guard): the staircase it fits to a map, against hand values, and
what it does to learned footholds on a map of a known world."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gail_footstep.expert.planner import ExpertPlanner
from gail_footstep.learning.map_profile import band_profile, merge_dips, profile_edges, profile_levels
from gail_footstep.learning.stance_guard import MapTerrain, StanceGuardConfig, guard_footholds
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import FlatSpec, StairsSpec, StartPose, WorldSpec

R = 0.031  # foot radius (ANYMAL_B)


def _geometry() -> TerrainGeometry:
    segs = (FlatSpec(1.5), StairsSpec(steps=3, rise=0.17, tread=0.3), FlatSpec(1.0),
            StairsSpec(steps=3, rise=-0.17, tread=0.3), FlatSpec(1.5))
    return TerrainGeometry.from_spec(WorldSpec(name="guard", width=1.6, segments=segs, start=StartPose(0.6, 0.0, 0.0)))


def _perfect_map(g: TerrainGeometry, centre=(1.5, 0.0)) -> np.ndarray:
    """(200, 200) map (0.02 m cells) centred on `centre`: the exact top surface at each cell centre."""
    x = centre[0] - 2.0 + (np.arange(200) + 0.5) * 0.02
    y = centre[1] - 2.0 + (np.arange(200) + 0.5) * 0.02
    return np.asarray(g.height_at(x[:, None], y[None, :]), dtype=float)


def _start_feet(x=0.6) -> np.ndarray:
    feet = np.zeros((4, 3))
    feet[:, :2] = np.array([x, 0.0]) + nominal_foot_positions()[:, :2]
    feet[:, 2] = R
    return feet


# ------------------------------------------------------------------------------- the fitted profile
def test_profile_levels_cuts_a_smeared_riser_that_profile_edges_misses():
    # rows of 2 cm from x = 0: floor (0) on rows 0-4, rows 5-6 unknown, a riser smeared into a
    # ramp of 3 cm steps on rows 7-11, the tread (0.18) on rows 12-16; threshold 4 cm.
    h = np.array([0.0] * 5 + [np.nan] * 2 + [0.03, 0.06, 0.09, 0.12, 0.15] + [0.18] * 5)
    x = 0.02 * np.arange(h.size)
    assert profile_edges(x, h, 0.04).size == 0  # every jump between known neighbours is 3 cm
    breaks, z, known = profile_levels(x, h, 0.04)
    # 0.03 joins the floor (median 0); 0.06 starts a level (row 8) that 0.09 joins (median 0.075);
    # 0.12 is 4.5 cm above that: a level from row 10 with 0.15 (median 0.135); 0.18 from row 12.
    np.testing.assert_allclose(breaks, [0.0, 0.16, 0.20, 0.24, 0.34])
    np.testing.assert_allclose(z, [0.0, 0.075, 0.135, 0.18])
    assert known.tolist() == [6, 2, 2, 5]
    # Going down with the laser's shadow (rows 5-6 unknown): the cut right after the upper run.
    h = np.array([0.2] * 5 + [np.nan] * 2 + [0.0] * 5)
    breaks, z, known = profile_levels(0.02 * np.arange(h.size), h, 0.04)
    np.testing.assert_allclose(breaks, [0.0, 0.10, 0.24])
    np.testing.assert_allclose(z, [0.2, 0.0])
    # Nothing known: no level; unknown rows before the first known one: not in any level.
    assert profile_levels(x, np.full(5, np.nan), 0.04)[0].size == 0
    breaks, _, _ = profile_levels(0.02 * np.arange(4), np.array([np.nan, np.nan, 0.1, 0.1]), 0.04)
    np.testing.assert_allclose(breaks, [0.04, 0.08])


def test_band_profile_takes_the_median_across_the_band_and_the_feet_contacts():
    E = np.full((200, 200), np.nan)  # centred on (1, 0): row r covers x in [-1 + 0.02 r, ...)
    E[110, 95:98] = [0.1, 0.2, 0.9]  # x 1.20: three cells near y = 0, median 0.2
    E[110, 160] = 5.0  # y = 1.2, outside a 0.3 m band
    feet = np.array([[1.51, 0.25, 0.031 + 0.05]] + [[0.3, 0.0, 0.031]] * 3)
    x, h = band_profile(E, (1.0, 0.0), 1.0, 1.6, 0.0, 0.3, feet)
    np.testing.assert_allclose(x[[0, -1]], [1.0, 1.6])
    assert h[10] == pytest.approx(0.2)  # row at x 1.20
    assert h[25] == pytest.approx(0.05)  # the foot at x 1.51: its contact height (z - r)
    assert np.isnan(np.delete(h, [10, 25])).all()


def test_map_terrain_height_and_treads_hand_values():
    t = MapTerrain(np.array([0.0, 1.0, 1.04, 2.0]), np.array([0.0, 0.1, 0.2]), footable=np.array([True, False, True]))
    # piecewise constant, the higher side at a break, the end levels continuing beyond the ends
    np.testing.assert_allclose(t.height_at(np.array([-1.0, 0.5, 1.0, 1.02, 1.04, 3.0]), 0.0), [0, 0, 0.1, 0.1, 0.2, 0.2])
    assert [(tr.x_start, tr.x_end, tr.z) for tr in t.treads] == [(0.0, 1.0, 0.0), (1.04, 2.0, 0.2)]
    np.testing.assert_allclose(t.step_edges_x, [1.0, 1.04])
    for bad in ((np.array([0.0, 1.0]), np.array([0.0, 0.1])), (np.array([1.0, 0.0]), np.array([0.0])),
                (np.array([0.0, 1.0]), np.array([np.nan]))):
        with pytest.raises(ValueError, match="MapTerrain"):
            MapTerrain(*bad)
    with pytest.raises(ValueError, match="no level is a tread"):
        MapTerrain(np.array([0.0, 1.0]), np.array([0.0]), footable=np.array([False]))


def test_map_terrain_fitted_to_a_perfect_map_has_the_worlds_edges_and_heights():
    g = _geometry()
    feet = _start_feet(1.0)
    terrain = MapTerrain.from_map(_perfect_map(g), (1.5, 0.0), feet)
    # first riser edge at x 1.5; cells are 2 cm, so the fitted edges are the true ones to a cell
    first = g.step_edges_x[:3]
    fitted = terrain.step_edges_x[(terrain.step_edges_x > 1.3) & (terrain.step_edges_x < 2.5)]
    np.testing.assert_allclose(fitted, first, atol=0.02)
    # the course's levels (the profile starts 0.8 m behind the hind feet, in the pit at x < 0: -1 m)
    z = [tr.z for tr in terrain.treads]
    assert z[0] == pytest.approx(g.floor_z)
    np.testing.assert_allclose(z[1:5], [0.0, 0.17, 0.34, 0.51], atol=1e-9)


# ------------------------------------------------------------------------------------- the guard
def test_footholds_near_returns_the_experts_own_set_for_its_own_footholds():
    # The expert's plan is the least-cost passing set for desired points equal to itself, so the
    # guard's search gives it back, set after set up and down the world.
    g = _geometry()
    expert, guard = ExpertPlanner(g), ExpertPlanner(g)
    feet = _start_feet()
    sets = 0
    while (t := expert.plan(feet, np.array([feet[:, 0].mean(), feet[:, 1].mean(), 0.5]), 0.0)) is not None and sets < 80:
        np.testing.assert_allclose(guard.footholds_near(feet, t[:, :2]), t, atol=1e-12)
        feet, sets = t, sets + 1
    assert sets > 20 and feet[:, 0].min() > 4.0  # it walked the whole world


def test_guard_leaves_a_good_set_alone_and_moves_a_foothold_off_an_edge():
    g = _geometry()
    E = _perfect_map(g)
    feet = _start_feet(0.8)  # front feet at 1.25 on the floor, 0.25 m before the first riser (1.5)
    ok = feet.copy()
    ok[:, 0] += 0.1  # a 10 cm stride on the floor: passes, returned as it is (z too)
    ok[:, 2] += 0.01
    np.testing.assert_array_equal(guard_footholds(ok, feet, E, (1.5, 0.0)), ok)
    # LF asked 1 cm past the riser's edge (1.51): moved to a tread point >= 8 cm from every edge,
    # its z that tread's height + r + the 1 cm margin; the other feet stay within 2 cm of their
    # asks (the search is over the set: LF's new foothold changes what the later legs pass).
    bad = ok.copy()
    bad[0, 0], bad[0, 2] = 1.51, 0.17 + R
    out = guard_footholds(bad, feet, E, (1.5, 0.0))
    assert np.min(np.abs(g.step_edges_x - out[0, 0])) >= 0.08 - 1e-9
    assert out[0, 2] == pytest.approx(float(g.height_at(out[0, 0], out[0, 1])) + R + 0.01)
    np.testing.assert_allclose(out[1:], bad[1:], atol=0.02)
    # disabled: the targets as they are
    np.testing.assert_array_equal(guard_footholds(bad, feet, E, (1.5, 0.0), config=StanceGuardConfig(enabled=False)), bad)


def test_guard_keeps_a_pair_within_one_riser_and_its_trailing_foot_within_a_step():
    g = _geometry()
    E = _perfect_map(g)
    # front feet on the second tread (1.95, z 0.34), hind feet on the floor at 1.2: LH asked onto
    # the second tread too would stand 0.34 m above RH (> max_pair_rise_m 0.23).
    feet = np.array([[1.95, 0.246, 0.34 + R], [1.95, -0.246, 0.34 + R], [1.2, 0.246, R], [1.2, -0.246, R]])
    t = feet.copy()
    t[2] = [1.99, 0.246, 0.34 + R]
    off = guard_footholds(t, feet, E, (1.5, 0.0), config=StanceGuardConfig(trailing_reach_m=np.inf))
    assert abs(off[2, 2] - off[3, 2]) <= 0.23 + 1e-9 and off[2, 0] < 1.8  # not on the second tread
    np.testing.assert_array_equal(off[[0, 1, 3]], feet[[0, 1, 3]])
    # LH goes onto the first tread (1.5-1.8, its safe part from 1.5 + 0.08 = 1.58). RH, left on
    # the floor at 1.2, would be 1.58 - 1.2 = 0.38 m short of it (> trailing_reach_m 0.35): with
    # the rule the guard pulls RH forward along the floor to x >= 1.58 - 0.35 = 1.23, short of
    # the floor's safe end 1.5 - 0.08 = 1.42.
    assert 1.58 - 1e-9 <= off[2, 0] <= 1.72
    out = guard_footholds(t, feet, E, (1.5, 0.0))
    np.testing.assert_allclose(out[2], off[2])
    assert 1.23 - 1e-9 <= out[3, 0] <= 1.42 + 1e-9 and abs(out[3, 2] - R) < 0.02  # still on the floor
    np.testing.assert_array_equal(out[[0, 1]], feet[[0, 1]])
    with pytest.raises(ValueError, match="trailing_reach_m"):
        StanceGuardConfig(trailing_reach_m=0.0)


def test_guard_yields_to_the_policy_when_it_would_stop_the_robot():
    g = _geometry()
    E = _perfect_map(g)
    feet = _start_feet(1.0)
    t = feet.copy()
    t[:, 0] += 0.1
    t[:, 2] += 0.01
    # A guard that may move a foot 1 cm at most makes no progress (< min_progress_m 2 cm): it
    # yields the learned set; without yielding, it sends its own.
    stiff = StanceGuardConfig(max_foot_step_m=0.01)
    np.testing.assert_array_equal(guard_footholds(t, feet, E, (1.5, 0.0), config=stiff), t)
    held = guard_footholds(t, feet, E, (1.5, 0.0), config=StanceGuardConfig(max_foot_step_m=0.01, yield_when_stuck=False))
    assert np.all(held[:, 0] - feet[:, 0] <= 0.01 + 1e-9)
    # a map with nothing known: the feet alone make a level that ends at the front feet, so no
    # foot can step forward on it and the learned set is yielded unchanged
    np.testing.assert_array_equal(guard_footholds(t, feet, np.full((200, 200), np.nan), (1.5, 0.0)), t)


def test_guard_does_not_yield_a_learned_set_that_breaks_the_stance_rules():
    g = _geometry()
    E = _perfect_map(g)
    feet = _start_feet(1.0)
    stiff = StanceGuardConfig(max_foot_step_m=0.01)  # nothing the guard sends progresses (as above)
    base = feet.copy()
    base[:, 0] += 0.1
    # Each learned set moves the feet 0.1 m; its heights break one rule by 1 cm, or keep it by 1 cm
    # (ExpertConfig: max_pair_rise_m 0.23, max_front_over_hind_m 0.45):
    cases = [
        ({2: 0.24}, False),           # LH 0.24 above RH
        ({2: 0.22}, True),            # 0.22: within
        ({0: 0.12, 2: 0.12}, False),  # LF and LH 0.12 above their partners: 0.24 toward one side
        ({0: 0.12, 3: 0.12}, True),   # the two pairs split toward opposite sides: 0
        ({0: 0.21, 1: 0.21, 2: -0.25, 3: -0.25}, False),  # fronts 0.46 above the hind feet
    ]
    for dz, yields in cases:
        t = base.copy()
        for leg, d in dz.items():
            t[leg, 2] += d
        out = guard_footholds(t, feet, E, (1.5, 0.0), config=stiff)
        if yields:
            np.testing.assert_array_equal(out, t)
        else:
            assert np.all(out[:, 0] - feet[:, 0] <= 0.01 + 1e-9), dz  # held: the guard's own set
        # the old rule (any learned set that progresses) yields every one
        old = StanceGuardConfig(max_foot_step_m=0.01, yield_needs_stance_rules=False)
        np.testing.assert_array_equal(guard_footholds(t, feet, E, (1.5, 0.0), config=old), t)


def test_the_level_the_feet_stand_on_is_a_tread_before_the_map_has_scanned_it():
    # The start of a world: the map knows the staircase from the first riser's face on (x >= 1.5)
    # and nothing of the floor between the feet; the feet's contacts are the floor's only two
    # known rows (< min_tread_rows 3), yet the robot stands on it.
    g = _geometry()
    E = _perfect_map(g)
    x = 1.5 - 2.0 + (np.arange(200) + 0.5) * 0.02
    E[x < 1.5, :] = np.nan
    feet = _start_feet(0.8)  # front feet at 1.25, hind at 0.35
    terrain = MapTerrain.from_map(E, (1.5, 0.0), feet)
    floor = [tr for tr in terrain.treads if tr.z == pytest.approx(0.0, abs=1e-9)]
    # (the up-edge at the far end of the first tread row [1.50, 1.52): rise_offset_cells 1)
    assert len(floor) == 1 and floor[0].x_start <= feet[2, 0] and floor[0].x_end == pytest.approx(1.52)
    # so the guard checks a learned set there: LF asked 1 cm before the riser's edge moves back to
    # at least 8 cm before the fitted edge (without the rule: no floor tread, the set went out
    # unchecked)
    t = feet.copy()
    t[:, 0] += 0.1
    t[0, 0] = 1.49
    stats: dict = {}
    out = guard_footholds(t, feet, E, (1.5, 0.0), stats=stats)
    assert out[0, 0] <= 1.52 - 0.08 + 1e-9 and stats == {"moved": 1}


@pytest.mark.parametrize("cells, edge", [(0.0, 1.50), (0.5, 1.51), (1.0, 1.52)])
def test_up_edges_lie_rise_offset_cells_into_the_first_higher_row(cells, edge):
    # The perfect map of _geometry: the first riser at x = 1.5 is a row boundary, the first tread
    # row is [1.50, 1.52); its up-edge lies `cells` cells past that boundary, every up-edge alike
    # (1.8, 2.1 one tread and two on; the world's own start at x = 0 is left out).
    g = _geometry()
    feet = _start_feet(1.0)  # hind feet at 0.55, front feet at 1.45 (on the floor)
    terrain = MapTerrain.from_map(_perfect_map(g), (1.5, 0.0), feet,
                                  config=StanceGuardConfig(rise_offset_cells=cells, ahead_m=1.4))
    ups = [b for b, z0, z1 in zip(terrain.step_edges_x, terrain._pz[:-1], terrain._pz[1:]) if z1 > z0 and b > 1.0]
    np.testing.assert_allclose(ups, [edge, edge + 0.3, edge + 0.6], atol=1e-9)
    with pytest.raises(ValueError):
        StanceGuardConfig(rise_offset_cells=1.5)


def test_stance_guard_config_refuses_bad_values():
    for bad in (dict(edge_margin_m=0.04), dict(min_tread_rows=0), dict(max_foot_step_m=0.0), dict(half_band_m=np.nan)):
        with pytest.raises(ValueError):
            StanceGuardConfig(**bad)


def test_guard_plans_with_the_experts_rule_when_the_learned_set_cannot_go_on():
    g = _geometry()
    E = _perfect_map(g)
    feet = _start_feet(0.8)
    # the learned set keeps three feet and asks RH 0.25 m back (more than the 4 cm a foot may
    # step back): every passing variant keeps all four feet, no progress.
    t = feet.copy()
    t[3, 0] -= 0.25
    stats: dict = {}
    out = guard_footholds(t, feet, E, (1.5, 0.0), stats=stats)
    terrain = MapTerrain.from_map(E, (1.5, 0.0), feet)
    from dataclasses import replace

    from gail_footstep.expert.planner import ExpertConfig

    cfg = StanceGuardConfig()
    planner = ExpertPlanner(terrain, replace(ExpertConfig(), edge_margin_m=cfg.edge_margin_m, max_foot_step_m=cfg.max_foot_step_m))
    expected = planner.next_set(feet, 0.0)
    moved = ~np.all(np.isclose(expected, feet), axis=1)
    expected[moved, 2] += 0.01  # the known margin on every new foothold
    np.testing.assert_allclose(out, expected)
    assert float(np.mean(out[:, 0] - feet[:, 0])) >= 0.02 and stats == {"planned": 1}
    # without planning, the shifted up-edges or yielding: the guarded set, three feet kept and RH
    # back_step_m (4 cm) back, the nearest passing point to its ask
    stats = {}
    held = guard_footholds(t, feet, E, (1.5, 0.0),
                           config=StanceGuardConfig(plan_when_stuck=False, yield_when_stuck=False, stuck_rise_shift_m=0.0),
                           stats=stats)
    np.testing.assert_array_equal(held[:3], feet[:3])
    np.testing.assert_allclose(held[3], feet[3] + [-0.04, 0.0, 0.01])
    assert stats == {"moved": 1}
    # a set that passes as it is
    ok = feet.copy()
    ok[:, 0] += 0.1
    stats = {}
    guard_footholds(ok, feet, E, (1.5, 0.0), stats=stats)
    assert stats == {"passed": 1}


def test_a_riser_smear_takes_the_higher_neighbours_height():
    # map centred on (1, 0): floor (0) up to x 1.30, one row [1.30, 1.32) at 0.09 (the riser face
    # seen from below), the tread (0.18) beyond; the feet on the floor.
    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    prof = np.where(x < 1.30, 0.0, np.where(x < 1.32, 0.09, 0.18))
    E = np.repeat(prof[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    high = MapTerrain.from_map(E, (1.0, 0.0), feet)
    low = MapTerrain.from_map(E, (1.0, 0.0), feet, config=StanceGuardConfig(smear_high=False))
    # (each up-edge a cell into its row, rise_offset_cells 1, but a one-row level's at the row's
    # centre: the smear level is [1.31, 1.34))
    assert high.height_at(1.33, 0.0) == pytest.approx(0.18) and low.height_at(1.33, 0.0) == pytest.approx(0.09)
    assert high.height_at(1.305, 0.0) == pytest.approx(0.0) and high.height_at(1.345, 0.0) == pytest.approx(0.18)
    np.testing.assert_allclose(high.step_edges_x, [1.31, 1.34])
    # neither is a tread: the treads are the floor and the step
    assert [round(t.z, 3) for t in high.treads] == [0.0, 0.18]


def test_a_one_row_spike_keeps_a_width():
    # One row [1.30, 1.32) mapped 0.09 high inside the floor: its up-edge cannot go a cell in
    # (it would meet the down-edge at 1.32 and leave a level of no width: a ValueError that ended
    # an evaluation); it stays at the row's centre.
    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    prof = np.where((x > 1.30) & (x < 1.32), 0.09, 0.0)
    prof[x > 1.6] = 0.18
    E = np.repeat(prof[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    terrain = MapTerrain.from_map(E, (1.0, 0.0), feet)
    np.testing.assert_allclose(terrain.step_edges_x, [1.31, 1.32, 1.62])


def test_refine_on_map_lifts_a_guarded_target_from_the_map_cell():
    from gail_footstep.learning.footholds import refine_on_map

    g = _geometry()
    E = _perfect_map(g)
    E[93:97, :] += 0.02  # x in [1.36, 1.44): 4 rows of the floor mapped 2 cm high (the level: 0)
    feet = _start_feet(0.8)
    t = feet.copy()
    t[:, 0] += 0.1
    t[0, 0] = 1.46  # LF 4 cm before the first riser's edge (1.5)
    stats: dict = {}
    out = refine_on_map(t, feet, E, (1.5, 0.0), stats=stats)
    row = int(np.floor((out[0, 0] - (1.5 - 2.0)) / 0.02))
    col = int(np.floor((out[0, 1] - (0.0 - 2.0)) / 0.02))
    # the guard moved LF back to <= 1.42 m, into the high rows; its z is that map cell's height
    # + r + 1 cm (the lift: 0.061), not the fitted level's (0 + r + 1 cm = 0.041)
    assert 1.36 <= out[0, 0] <= 1.42 + 1e-9 and "moved" in stats
    assert out[0, 2] == pytest.approx(E[row, col] + R + 0.01) and E[row, col] == pytest.approx(0.02)


def test_merge_dips_hand_computed():
    """Levels of test.yaml up03's fitted profile (breaks, z, known rows): the one-row dips at 2.08,
    2.38 and 2.70 lie lower than both neighbours, which agree within 4 cm: merged. 2.04-2.34:
    (2 * 0.402 + 12 * 0.404) / 14 = 0.403714; the riser at 2.94 (0.997) is not a dip."""
    b = np.array([2.04, 2.08, 2.10, 2.34, 2.38, 2.40, 2.64, 2.70, 2.72, 2.94, 3.0])
    z = np.array([0.402, 0.323, 0.404, 0.604, 0.543, 0.601, 0.803, 0.692, 0.803, 0.997])
    k = np.array([2, 1, 12, 2, 1, 12, 3, 1, 11, 17])
    mb, mz, mk = merge_dips(b, z, k, 2, 0.04)
    np.testing.assert_allclose(mb, [2.04, 2.34, 2.64, 2.94, 3.0])
    np.testing.assert_allclose(mz, [0.403714, 0.601429, 0.803, 0.997], atol=1e-6)
    assert mk.tolist() == [14, 14, 14, 17]
    # Not a dip: more rows than max_rows, a bump up, or neighbours a riser apart.
    for zz, kk in (([0.4, 0.3, 0.4], [5, 3, 5]), ([0.4, 0.5, 0.4], [5, 1, 5]), ([0.2, 0.1, 0.4], [5, 1, 5])):
        out = merge_dips(np.array([0.0, 0.1, 0.12, 0.3]), np.array(zz), np.array(kk), 2, 0.04)
        assert out[1].tolist() == zz
    assert merge_dips(b, z, k, 0, 0.04)[1].tolist() == z.tolist()


def test_a_noisy_low_row_inside_a_tread_does_not_split_it():
    # The floor, then the tread (0.18) from 1.30 with one row [1.36, 1.38) mapped 0.09 low.
    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    prof = np.where(x < 1.30, 0.0, 0.18)
    prof[(x > 1.36) & (x < 1.38)] = 0.09
    E = np.repeat(prof[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    merged = MapTerrain.from_map(E, (1.0, 0.0), feet)
    split = MapTerrain.from_map(E, (1.0, 0.0), feet, config=StanceGuardConfig(max_dip_rows=0))
    tread = [t for t in merged.treads if t.z == pytest.approx(0.18)]
    assert len(tread) == 1 and tread[0].x_start == pytest.approx(1.32) and tread[0].x_end > 1.9
    assert merged.step_edges_x.tolist() == pytest.approx([1.32])
    # without the merge the dip cuts the tread: edges at 1.32, 1.36 and 1.40 (up again, a cell in)
    assert split.step_edges_x.tolist() == pytest.approx([1.32, 1.36, 1.40])


def test_rises_shifted_moves_only_the_up_edges():
    t = MapTerrain(np.array([0.0, 1.0, 1.04, 2.0, 3.0]), np.array([0.0, 0.1, 0.2, 0.0]))
    # up-edges at 1.0 and 1.04 go 2 cm later; the down-edge at 2.0 stays
    np.testing.assert_allclose(t.rises_shifted(0.02).step_edges_x, [1.02, 1.06, 2.0])
    # an up-edge that would reach the next break stays where it is (1.0 + 0.05 >= 1.04)
    np.testing.assert_allclose(t.rises_shifted(0.05).step_edges_x, [1.0, 1.09, 2.0])
    # the footable levels are kept
    f = MapTerrain(np.array([0.0, 1.0, 1.04, 2.0]), np.array([0.0, 0.1, 0.2]), footable=np.array([True, False, True]))
    assert [(tr.x_start, tr.z) for tr in f.rises_shifted(0.01).treads] == [(0.0, 0.0), (pytest.approx(1.05), 0.2)]


def test_guard_frees_a_measured_hold_with_the_up_edges_later():
    """A stance of the shipped GAIL policy on worlds/test.yaml updown02 e0 (set 17 of an in-process
    episode, 2026-12-21: the robot's own map, its feet and the learned targets). The fitted up-edges
    lie 0.4-2.2 cm before the true ones; no set passes on them, nothing progresses, the learned set
    breaks the stance rules, so the guard held the robot for ever. With the up-edges 2 cm later
    (stuck_rise_shift_m) the expert's rule moves the front pair a tread on, and every moved
    foothold is >= 6 cm from the world's true edges. The up-edges as they were fitted then: at the
    centre of the first higher row (rise_offset_cells 0.5)."""
    from pathlib import Path

    from sim_bridge.worlds.spec import load_suite

    z = np.load(Path(__file__).parent / "data" / "guard_updown02_hold.npz")
    E, c, feet, t = z["E"].astype(float), z["c"], z["feet"], z["raw"]
    stats: dict = {}
    then = StanceGuardConfig(rise_offset_cells=0.5)
    held = guard_footholds(t, feet, E, c, config=replace(then, stuck_rise_shift_m=0.0), stats=stats)
    np.testing.assert_allclose(held, feet)
    assert stats == {"moved": 1}
    stats = {}
    out = guard_footholds(t, feet, E, c, config=then, stats=stats)
    assert stats == {"shifted": 1}
    assert np.mean(out[:, 0] - feet[:, 0]) >= 0.1
    edges = TerrainGeometry.from_spec(load_suite("worlds/test.yaml").world("updown02_r187t286s8")).step_edges_x
    moved = np.abs(out[:, 0] - feet[:, 0]) > 0.005
    assert moved.any() and all(np.min(np.abs(edges - x)) >= 0.06 for x in out[moved, 0])
