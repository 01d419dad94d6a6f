"""Visibility cleanup on hand-built cases: a stale cell that a later ray passes below is cleared.

The scene: the laser at (0, 0, 0.6) pitched down so that its angle-0 ray hits (1.5, 0, 0); along
it z(x) = 0.6 (1 - x / 1.5), so at the cell x in [1.00, 1.02) the ray is at about 0.196 m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_bridge.robot.transforms import make_T, rot_y

from elevation_map.core import ElevationMap, ElevationMapConfig

PITCH = math.atan2(0.6, 1.5)
T_MAP_LASER = make_T(np.array([0.0, 0.0, 0.6]), rot_y(PITCH))  # laser x -> (cos, 0, -sin)
RANGE_TO_GROUND = math.hypot(1.5, 0.6)
CELL = (1.01, 0.01)  # global (50, 0): contract (150, 100)


def map_with_cell(h: float, var: float = 1e-4, t: float = 0.0, **cfg) -> ElevationMap:
    m = ElevationMap(ElevationMapConfig(**cfg))
    m.fuse_points(np.array([[CELL[0], CELL[1], h]]), np.array([var]), t)
    return m


def scan(m: ElevationMap, r: float, stamp: float):
    return m.fuse_scan(np.array([r]), np.array([0.0]), T_MAP_LASER, stamp)


def test_ray_passing_below_a_stale_cell_clears_it():
    m = map_with_cell(0.3)  # h - 3 sigma = 0.27 > 0.196
    res = scan(m, RANGE_TO_GROUND, 2.0)
    assert res.n_cleared == 1
    assert np.isnan(m.height_at(*CELL)) and np.isnan(m.variance[150, 100])
    assert m.height_at(1.5, 0.0) == pytest.approx(0.0, abs=1e-9)  # the hit itself was fused


def test_recent_cells_are_spared():
    m = map_with_cell(0.3, t=1.5)
    assert scan(m, RANGE_TO_GROUND, 2.0).n_cleared == 0  # updated 0.5 s ago <= scanning_duration
    assert m.height_at(*CELL) == pytest.approx(0.3)


def test_ray_above_the_cell_keeps_it():
    m = map_with_cell(0.1)  # 0.07 < 0.196: the ray passed above the surface
    assert scan(m, RANGE_TO_GROUND, 2.0).n_cleared == 0
    assert m.height_at(*CELL) == pytest.approx(0.1)


def test_three_sigma_margin():
    # h = 0.21, sigma = 0.01: h - 3 sigma = 0.18 < 0.196 -> kept; sigma = 0.003: 0.201 > 0.196 -> cleared.
    assert scan(map_with_cell(0.21, var=1e-4), RANGE_TO_GROUND, 2.0).n_cleared == 0
    assert scan(map_with_cell(0.21, var=9e-6), RANGE_TO_GROUND, 2.0).n_cleared == 1


def test_ray_that_ends_before_the_cell_keeps_it():
    m = map_with_cell(0.3)
    r = 0.9 / math.cos(PITCH)  # hits at x = 0.9
    assert scan(m, r, 2.0).n_cleared == 0
    assert m.height_at(*CELL) == pytest.approx(0.3)


def test_the_cell_at_the_hit_is_spared_by_the_end_margin():
    # A ray ending just inside the cell (a riser right behind a step's edge cell) does not clear it.
    m = map_with_cell(0.3)
    r = 1.015 / math.cos(PITCH)
    res = scan(m, r, 2.0)
    assert res.n_cleared == 0
    assert m.height_at(*CELL) == pytest.approx(0.3)


def test_no_return_rays_clear_too_and_dropped_rays_do_not():
    m = map_with_cell(0.3)
    assert scan(m, math.inf, 2.0).n_cleared == 1
    for bad in (math.nan, -math.inf, 0.01, 50.0):  # NaN, too close, below range_min, above range_max
        m = map_with_cell(0.3)
        res = scan(m, bad, 2.0)
        assert res.n_cleared == 0 and res.points.n_points == 0
        assert m.height_at(*CELL) == pytest.approx(0.3)


def test_cleanup_can_be_switched_off():
    m = map_with_cell(0.3, visibility_cleanup=False)
    res = scan(m, RANGE_TO_GROUND, 2.0)
    assert res.n_cleared == 0 and res.n_cleanup_samples == 0
    assert m.height_at(*CELL) == pytest.approx(0.3)


def test_samples_start_below_the_highest_known_floor():
    # Only where the ray is below max(h - 3 sigma) = 0.27 can it pass below a cell: from x = 0.825 to
    # the end margin (x = 1.46), one sample per 0.02 m of x: ceil((1.46 - 0.825) / 0.02) = 32.
    m = map_with_cell(0.3)
    res = scan(m, RANGE_TO_GROUND, 2.0)
    assert res.n_cleanup_samples == 32
    assert scan(ElevationMap(), RANGE_TO_GROUND, 2.0).n_cleanup_samples == 0  # empty map: nothing to test


def test_a_wide_scan_clears_a_stale_block_but_not_cells_off_its_plane():
    # A block of stale cells 0.3 m high across y in [-0.3, 0.3] at x in [1.0, 1.1]; a full-width scan
    # from above whose rays all pass below it there; a second block off the scan plane survives.
    m = ElevationMap()
    X, Y = np.meshgrid(np.arange(1.0, 1.1, 0.02) + 0.01, np.arange(-0.3, 0.3, 0.02) + 0.01, indexing="ij")
    m.fuse_points(np.c_[X.ravel(), Y.ravel(), np.full(X.size, 0.3)], np.full(X.size, 1e-4), 0.0)
    m.fuse_points(np.array([[-1.01, 0.01, 0.3]]), np.array([1e-4]), 0.0)  # behind the laser
    # A scan fanning sideways about the laser's axis: angle a -> direction R (cos a, sin a, 0).
    angles = np.linspace(-0.4, 0.4, 321)
    T = T_MAP_LASER
    u = np.outer(np.cos(angles), T[:3, 0]) + np.outer(np.sin(angles), T[:3, 1])
    ranges = -0.6 / u[:, 2]  # every ray hits the floor z = 0
    res = m.fuse_scan(ranges, angles, T, 5.0)
    block = m.height_at(X, Y)
    ray_y_at_block = np.abs(Y) < 0.4 * 1.05  # the fan covers |y| < ~0.46 m at x = 1.05
    assert np.isnan(block[ray_y_at_block]).all()
    assert m.height_at(-1.01, 0.01) == pytest.approx(0.3)
    assert res.n_cleared == X.size
