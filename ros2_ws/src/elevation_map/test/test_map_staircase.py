"""Scans simulated over a known staircase (sim_bridge worlds + laser) against the true terrain.

The robot's base glides along the course at 0.3 m/s, 0.45 m above the terrain under it, and the
Hokuyo-like scanner (1081 rays, 40 Hz, 1 cm range noise) at the model's mount scans at every 25 ms.

Where the comparison is made: the map is exact only where a cell holds one surface. Cells within
5 cm of a step edge are left out: the laser's range noise (sigma 1 cm along a beam ~45 deg down)
spreads riser points up to ~2-3 cm into the lower tread's cells, and the top-surface rule keeps the
highest of them; the same goes for the course's side walls (the pit beyond is 1 m down).
"""

from __future__ import annotations

import numpy as np
import pytest
from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.robot.transforms import make_T
from sim_bridge.sensors.laser import LaserConfig, LaserScanner
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import FlatSpec, StairsSpec, StartPose, WorldSpec

from elevation_map.core import ElevationMap, ElevationMapConfig

BASE_HEIGHT_M = 0.45
WORLD = WorldSpec(
    name="map_test_stairs",
    width=1.5,
    segments=(
        FlatSpec(1.6),
        StairsSpec(steps=4, rise=0.15, tread=0.3),
        FlatSpec(1.2),
        StairsSpec(steps=4, rise=-0.15, tread=0.3),
        FlatSpec(1.5),
    ),
    start=StartPose(x=0.9),
)
FLAT = WorldSpec(name="map_test_flat", width=1.5, segments=(FlatSpec(8.0),), start=StartPose(x=0.9))


def T_odom_base(geometry: TerrainGeometry, x: float) -> np.ndarray:
    return make_T(np.array([x, 0.0, float(geometry.height_at(x, 0.0)) + BASE_HEIGHT_M]), np.eye(3))


def walk(m: ElevationMap, geometry, x0: float, x1: float, t0: float = 0.0, speed=0.3, seed=0, record_hits=None):
    """Scan at 40 Hz while the base moves from x0 to x1; returns the end time."""
    cfg = LaserConfig()
    scanner = LaserScanner(cfg, geometry, seed=seed)
    angles = cfg.angles()
    n = int(round((x1 - x0) / speed * cfg.rate_hz)) + 1
    for i in range(n):
        t = t0 + i / cfg.rate_hz
        x = x0 + speed * (t - t0)
        T_base = T_odom_base(geometry, x)
        T_laser = T_base @ ANYMAL_B.T_base_laser()
        ranges = scanner.scan(T_laser)
        m.move_to(T_base[0, 3], T_base[1, 3])
        m.fuse_scan(ranges, angles, T_laser, t)
        if record_hits is not None:
            ok = np.isfinite(ranges)
            u = angles[ok]
            p = T_laser[:3, 3] + ranges[ok][:, None] * (
                np.outer(np.cos(u), T_laser[:3, 0]) + np.outer(np.sin(u), T_laser[:3, 1])
            )
            record_hits.append(np.floor(p[:, :2] / m.resolution_m).astype(int))
    return t0 + (n - 1) / cfg.rate_hz


def comparable(m: ElevationMap, g: TerrainGeometry):
    xs, ys = m.cell_centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    away = (g.edge_distance(X) > 0.05) & (np.abs(np.abs(Y) - g.width / 2) > 0.05)
    return X, Y, away


@pytest.fixture(scope="module")
def climbed():
    g = TerrainGeometry.from_spec(WORLD)
    m = ElevationMap()
    hits = []
    # The scan plane meets flat ground on a line ~0.83 m ahead of the base: start early enough that
    # the line sweeps the floor before the first riser (x = 1.6).
    walk(m, g, 0.5, 2.4, record_hits=hits)
    return g, m, hits


def test_observed_cells_match_the_true_height(climbed):
    g, m, _ = climbed
    X, Y, away = comparable(m, g)
    h, sigma = m.elevation, np.sqrt(m.variance)
    err = np.abs(h - g.height_at(X, Y))
    known = np.isfinite(h) & away
    assert known.sum() > 3500  # ~1.5 m x 1.5 m of stairs and floor in view
    assert (err[known] <= 0.02).mean() >= 0.995
    # Cells seen more than a few times (sigma < 8 mm) are all within 2 cm; none is off by > 4 sigma.
    well_seen = known & (sigma < 0.008)
    assert well_seen.sum() > 0.9 * known.sum()
    assert err[well_seen].max() <= 0.02
    assert (err[known] / sigma[known]).max() < 4.0
    # Every tread in view was observed, at its own height.
    for tread in g.treads[1:4]:
        on = known & (X > tread.x_start + 0.05) & (X < tread.x_end - 0.05) & (np.abs(Y) < 0.5)
        assert on.sum() > 100
        assert np.median(h[on]) == pytest.approx(tread.z, abs=0.005)


