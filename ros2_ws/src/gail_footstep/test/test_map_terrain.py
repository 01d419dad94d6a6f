"""The staircase fitted to the robot's map (feasibility.map_terrain, map_profile), against hand
values."""

from __future__ import annotations

import numpy as np
import pytest

from gail_footstep.feasibility import MapTerrain, MapTerrainConfig
from gail_footstep.feasibility.map_profile import band_profile, merge_dips, profile_edges, profile_levels
from sim_bridge.robot.kinematics import nominal_foot_positions
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import FlatSpec, StairsSpec, StartPose, WorldSpec

R = 0.031  # foot radius (ANYMAL_B)


def staircase() -> TerrainGeometry:
    """Up 3 x 0.17 m (tread 0.3) from x = 1.5, a 1 m landing, down 3, 1.5 m of floor."""
    segs = (FlatSpec(1.5), StairsSpec(steps=3, rise=0.17, tread=0.3), FlatSpec(1.0),
            StairsSpec(steps=3, rise=-0.17, tread=0.3), FlatSpec(1.5))
    return TerrainGeometry.from_spec(WorldSpec(name="fit", width=1.6, segments=segs, start=StartPose(0.6, 0.0, 0.0)))


def perfect_map(g: TerrainGeometry, centre=(1.5, 0.0)) -> np.ndarray:
    """(200, 200) map (0.02 m cells) centred on `centre`: the exact top surface at each cell centre."""
    x = centre[0] - 2.0 + (np.arange(200) + 0.5) * 0.02
    y = centre[1] - 2.0 + (np.arange(200) + 0.5) * 0.02
    return np.asarray(g.height_at(x[:, None], y[None, :]), dtype=float)


def start_feet(x=0.6) -> np.ndarray:
    """The nominal stance with its base at x on the floor."""
    feet = np.zeros((4, 3))
    feet[:, :2] = np.array([x, 0.0]) + nominal_foot_positions()[:, :2]
    feet[:, 2] = R
    return feet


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
    np.testing.assert_allclose(
        t.height_at(np.array([-1.0, 0.5, 1.0, 1.02, 1.04, 3.0]), 0.0), [0, 0, 0.1, 0.1, 0.2, 0.2]
    )
    assert [(tr.x_start, tr.x_end, tr.z) for tr in t.treads] == [(0.0, 1.0, 0.0), (1.04, 2.0, 0.2)]
    np.testing.assert_allclose(t.step_edges_x, [1.0, 1.04])
    for bad in ((np.array([0.0, 1.0]), np.array([0.0, 0.1])), (np.array([1.0, 0.0]), np.array([0.0])),
                (np.array([0.0, 1.0]), np.array([np.nan]))):
        with pytest.raises(ValueError, match="MapTerrain"):
            MapTerrain(*bad)
    with pytest.raises(ValueError, match="no level is a tread"):
        MapTerrain(np.array([0.0, 1.0]), np.array([0.0]), footable=np.array([False]))


def test_map_terrain_fitted_to_a_perfect_map_has_the_worlds_edges_and_heights():
    g = staircase()
    feet = start_feet(1.0)
    terrain = MapTerrain.from_map(perfect_map(g), (1.5, 0.0), feet)
    # first riser edge at x 1.5; cells are 2 cm, so the fitted edges are the true ones to a cell
    first = g.step_edges_x[:3]
    fitted = terrain.step_edges_x[(terrain.step_edges_x > 1.3) & (terrain.step_edges_x < 2.5)]
    np.testing.assert_allclose(fitted, first, atol=0.02)
    # the course's levels (the profile starts 0.8 m behind the hind feet, in the pit at x < 0: -1 m)
    z = [tr.z for tr in terrain.treads]
    assert z[0] == pytest.approx(g.floor_z)
    np.testing.assert_allclose(z[1:5], [0.0, 0.17, 0.34, 0.51], atol=1e-9)


@pytest.mark.parametrize("cells, edge", [(0.0, 1.50), (0.5, 1.51), (1.0, 1.52)])
def test_up_edges_lie_rise_offset_cells_into_the_first_higher_row(cells, edge):
    # The perfect map of _geometry: the first riser at x = 1.5 is a row boundary, the first tread
    # row is [1.50, 1.52); its up-edge lies `cells` cells past that boundary, every up-edge alike
    # (1.8, 2.1 one tread and two on; the world's own start at x = 0 is left out).
    g = staircase()
    feet = start_feet(1.0)  # hind feet at 0.55, front feet at 1.45 (on the floor)
    terrain = MapTerrain.from_map(perfect_map(g), (1.5, 0.0), feet,
                                  config=MapTerrainConfig(rise_offset_cells=cells, ahead_m=1.4))
    ups = [b for b, z0, z1 in zip(terrain.step_edges_x, terrain._pz[:-1], terrain._pz[1:]) if z1 > z0 and b > 1.0]
    np.testing.assert_allclose(ups, [edge, edge + 0.3, edge + 0.6], atol=1e-9)
    with pytest.raises(ValueError):
        MapTerrainConfig(rise_offset_cells=1.5)


