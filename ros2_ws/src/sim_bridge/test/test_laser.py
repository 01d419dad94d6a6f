"""The analytic laser: hand-computed distances, REP-117 conventions, noise, and pybullet.rayTestBatch."""

from __future__ import annotations


import numpy as np
import pybullet as p
import pytest
from test_worlds import small_world

from sim_bridge.robot.model import ANYMAL_B
from sim_bridge.sensors.laser import LaserConfig, LaserScanner, ray_box_distances, ray_floor_distances
from sim_bridge.worlds.builder import build_pybullet_world
from sim_bridge.worlds.geometry import TerrainGeometry
from sim_bridge.worlds.spec import load_suite

EXACT = LaserConfig(noise_sigma_m=0.0)
I_FRONT = 540  # the ray at angle 0
I_LEFT = 900  # the ray at +90 deg (0.25 deg per ray)


def pose(p_world, R=np.eye(3)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p_world
    return T


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


LOOK_DOWN = rot_y(np.pi / 2)  # laser x -> world -z, laser y -> world y


@pytest.fixture(scope="module")
def geo() -> TerrainGeometry:
    return TerrainGeometry.from_spec(small_world())


# --------------------------------------------------------------------------- ray_box_distances
UNIT = (np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 1.0, 1.0]]))
S2 = np.sqrt(0.5)


@pytest.mark.parametrize(
    "origin, direction, expected",
    [
        ((-1, 0.5, 0.5), (1, 0, 0), 1.0),  # face on
        ((0.5, 0.5, 2.0), (0, 0, -1), 1.0),  # from above
        ((-1, -1, 0.5), (S2, S2, 0), np.sqrt(2.0)),  # exactly through the edge x = y = 0 (closed box)
        ((-1, 2.0, 0.5), (1, 0, 0), np.inf),  # passes beside
        ((2.0, 0.5, 0.5), (1, 0, 0), np.inf),  # box behind the origin
        ((0.5, 0.5, 0.5), (0, 1, 0), 0.0),  # origin inside
        ((-1, 1.0, 0.5), (1, 0, 0), 1.0),  # parallel, in the face plane y = 1 (faces belong to the box)
        ((-1, 1.0 + 1e-9, 0.5), (1, 0, 0), np.inf),  # parallel, just outside
        ((-1, 0.5, 0.5), (1, -0.0, -0.0), 1.0),  # negative zeros
        ((3.0, 0.5, 0.5), (-0.6, 0, 0.8), np.inf),  # rises over it
        ((2.0, 0.5, 2.0), (-0.6, 0, -0.8), 5.0 / 3.0),  # face x = 1 at z = 2 - 0.8 * 5/3 = 0.67
        ((1.5, 0.5, 2.0), (-0.6, 0, -0.8), 1.25),  # top z = 1 at x = 1.5 - 0.6 * 1.25 = 0.75
        ((3.0, 0.5, 0.5), (-0.8, 0, -0.6), np.inf),  # under it: reaches x = 1 at z = -1
    ],
)
def test_ray_box_hand_cases(origin, direction, expected):
    d = ray_box_distances(np.array(origin, float), np.array([direction], float), *UNIT)
    assert d.shape == (1,)
    assert d[0] == pytest.approx(expected, abs=1e-12) if np.isfinite(expected) else d[0] == np.inf