def test_unobserved_cells_are_nan(climbed):
    g, m, hits = climbed
    r0, c0 = m.origin_index
    hit = np.zeros((200, 200), bool)
    idx = np.concatenate(hits) - [r0, c0]
    idx = idx[(idx >= 0).all(1) & (idx < 200).all(1)]
    hit[idx[:, 0], idx[:, 1]] = True
    known = np.isfinite(m.elevation)
    assert not (known & ~hit).any()  # a cell is known only if some return landed in it
    assert np.array_equal(known, np.isfinite(m.variance))
    assert np.isnan(m.elevation[~hit]).all()
    xs, _ = m.cell_centres()
    assert np.isnan(m.elevation[xs < 1.2]).all()  # the scan line started ~0.8 m ahead of the base


def test_map_is_aligned_with_the_world_after_moving(climbed):
    g, m, _ = climbed
    assert m.origin_index == (int(np.floor(2.4 / 0.02 + 0.5)) - 100, -100)  # it moved 75 cells
    xs, ys = m.cell_centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    np.testing.assert_array_equal(m.height_at(X, Y), m.elevation)
    # The first riser (x = 1.6) is where the map says the height jumps, to the cell.
    row = m.elevation[:, 100]
    lower = np.nanmedian(row[(xs > 1.5) & (xs < 1.58)])
    upper = np.nanmedian(row[(xs > 1.62) & (xs < 1.7)])
    assert lower == pytest.approx(0.0, abs=0.01) and upper == pytest.approx(0.15, abs=0.01)


def test_stale_heights_are_removed_by_later_rays():
    """Map the stairs, then the stairs vanish (a flat world scanned from the same poses 2 s later):
    the rays now pass below the stale step cells, which must not survive as phantom steps."""
    g = TerrainGeometry.from_spec(WORLD)
    flat = TerrainGeometry.from_spec(FLAT)

    def phantom_cells(cleanup: bool) -> int:
        m = ElevationMap(ElevationMapConfig(visibility_cleanup=cleanup))
        walk(m, g, 0.6, 1.5)
        t = walk(m, flat, 0.6, 1.5, t0=10.0, seed=1)  # same stretch, now flat (base 0.45 m above it)
        X, Y, away = comparable(m, g)
        in_view = (X > 1.65) & (X < 2.2) & (np.abs(Y) < 0.4) & away
        assert t > 10.0
        return int(np.count_nonzero(in_view & (m.elevation > 0.05)))

    assert phantom_cells(cleanup=False) > 500  # without the cleanup the old steps stay
    assert phantom_cells(cleanup=True) == 0


def test_bad_ranges_are_dropped_and_counted():
    g = TerrainGeometry.from_spec(WORLD)
    cfg = LaserConfig()
    angles = cfg.angles()
    T_laser = T_odom_base(g, 0.9) @ ANYMAL_B.T_base_laser()
    ranges = LaserScanner(cfg, g, seed=0).scan(T_laser).astype(np.float64)
    good = np.isfinite(ranges)
    bad = ranges.copy()
    bad[0:10] = np.nan
    bad[10:20] = np.inf
    bad[20:30] = -np.inf
    bad[30:40] = 0.05  # below range_min
    bad[40:50] = 35.0  # above range_max
    m_ref, m_bad = ElevationMap(), ElevationMap()
    keep = good.copy()
    keep[:50] = False
    r_ref = np.where(keep, ranges, np.nan)
    m_ref.fuse_scan(r_ref, angles, T_laser, 0.0)
    res = m_bad.fuse_scan(bad, angles, T_laser, 0.0)
    assert (res.n_rays, res.n_nan, res.n_out_of_range) == (1081, 10, 20)
    assert res.n_inf == 20 + np.count_nonzero(~good[50:])
    assert res.points.n_points == np.count_nonzero(keep)
    np.testing.assert_array_equal(m_bad.elevation, m_ref.elevation)
    # The caller's tighter limits apply too.
    res = ElevationMap().fuse_scan(ranges, angles, T_laser, 0.0, range_max_m=1.0)
    assert res.n_out_of_range == np.count_nonzero(good & (ranges > 1.0))
    with pytest.raises(ValueError, match="angles"):
        m_bad.fuse_scan(ranges, angles[:-1], T_laser, 0.0)
    with pytest.raises(ValueError, match="T_map_laser"):
        m_bad.fuse_scan(ranges, angles, np.full((4, 4), np.nan), 0.0)