def test_a_riser_smear_takes_the_higher_neighbours_height():
    # map centred on (1, 0): floor (0) up to x 1.30, one row [1.30, 1.32) at 0.09 (the riser face
    # seen from below), the tread (0.18) beyond; the feet on the floor.
    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    prof = np.where(x < 1.30, 0.0, np.where(x < 1.32, 0.09, 0.18))
    E = np.repeat(prof[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    high = MapTerrain.from_map(E, (1.0, 0.0), feet)
    low = MapTerrain.from_map(E, (1.0, 0.0), feet, config=MapTerrainConfig(smear_high=False))
    # (each up-edge a cell into its row, rise_offset_cells 1, but a one-row level's at the row's
    # centre: the smear level is [1.31, 1.34))
    assert high.height_at(1.33, 0.0) == pytest.approx(0.18) and low.height_at(1.33, 0.0) == pytest.approx(0.09)
    assert high.height_at(1.305, 0.0) == pytest.approx(0.0) and high.height_at(1.345, 0.0) == pytest.approx(0.18)
    np.testing.assert_allclose(high.step_edges_x, [1.31, 1.34])
    # neither is a tread: the treads are the floor and the step
    assert [round(t.z, 3) for t in high.treads] == [0.0, 0.18]


def test_a_one_row_spike_keeps_a_width():
    # One row [1.30, 1.32) mapped 0.09 high inside the floor: its up-edge cannot go a cell in
    # (it would meet the down-edge at 1.32 and leave a level of no width, which MapTerrain
    # refuses); it stays at the row's centre.
    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    prof = np.where((x > 1.30) & (x < 1.32), 0.09, 0.0)
    prof[x > 1.6] = 0.18
    E = np.repeat(prof[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    terrain = MapTerrain.from_map(E, (1.0, 0.0), feet)
    np.testing.assert_allclose(terrain.step_edges_x, [1.31, 1.32, 1.62])


def test_merge_dips_hand_computed():
    """Levels of a fitted profile measured in physics (breaks, z, known rows): the one-row dips at 2.08,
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
    split = MapTerrain.from_map(E, (1.0, 0.0), feet, config=MapTerrainConfig(max_dip_rows=0))
    tread = [t for t in merged.treads if t.z == pytest.approx(0.18)]
    assert len(tread) == 1 and tread[0].x_start == pytest.approx(1.32) and tread[0].x_end > 1.9
    assert merged.step_edges_x.tolist() == pytest.approx([1.32])
    # without the merge the dip cuts the tread: edges at 1.32, 1.36 and 1.40 (up again, a cell in)
    assert split.step_edges_x.tolist() == pytest.approx([1.32, 1.36, 1.40])


def test_map_terrain_config_refuses_bad_values():
    for bad in (dict(min_tread_rows=0), dict(half_band_m=np.nan), dict(rise_offset_cells=1.5), dict(max_dip_rows=-1)):
        with pytest.raises(ValueError):
            MapTerrainConfig(**bad)


def test_the_level_the_feet_stand_on_is_a_tread_before_the_map_has_scanned_it():
    # The start of a world: the map knows the staircase from the first riser's face on (x >= 1.5)
    # and nothing of the floor between the feet; the feet's contacts are the floor's only known
    # rows (< min_tread_rows 3), yet the robot stands on it.
    g = staircase()
    E = perfect_map(g)
    x = 1.5 - 2.0 + (np.arange(200) + 0.5) * 0.02
    E[x < 1.5, :] = np.nan
    feet = start_feet(0.8)  # front feet at 1.25, hind at 0.35
    terrain = MapTerrain.from_map(E, (1.5, 0.0), feet)
    floor = [tr for tr in terrain.treads if tr.z == pytest.approx(0.0, abs=1e-9)]
    # (the up-edge at the far end of the first tread row [1.50, 1.52): rise_offset_cells 1)
    assert len(floor) == 1 and floor[0].x_start <= feet[2, 0] and floor[0].x_end == pytest.approx(1.52)


def test_the_controllers_terrain_source_fits_the_newest_map_and_refuses_a_stale_one():
    # closed_loop.MapTerrainSource (swing_controller_node's terrain): floor 0 up to x 1.30, a
    # 0.18 m tread beyond (no smear row), the feet on the floor; the map stamped at 10 s.
    from gail_footstep.closed_loop import MapTerrainSource

    x = -1.0 + (np.arange(200) + 0.5) * 0.02
    E = np.repeat(np.where(x < 1.30, 0.0, 0.18)[:, None], 200, axis=1)
    feet = np.array([[1.0, 0.25, R], [1.0, -0.25, R], [0.2, 0.25, R], [0.2, -0.25, R]])
    src = MapTerrainSource(max_age_s=1.5)
    assert src.height_fn(feet, 10.0) == (None, "no_map")
    src.update(E, (1.0, 0.0), 0.02, 10.0)
    fn, miss = src.height_fn(feet, 11.0)
    # the up-edge a cell into the first 0.18 row [1.30, 1.32): at 1.32; z independent of y
    assert miss == "" and fn(1.31, 0.4) == pytest.approx(0.0) and fn(1.33, -0.3) == pytest.approx(0.18)
    np.testing.assert_allclose(fn(np.array([0.5, 1.5, 5.0]), np.zeros(3)), [0.0, 0.18, 0.18])  # the end tread continues
    assert src.height_fn(feet, 11.6) == (None, "stale_map")  # 1.6 s > 1.5 s old
    # nothing known: the rows under the stance feet take their contact height, a floor at 0
    src.update(np.full((200, 200), np.nan), (1.0, 0.0), 0.02, 12.0)
    fn, miss = src.height_fn(feet + np.array([0.0, 0.0, 0.05]), 12.0)
    np.testing.assert_allclose(fn(np.array([0.0, 1.5, 3.0]), np.zeros(3)), [0.05, 0.05, 0.05])
    assert src.fits == 2 and src.misses == {"no_map": 1, "stale_map": 1, "no_fit": 0}