def test_ray_box_nearest_box_range_and_batch_forms():
    lo = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    hi = np.array([[1.0, 1.0, 1.0], [4.0, 1.0, 1.0]])
    origins = np.array([[-1.0, 0.5, 0.5], [2.0, 0.5, 0.5], [2.0, 0.5, 0.5], [5.0, 0.5, 0.5]])
    dirs = np.array([[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    np.testing.assert_allclose(ray_box_distances(origins, dirs, lo, hi), [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(ray_box_distances(origins, dirs, lo, hi, max_range=0.9), [np.inf] * 4)
    # one shared origin == the same origin repeated per ray
    rng = np.random.default_rng(1)
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.array([-0.5, 0.3, 0.4])
    a = ray_box_distances(o, d, lo, hi)
    b = ray_box_distances(np.tile(o, (500, 1)), d, lo, hi)
    np.testing.assert_array_equal(a, b)
    assert np.isfinite(a).sum() > 50 and np.isinf(a).sum() > 50
    assert ray_box_distances(o, d, np.zeros((0, 3)), np.zeros((0, 3))).shape == (500,)


def test_ray_floor():
    o = np.array([0.0, 0.0, 1.0])
    d = np.array([[0.0, 0.0, -1.0], [0.6, 0.0, -0.8], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(ray_floor_distances(o, d, -1.0), [2.0, 2.5, np.inf, np.inf])
    assert ray_floor_distances(o, d, -1.0, max_range=2.2)[1] == np.inf


# --------------------------------------------------------------------------- the scanner
def test_config_angles():
    cfg = LaserConfig()
    a = cfg.angles()
    assert a.shape == (1081,)
    assert a[0] == pytest.approx(-3 * np.pi / 4) and a[-1] == pytest.approx(3 * np.pi / 4)
    assert cfg.angle_increment == pytest.approx(np.deg2rad(0.25))
    assert a[I_FRONT] == pytest.approx(0.0, abs=1e-12) and a[I_LEFT] == pytest.approx(np.pi / 2)
    assert cfg.scan_time_s == pytest.approx(0.025)
    with pytest.raises(ValueError, match="range_min_m"):
        LaserConfig(range_min_m=5.0, range_max_m=1.0)
    with pytest.raises(ValueError, match="num_rays"):
        LaserConfig(num_rays=1)


def test_horizontal_scan_hand_values(geo):
    sc = LaserScanner(EXACT, geo, seed=0)
    r = sc.scan(pose([0.5, 0.0, 0.3]))
    assert r.dtype == np.float32 and r.shape == (1081,)
    # +x at z = 0.3 passes under the nosing slab of riser 2 (z 0.37-0.40) and hits its face at 1.3.
    assert r[I_FRONT] == pytest.approx(0.8, abs=1e-6)
    # +y and everything backward: nothing (the floor is parallel to the scan plane) -> +inf.
    assert r[I_LEFT] == np.inf and r[0] == np.inf and r[-1] == np.inf
    # At z = 0.385 the ray hits the nosing slab's tip at x = 1.28.
    assert sc.scan(pose([0.5, 0.0, 0.385]))[I_FRONT] == pytest.approx(0.78, abs=1e-6)
    # Yawed +90 deg (laser x -> world +y) from the pit beside the first step, at z = 0.1: the
    # front ray hits the step's side face y = -0.5; the ray at +90 deg (world -x) nothing.
    r = sc.scan(pose([1.2, -0.8, 0.1], rot_z(np.pi / 2)))
    assert r[I_FRONT] == pytest.approx(0.3, abs=1e-6) and r[I_LEFT] == np.inf


def test_downward_scan_matches_closed_form(geo):
    """Looking straight down from (1.1, 0, 1.0): the scan plane is world y-z; ray a goes
    (0, sin a, -cos a). It hits the tread z = 0.2 where 0.8 |tan a| <= 0.5, else the pit floor
    z = -1 beyond the width (distance 2 / cos a), and nothing for |a| >= 90 deg."""
    sc = LaserScanner(EXACT, geo, seed=0)
    r = sc.scan(pose([1.1, 0.0, 1.0], LOOK_DOWN)).astype(float)
    a = EXACT.angles()
    c = np.cos(a)
    with np.errstate(divide="ignore"):
        expected = np.where(0.8 * np.abs(np.tan(a)) <= 0.5, 0.8 / c, 2.0 / c)
    expected[c <= 1e-12] = np.inf
    expected[expected > EXACT.range_max_m] = np.inf
    finite = np.isfinite(expected)
    np.testing.assert_array_equal(np.isfinite(r), finite)
    np.testing.assert_allclose(r[finite], expected[finite], atol=1e-5)
    # Over the nosing, just before it, and off the width.
    assert sc.scan(pose([0.99, 0.0, 1.0], LOOK_DOWN))[I_FRONT] == pytest.approx(0.8, abs=1e-6)
    assert sc.scan(pose([0.97, 0.0, 1.0], LOOK_DOWN))[I_FRONT] == pytest.approx(1.0, abs=1e-6)
    assert sc.scan(pose([1.1, 0.8, 1.0], LOOK_DOWN))[I_FRONT] == pytest.approx(2.0, abs=1e-6)


def test_rep117_no_return_and_too_close(geo):
    sc = LaserScanner(EXACT, geo, seed=0)
    r = sc.scan(pose([0.95, 0.0, 0.1]))  # 0.05 m from the first riser
    assert r[I_FRONT] == -np.inf
    far = LaserScanner(LaserConfig(noise_sigma_m=0.0, range_max_m=0.5), geo, seed=0)
    assert far.scan(pose([0.5, 0.0, 0.3]))[I_FRONT] == np.inf  # the wall is 0.8 m away
    inside = sc.scan(pose([1.1, 0.0, 0.1]))  # origin inside a step box
    assert np.all(inside == -np.inf)
    noisy = LaserScanner(LaserConfig(), geo, seed=0).scan(pose([1.1, 0.0, 1.0], LOOK_DOWN))
    assert not np.isnan(noisy).any()
    fin = noisy[np.isfinite(noisy)]
    assert fin.min() >= 0.1 and fin.max() <= 30.0


def test_noise_statistics_and_determinism(geo):
    cfg = LaserConfig(noise_sigma_m=0.01)
    T = pose([1.1, 0.0, 1.0], LOOK_DOWN)
    sc = LaserScanner(cfg, geo, seed=42)
    exact = sc.scan_exact(T)
    scans = np.stack([sc.scan(T) for _ in range(150)]).astype(float)
    hit = np.isfinite(exact)
    assert np.all(np.isinf(scans[:, ~hit]))  # no return stays no return
    res = (scans[:, hit] - exact[hit]).ravel()
    n = res.size
    assert abs(res.mean()) < 5 * 0.01 / np.sqrt(n)
    assert res.std() == pytest.approx(0.01, rel=0.03)
    assert np.mean(np.abs(res) < 0.01) == pytest.approx(0.6827, abs=0.01)  # Gaussian: P(|e| < sigma)
    # same seed -> same scans; another seed -> other noise; reset restarts the stream
    again = LaserScanner(cfg, geo, seed=42)
    np.testing.assert_array_equal(again.scan(T), scans[0].astype(np.float32))
    assert not np.array_equal(LaserScanner(cfg, geo, seed=43).scan(T), scans[0].astype(np.float32))
    sc.reset(42)
    np.testing.assert_array_equal(sc.scan(T), scans[0].astype(np.float32))


# --------------------------------------------------------------------------- against PyBullet
def _robot_poses(g: TerrainGeometry) -> list[np.ndarray]:
    """T_world_laser for the robot's base at several places: start, climbing (pitched up), on the
    landing yawed, descending (pitched down), offset sideways near the edge of the course."""
    out = []
    s = g.start_pose
    specs = [
        (s.x, s.y, s.yaw, 0.0),
        (g.step_edges_x[0] + 0.3, 0.1, 0.05, -0.5),
        (0.5 * (g.treads[0].x_end + g.x_end), -0.2, 0.6, 0.0),
        (g.step_edges_x[-1] - 0.2, 0.0, -0.1, 0.45),
        (g.final_flat.x_start + 0.3, 0.4, np.pi, 0.0),
    ]
    for x, y, yaw, pitch in specs:
        z = g.height_at(x, y) + 0.5
        T_world_base = pose([x, y, z], rot_z(yaw) @ rot_y(pitch))
        out.append(T_world_base @ ANYMAL_B.T_base_laser())
    return out


def _pybullet_hits(cid: int, T: np.ndarray, dirs_laser: np.ndarray, range_max: float):
    """(ranges (R,) with +inf for no hit, hit points (R, 3)) from one pybullet.rayTestBatch."""
    o = T[:3, 3]
    d = dirs_laser @ T[:3, :3].T
    frm = np.tile(o, (d.shape[0], 1))
    hits = p.rayTestBatch(frm.tolist(), (frm + range_max * d).tolist(), physicsClientId=cid)
    pts = np.array([h[3] for h in hits])
    hit = np.array([h[0] >= 0 for h in hits])
    return np.where(hit, np.linalg.norm(pts - o, axis=1), np.inf), pts


def _face_distances(g: TerrainGeometry, pts: np.ndarray) -> np.ndarray:
    """(n, B, 6) |distance| of each point to the 6 face planes of each box."""
    return np.abs(np.concatenate([pts[:, None, :] - g.boxes_min[None], g.boxes_max[None] - pts[:, None, :]], axis=2))


def _surface_distance(g: TerrainGeometry, pts: np.ndarray) -> np.ndarray:
    """(n,) distance of each point to the terrain's surface (union of boxes and the floor plane)."""
    outside = np.maximum(np.maximum(g.boxes_min[None] - pts[:, None], pts[:, None] - g.boxes_max[None]), 0.0)
    d_out = np.linalg.norm(outside, axis=2)
    d_in = _face_distances(g, pts).min(axis=2)
    d_box = np.where(d_out > 0, d_out, d_in).min(axis=1)
    return np.minimum(d_box, np.abs(pts[:, 2] - g.floor_z))


def _near_box_edge(g: TerrainGeometry, pts: np.ndarray, tol: float) -> np.ndarray:
    """(n,) True where a point is within tol of a box (L-inf) and of two of its face planes."""
    on_box = (_surface_distance(g, pts)[:, None] <= tol) & np.all(
        (pts[:, None] >= g.boxes_min[None] - tol) & (pts[:, None] <= g.boxes_max[None] + tol), axis=2
    )
    two_faces = (_face_distances(g, pts) <= tol).sum(axis=2) >= 2
    return np.any(on_box & two_faces, axis=1)


@pytest.fixture(scope="module")
def bullet_worlds():
    """(geometry, client id) for the nosed+jittered small world and two suite worlds."""
    from test_worlds import WORLDS_DIR

    train = load_suite(WORLDS_DIR / "train.yaml")
    nosed = next(
        w for w in train if any(getattr(s, "nosing", 0) > 0 and getattr(s, "rise_jitter", 0) > 0 for s in w.segments)
    )
    worlds = [
        small_world(seed=5, rise_jitter=0.01, tread_jitter=0.01),
        nosed,
        load_suite(WORLDS_DIR / "smoke.yaml").worlds[0],
    ]
    out = []
    for w in worlds:
        g = TerrainGeometry.from_spec(w)
        cid = p.connect(p.DIRECT)
        build_pybullet_world(g, cid)
        out.append((g, cid))
    yield out
    for _, cid in out:
        p.disconnect(cid)


BULLET_TOL_M = 1.05e-3
"""Bullet's box ray test (a GJK convex cast) puts its hit points up to 1.0 mm off the true faces."""


def test_matches_raytestbatch(bullet_worlds):
    """Full scans from 5 robot poses in 3 worlds against pybullet.rayTestBatch on the built world.

    Ours is exact (the closed-form tests above); Bullet's box ray test is not: on ~0.5 % of the
    rays its hit lies up to 1 mm off the face, which along a grazing ray is a few mm of range, and
    a ray grazing a box edge may hit or miss. So: >= 99.5 % of all rays (>= 98 % of every scan's)
    agree to 1e-4 m;
    every Bullet hit lies within its tolerance of our surface; ours lie exactly on it; and where
    the two hit different surfaces, one of the hits is within that tolerance of a box edge.
    """
    checked, errs = 0, []
    for g, cid in bullet_worlds:
        sc = LaserScanner(EXACT, g, seed=0)
        for T in _robot_poses(g):
            ours = sc.scan_exact(T)
            ref, ref_pts = _pybullet_hits(cid, T, sc.dirs_laser, EXACT.range_max_m)
            np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
            fin = np.isfinite(ref)
            assert fin.sum() > 300
            err = np.abs(ours[fin] - ref[fin])
            assert np.mean(err <= 1e-4) >= 0.98, np.sort(err)[-20:]
            errs.append(err)
            d_world = sc.dirs_laser[fin] @ T[:3, :3].T
            our_pts = T[:3, 3] + ours[fin, None] * d_world
            assert _surface_distance(g, our_pts).max() <= 1e-9
            assert _surface_distance(g, ref_pts[fin]).max() <= BULLET_TOL_M
            other = err > 0.01
            grazing = _near_box_edge(g, our_pts[other], BULLET_TOL_M) | _near_box_edge(
                g, ref_pts[fin][other], BULLET_TOL_M
            )
            assert grazing.all(), (our_pts[other][~grazing], ref_pts[fin][other][~grazing])
            checked += 1
    assert checked == 15
    errs = np.concatenate(errs)
    assert np.mean(errs <= 1e-4) >= 0.995


def test_bench_laser_reports_its_figures():
    """The speed comparison lives in `gail-footstep bench --only laser`; here only its shape."""
    from sim_bridge.bench import bench_laser

    figures = bench_laser(repeats=3)
    assert set(figures) == {"laser_scan_ms", "laser_raytestbatch_ms", "laser_speedup_vs_raytestbatch"}
    assert all(np.isfinite(v) and v > 0.0 for v in figures.values())
    assert figures["laser_speedup_vs_raytestbatch"] == pytest.approx(
        figures["laser_raytestbatch_ms"] / figures["laser_scan_ms"])
