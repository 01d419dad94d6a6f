"""Robot-centric motion: the circular buffer keeps cells at their world position and clears the
cells that leave the map."""

from __future__ import annotations

import numpy as np
import pytest

from elevation_map.core import ElevationMap, ElevationMapConfig


def world_value(gi, gj):
    """A distinct height per global cell index."""
    return 0.001 * gi + 0.0001 * gj


def fill(m: ElevationMap, t: float = 0.0):
    """One point at every cell centre of the current map, z = world_value of its global index."""
    xs, ys = m.cell_centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    gi, gj = np.floor(X / m.resolution_m), np.floor(Y / m.resolution_m)
    m.fuse_points(np.stack([X, Y, world_value(gi, gj)], -1).reshape(-1, 3), np.full(X.size, 1e-4), t)


def expected(m: ElevationMap, known_box):
    """world_value over the map's cells, NaN outside known_box = (gi_lo, gi_hi, gj_lo, gj_hi)."""
    r0, c0 = m.origin_index
    gi = r0 + np.arange(200)[:, None]
    gj = c0 + np.arange(200)[None, :]
    inside = (gi >= known_box[0]) & (gi < known_box[1]) & (gj >= known_box[2]) & (gj < known_box[3])
    return np.where(inside, world_value(gi, gj), np.nan)


def test_move_by_whole_cells_keeps_world_alignment():
    m = ElevationMap()
    m.fuse_points(np.array([[0.51, 0.27, 0.4]]), np.array([1e-4]), 0.0)
    # global cell (25, 13); origin (-100, -100) -> contract (125, 113)
    assert m.elevation[125, 113] == pytest.approx(0.4)
    assert m.move_to(1.0, 0.0) == (50, 0)  # origin -> (-50, -100)
    assert (m.x_min, m.y_min) == (-1.0, -2.0)
    assert m.elevation[75, 113] == pytest.approx(0.4)
    assert m.height_at(0.51, 0.27) == pytest.approx(0.4)
    assert np.count_nonzero(np.isfinite(m.elevation)) == 1
    # Rounding to the nearest cell corner: 1.009 m -> 50 cells, 1.011 m -> 51.
    assert m.move_to(1.009, 0.0) == (0, 0)
    assert m.move_to(1.011, -0.011) == (1, -1)


def test_cells_that_leave_are_cleared_and_do_not_come_back():
    m = ElevationMap()
    m.fuse_points(np.array([[0.51, 0.27, 0.4]]), np.array([1e-4]), 0.0)
    m.move_to(3.0, 0.0)  # origin row 50 > 25: the cell left
    assert np.isnan(m.height_at(0.51, 0.27))
    m.move_to(0.0, 0.0)
    assert np.isnan(m.height_at(0.51, 0.27)) and np.isnan(m.elevation).all()


@pytest.mark.parametrize("dx, dy", [(1, 0), (0, 1), (-1, 0), (0, -1), (7, -3), (-150, 199), (200, 0), (-345, 1000)])
def test_full_map_after_a_move(dx, dy):
    m = ElevationMap()
    fill(m)
    assert np.isfinite(m.elevation).all()
    h_storage = m._h  # the same buffer before and after: a move reallocates nothing
    m.move_to(dx * 0.02, dy * 0.02)
    assert m._h is h_storage
    got = m.elevation
    np.testing.assert_allclose(got, expected(m, (-100, 100, -100, 100)), rtol=0, atol=1e-12)
    # Exactly the entering rows and columns are unknown.
    n_keep = max(0, 200 - abs(dx)) * max(0, 200 - abs(dy))
    assert np.count_nonzero(np.isfinite(got)) == n_keep


def test_random_walk_keeps_every_cell_at_its_world_position():
    rng = np.random.default_rng(3)
    m = ElevationMap(ElevationMapConfig(length_cells=40))
    truth = {}  # global index -> value, for cells still on the map
    x = y = 0.0
    for step in range(60):
        x += rng.normal(0.0, 0.06)
        y += rng.normal(0.0, 0.06)
        m.move_to(x, y)
        r0, c0 = m.origin_index
        truth = {k: v for k, v in truth.items() if r0 <= k[0] < r0 + 40 and c0 <= k[1] < c0 + 40}
        pts = np.c_[rng.uniform(m.x_min, m.x_min + 0.8, 30), rng.uniform(m.y_min, m.y_min + 0.8, 30), np.zeros(30)]
        gi, gj = np.floor(pts[:, 0] / 0.02).astype(int), np.floor(pts[:, 1] / 0.02).astype(int)
        pts[:, 2] = world_value(gi, gj)
        m.fuse_points(pts, np.full(30, 1e-4), float(step))
        truth.update({(a, b): world_value(a, b) for a, b in zip(gi, gj)})
    want = np.full((40, 40), np.nan)
    r0, c0 = m.origin_index
    for (a, b), v in truth.items():
        want[a - r0, b - c0] = v
    np.testing.assert_allclose(m.elevation, want, rtol=0, atol=1e-12)
    xs, ys = m.cell_centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    np.testing.assert_array_equal(m.height_at(X, Y), m.elevation)
    assert len(truth) > 50


def test_clear_forgets_everything():
    m = ElevationMap()
    fill(m)
    m.clear()
    assert np.isnan(m.elevation).all() and np.isnan(m.variance).all() and np.isnan(m.last_update_s).all()


def test_height_at_shapes_and_off_map():
    m = ElevationMap()
    m.fuse_points(np.array([[0.01, 0.01, 0.5]]), np.array([1e-4]), 0.0)
    assert isinstance(m.height_at(0.01, 0.01), float)
    assert m.height_at(np.array([[0.01, 5.0]]), 0.01).shape == (1, 2)
    assert np.isnan(m.height_at(np.nan, 0.0)) and np.isnan(m.height_at(0.0, np.inf))
