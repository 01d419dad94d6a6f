"""Per-cell fusion rules of ElevationMap against hand-computed answers (module doc of
elevation_map.core.elevation_map). Default config: threshold 2.5, min var 9e-6, max var 9e-4,
multi-height noise 9e-6, scanning duration 1 s, 0.02 m cells, map centred on (0, 0)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from elevation_map.core import ElevationMap, ElevationMapConfig

# World (0.01, 0.01) lies in global cell (0, 0) = contract cell (100, 100) of a map centred at 0.
P = (0.01, 0.01)
RC = (100, 100)


def fuse(m: ElevationMap, z: float, var: float, t: float, xy=P):
    return m.fuse_points(np.array([[xy[0], xy[1], z]]), np.array([var]), t)


def cell(m: ElevationMap, rc=RC):
    return m.elevation[rc], m.variance[rc], m.last_update_s[rc]


def test_config_defaults_and_validation_names_the_field():
    cfg = ElevationMapConfig()
    assert (cfg.resolution_m, cfg.length_cells, cfg.mahalanobis_threshold) == (0.02, 200, 2.5)
    assert (cfg.sensor_min_radius_m, cfg.sensor_beam_angle, cfg.sensor_beam_constant_m) == (0.018, 0.0006, 0.0015)
    assert cfg.length_m == pytest.approx(4.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.resolution_m = 0.05  # type: ignore[misc]
    for kwargs, name in [
        ({"resolution_m": 0.0}, "resolution_m"),
        ({"length_cells": 1}, "length_cells"),
        ({"length_cells": 200.0}, "length_cells"),
        ({"max_variance_m2": 1e-6}, "max_variance_m2"),
        ({"scanning_duration_s": -1.0}, "scanning_duration_s"),
        ({"sensor_beam_angle": float("nan")}, "sensor_beam_angle"),
        ({"range_max_m": 0.05}, "range_max_m"),
        ({"visibility_cleanup": 1}, "visibility_cleanup"),
        ({"visibility_cleanup_ray_stride": 0}, "visibility_cleanup_ray_stride"),
    ]:
        with pytest.raises(ValueError, match=name):
            ElevationMapConfig(**kwargs)


def test_empty_map_is_all_nan_in_contract_layout():
    m = ElevationMap()
    assert m.elevation.shape == m.variance.shape == m.last_update_s.shape == (200, 200)
    assert np.isnan(m.elevation).all() and np.isnan(m.variance).all()
    xs, ys = m.cell_centres()
    assert (m.x_min, m.y_min) == (-2.0, -2.0)
    assert xs[0] == pytest.approx(-1.99) and ys[-1] == pytest.approx(1.99)


def test_first_point_initialises_the_cell():
    m = ElevationMap()
    c = fuse(m, 0.3, 1e-4, 0.0)
    assert (c.n_cells, c.n_initialised) == (1, 1)
    assert cell(m) == pytest.approx((0.3, 1e-4, 0.0))
    assert np.count_nonzero(np.isfinite(m.elevation)) == 1
    assert m.height_at(*P) == pytest.approx(0.3)


def test_kalman_update_inside_the_gate():
    m = ElevationMap()
    fuse(m, 0.30, 1e-4, 0.0)
    # m = 0.01 / sqrt(1e-4 + 1e-4) = 0.71 < 2.5: h = (1e-4 * 0.31 + 1e-4 * 0.30) / 2e-4, var = 1e-8 / 2e-4
    c = fuse(m, 0.31, 1e-4, 0.5)
    assert c.n_fused == 1
    assert cell(m) == pytest.approx((0.305, 5e-5, 0.5))
    # Unequal variances, z = 0.32 (var 1e-4): m = 0.015 / sqrt(1.5e-4) = 1.2;
    # h = (5e-5 * 0.32 + 1e-4 * 0.305) / 1.5e-4 = 0.31, var = 5e-5 * 1e-4 / 1.5e-4
    fuse(m, 0.32, 1e-4, 0.6)
    assert cell(m) == pytest.approx((0.31, 5e-9 / 1.5e-4, 0.6))


def test_gated_lower_point_within_scanning_duration_is_ignored():
    m = ElevationMap()
    fuse(m, 0.3, 1e-4, 0.0)
    c = fuse(m, 0.2, 1e-4, 0.5)  # m = 0.1 / sqrt(2e-4) = 7.1 > 2.5, lower, 0.5 s <= 1 s
    assert c.n_ignored == 1
    assert cell(m) == pytest.approx((0.3, 1e-4, 0.0))


def test_gated_higher_point_within_scanning_duration_overwrites():
    m = ElevationMap()
    fuse(m, 0.3, 1e-4, 0.0)
    c = fuse(m, 0.4, 2e-4, 1.0)  # within the window (<= 1 s), higher: re-initialise
    assert c.n_overwritten == 1
    assert cell(m) == pytest.approx((0.4, 2e-4, 1.0))


def test_gated_point_on_an_old_cell_adds_multi_height_noise():
    m = ElevationMap()
    fuse(m, 0.3, 1e-4, 0.0)
    for z in (0.2, 0.4):  # lower or higher: the cell is 2 s old, so only its variance grows
        c = fuse(m, z, 1e-4, 2.0)
        assert c.n_noise_added == 1
    # two gated measurements: var = 1e-4 + 2 * 9e-6, h and time kept
    assert cell(m) == pytest.approx((0.3, 1.18e-4, 0.0))


def test_min_variance_clamp():
    m = ElevationMap()
    fuse(m, 0.1, 1e-6, 0.0)  # below the 9e-6 floor from the start
    assert cell(m) == pytest.approx((0.1, 9e-6, 0.0))
    m2 = ElevationMap()
    fuse(m2, 0.1, 1e-5, 0.0)
    fuse(m2, 0.1, 1e-5, 0.1)  # fused 5e-6 -> clamped to 9e-6
    assert cell(m2) == pytest.approx((0.1, 9e-6, 0.1))


def test_max_variance_invalidates_then_the_next_point_reinitialises():
    m = ElevationMap()
    fuse(m, 0.3, 8.95e-4, 0.0)
    c = fuse(m, 0.8, 1e-4, 2.0)  # m = 0.5 / sqrt(9.95e-4) = 15.9: noise -> 9.04e-4 > 9e-4
    assert (c.n_noise_added, c.n_invalidated) == (1, 1)
    assert np.isnan(cell(m)).all()
    fuse(m, 0.8, 1e-4, 2.1)
    assert cell(m) == pytest.approx((0.8, 1e-4, 2.1))
    c = fuse(ElevationMap(), 0.3, 1e-3, 0.0)  # a first point already beyond max_variance
    assert c.n_invalidated == 1


def test_several_points_in_one_cell_top_surface_inverse_variance_rule():
    pts = np.array([[0.011, 0.012, 0.30], [0.015, 0.003, 0.31], [0.019, 0.019, 0.10]])
    var = np.array([1e-4, 4e-4, 1e-4])
    m = ElevationMap()
    c = m.fuse_points(pts, var, 0.0)
    # top = 0.31; 0.30 is 0.01 <= 2.5 * 0.01 below it (kept), 0.10 is 0.21 below (a riser point, dropped).
    # z = (0.30 / 1e-4 + 0.31 / 4e-4) / (1 / 1e-4 + 1 / 4e-4) = 0.302, var = 1 / 12500 = 8e-5
    assert (c.n_points, c.n_cells, c.n_below_top, c.n_initialised) == (3, 1, 1, 1)
    assert cell(m) == pytest.approx((0.302, 8e-5, 0.0))
    # ... which is what fusing the kept points one after the other gives:
    seq = ElevationMap()
    fuse(seq, 0.30, 1e-4, 0.0)
    fuse(seq, 0.31, 4e-4, 0.0)
    assert cell(seq) == pytest.approx(cell(m))
    # ... in any order of the batch.
    for perm in ([2, 1, 0], [1, 2, 0]):
        m2 = ElevationMap()
        m2.fuse_points(pts[perm], var[perm], 0.0)
        np.testing.assert_array_equal(m2.elevation, m.elevation)


def test_batch_measurement_goes_through_the_gate_once():
    m = ElevationMap()
    fuse(m, 0.30, 1e-4, 0.0)
    # Two points 0.30 and 0.32 (var 2e-4 each) -> one measurement 0.31, var 1e-4, then Kalman with the
    # cell: m = 0.01 / sqrt(2e-4) < 2.5 -> h = 0.305, var = 5e-5.
    m.fuse_points(np.array([[0.01, 0.01, 0.30], [0.005, 0.005, 0.32]]), np.array([2e-4, 2e-4]), 0.1)
    assert cell(m) == pytest.approx((0.305, 5e-5, 0.1))


def test_invalid_and_outside_points_are_dropped_and_counted():
    m = ElevationMap()
    pts = np.array(
        [
            [0.01, 0.01, 0.2],  # good
            [np.nan, 0.0, 0.1],
            [0.0, np.inf, 0.1],
            [0.03, 0.01, np.nan],
            [0.05, 0.01, 0.1],  # variance 0
            [0.07, 0.01, 0.1],  # variance -1
            [0.09, 0.01, 0.1],  # variance NaN
            [2.5, 0.0, 0.1],  # off the 4 m map
            [0.0, -2.01, 0.1],
        ]
    )
    var = np.array([1e-4, 1e-4, 1e-4, 1e-4, 0.0, -1.0, np.nan, 1e-4, 1e-4])
    c = m.fuse_points(pts, var, 0.0)
    assert (c.n_points, c.n_invalid, c.n_outside_map, c.n_cells) == (9, 6, 2, 1)
    assert np.count_nonzero(np.isfinite(m.elevation)) == 1 and cell(m)[0] == pytest.approx(0.2)
    assert m.fuse_points(np.zeros((0, 3)), np.zeros(0), 1.0).n_points == 0
    with pytest.raises(ValueError, match="variances"):
        m.fuse_points(pts, var[:3], 0.0)
    with pytest.raises(ValueError, match="stamp"):
        m.fuse_points(pts, var, float("nan"))


def test_map_edges_belong_to_the_documented_cells():
    m = ElevationMap()
    # x = -2.0 is the first row's lower edge (inside), x = +2.0 is outside.
    c = m.fuse_points(np.array([[-2.0, -2.0, 0.1], [2.0, 0.0, 0.1], [1.9999, 1.9999, 0.2]]), np.full(3, 1e-4), 0.0)
    assert (c.n_cells, c.n_outside_map) == (2, 1)
    assert m.elevation[0, 0] == pytest.approx(0.1) and m.elevation[199, 199] == pytest.approx(0.2)
