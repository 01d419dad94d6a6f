"""World specs, the strict suite loader and the exact terrain geometry, against hand-computed answers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim_bridge.worlds.geometry import PIT_DEPTH_M, TerrainGeometry, Tread
from sim_bridge.worlds.spec import (
    FlatSpec,
    StairsSpec,
    StartPose,
    WorldSpec,
    WorldSpecError,
    load_suite,
    resolve_suite_path,
)

WORLDS_DIR = Path(__file__).resolve().parents[1] / "worlds"
TOOLS_SCRIPT = Path(__file__).resolve().parents[4] / "tools" / "make_suites.py"


def small_world(seed: int = 0, **stairs_kw) -> WorldSpec:
    """flat 1.0 | 2 steps up (0.2 x 0.3, nosing 0.02) | flat 0.5 | 2 steps down (0.1 x 0.4, nosing 0.03)
    | flat 1.0; width 1.0."""
    return WorldSpec(
        name="small",
        width=1.0,
        segments=(
            FlatSpec(1.0),
            StairsSpec(steps=2, rise=0.2, tread=0.3, nosing=0.02, **stairs_kw),
            FlatSpec(0.5),
            StairsSpec(steps=2, rise=-0.1, tread=0.4, nosing=0.03),
            FlatSpec(1.0),
        ),
        start=StartPose(0.5, 0.0, 0.0),
        seed=seed,
    )


# Hand layout of small_world(): risers at x = 1.0, 1.3 (up, edges 0.98, 1.28) and 2.1, 2.5
# (down, edges 2.13, 2.53); levels z = 0, 0.2, 0.4, 0.4, 0.3, 0.2, 0.2; x_end = 3.9.
EXPECTED_TREADS = [
    (0.0, 0.98, 0.0, 0, "flat"),
    (0.98, 1.28, 0.2, 1, "tread"),
    (1.28, 1.6, 0.4, 1, "tread"),
    (1.6, 2.13, 0.4, 2, "flat"),
    (2.13, 2.53, 0.3, 3, "tread"),
    (2.53, 2.9, 0.2, 3, "tread"),
    (2.9, 3.9, 0.2, 4, "flat"),
]


@pytest.fixture(scope="module")
def geo() -> TerrainGeometry:
    return TerrainGeometry.from_spec(small_world())


def test_treads_edges_and_extent(geo):
    got = [(t.x_start, t.x_end, t.z, t.segment_index, t.kind) for t in geo.treads]
    assert len(got) == len(EXPECTED_TREADS)
    for g, e in zip(got, EXPECTED_TREADS):
        assert g[:3] == pytest.approx(e[:3], abs=1e-12) and g[3:] == e[3:]
    np.testing.assert_allclose(geo.step_edges_x, [0.98, 1.28, 2.13, 2.53], atol=1e-12)
    np.testing.assert_allclose([r.x for r in geo.risers], [1.0, 1.3, 2.1, 2.5], atol=1e-12)
    assert [r.direction for r in geo.risers] == [1, 1, -1, -1]
    assert geo.x_end == pytest.approx(3.9)
    assert geo.highest_level_z == pytest.approx(0.4)
    assert geo.lowest_level_z == pytest.approx(0.0)
    assert geo.floor_z == pytest.approx(-PIT_DEPTH_M)
    assert geo.final_flat == Tread(2.9, 3.9, pytest.approx(0.2), 4, "flat")
    assert geo.start_pose == StartPose(0.5, 0.0, 0.0)
    assert geo.start_z == 0.0


def test_boxes_one_per_level_plus_nosing_slabs(geo):
    assert geo.num_boxes == 7 + 4
    assert geo.box_kind == ("level",) * 7 + ("nosing",) * 4
    np.testing.assert_allclose(geo.boxes_min[:, 1], -0.5)
    np.testing.assert_allclose(geo.boxes_max[:, 1], 0.5)
    np.testing.assert_allclose(geo.boxes_min[:7, 2], -1.0)  # level boxes reach down to the floor
    # nosing slabs: x ranges toward the lower side, 0.03 m thick (capped at rise / 2 = 0.05)
    np.testing.assert_allclose(geo.boxes_min[7:, 0], [0.98, 1.28, 2.1, 2.5], atol=1e-12)
    np.testing.assert_allclose(geo.boxes_max[7:, 0], [1.0, 1.3, 2.13, 2.53], atol=1e-12)
    np.testing.assert_allclose(geo.boxes_max[7:, 2], [0.2, 0.4, 0.4, 0.3], atol=1e-12)
    np.testing.assert_allclose(geo.boxes_min[7:, 2], [0.17, 0.37, 0.37, 0.27], atol=1e-12)
    assert not geo.boxes_min.flags.writeable


def test_height_at_hand_values(geo):
    xs = [0.5, 0.97, 0.99, 1.0, 1.1, 1.29, 2.12, 2.14, 2.6, 3.5]
    zs = [0.0, 0.0, 0.2, 0.2, 0.2, 0.4, 0.4, 0.3, 0.2, 0.2]
    np.testing.assert_allclose(geo.height_at(np.array(xs), 0.0), zs, atol=1e-12)
    np.testing.assert_allclose(geo.profile(xs), zs, atol=1e-12)
    # On an edge the higher side wins (closed surfaces).
    assert geo.height_at(0.98, 0.0) == pytest.approx(0.2)
    assert geo.height_at(2.13, 0.0) == pytest.approx(0.4)
    # Beyond the width and outside [0, x_end]: the pit floor.
    assert geo.height_at(1.1, 0.5) == pytest.approx(0.2)  # the side face is still on the course
    assert geo.height_at(1.1, 0.51) == pytest.approx(-1.0)
    assert geo.height_at(-0.01, 0.0) == pytest.approx(-1.0)
    assert geo.height_at(3.91, 0.0) == pytest.approx(-1.0)
    # Broadcasting (x, y) grids.
    assert geo.height_at(np.zeros((3, 1)) + 1.1, np.array([[-0.6, 0.0, 0.6]])).shape == (3, 3)


def test_height_at_equals_top_of_covering_boxes():
    """Independent of the profile: the highest box top over (x, y), from the boxes themselves."""
    g = TerrainGeometry.from_spec(small_world(seed=3, rise_jitter=0.01, tread_jitter=0.02))
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.5, g.x_end + 0.5, 4000)
    y = rng.uniform(-0.7, 0.7, 4000)
    inside = (
        (x[:, None] >= g.boxes_min[None, :, 0]) & (x[:, None] <= g.boxes_max[None, :, 0])
        & (y[:, None] >= g.boxes_min[None, :, 1]) & (y[:, None] <= g.boxes_max[None, :, 1])
    )
    expected = np.where(inside, g.boxes_max[None, :, 2], g.floor_z).max(axis=1)
    np.testing.assert_array_equal(g.height_at(x, y), expected)


def test_edge_distance_and_tread_index(geo):
    np.testing.assert_allclose(geo.edge_distance(np.array([0.0, 1.1, 2.3, 3.9])), [0.98, 0.12, 0.17, 1.37], atol=1e-12)
    assert geo.edge_distance(1.28) == pytest.approx(0.0)
    assert geo.tread_index(0.5) == 0
    assert geo.tread_index(1.1) == 1
    assert geo.tread_index(0.98) == 1  # on an edge: the higher tread
    assert geo.tread_index(2.13) == 3
    np.testing.assert_array_equal(geo.tread_index(np.array([-0.1, 2.2, 2.6, 3.0, 4.0])), [-1, 4, 5, 6, -1])
    assert geo.tread_index(1.1, y=0.6) == -1
    assert geo.tread_at(2.2).z == pytest.approx(0.3)
    assert geo.tread_at(5.0) is None


def test_descent_without_nosing():
    """flat 1.0 | 3 steps down 0.15 x 0.25 | flat 1.0: edges at the risers, levels going negative."""
    w = WorldSpec("down", 1.2, (FlatSpec(1.0), StairsSpec(3, -0.15, 0.25), FlatSpec(1.0)), StartPose(0.5))
    g = TerrainGeometry.from_spec(w)
    np.testing.assert_allclose(g.step_edges_x, [1.0, 1.25, 1.5], atol=1e-12)
    assert [r.direction for r in g.risers] == [-1, -1, -1]
    np.testing.assert_allclose([t.z for t in g.treads], [0.0, -0.15, -0.3, -0.45, -0.45], atol=1e-12)
    assert g.highest_level_z == 0.0 and g.lowest_level_z == pytest.approx(-0.45)
    assert g.floor_z == pytest.approx(-1.45)
    assert g.final_flat.x_start == pytest.approx(1.75) and g.x_end == pytest.approx(2.75)
    assert g.num_boxes == 5  # no nosing slabs
    np.testing.assert_allclose(
        g.profile([0.9, 1.0, 1.1, 1.3, 1.6, 2.0, 3.0]), [0, 0, -0.15, -0.3, -0.45, -0.45, -1.45], atol=1e-12
    )
    # A start past the end of the first flat is rejected.
    with pytest.raises(ValueError, match="'start'"):
        WorldSpec("down", 1.2, w.segments, StartPose(1.1))


def test_flat_only_world_has_no_edges():
    w = WorldSpec("flat", 1.0, (FlatSpec(3.0),), StartPose(1.0))
    g = TerrainGeometry.from_spec(w)
    assert g.step_edges_x.shape == (0,)
    assert g.edge_distance(1.0) == np.inf
    assert g.num_boxes == 1


def test_jitter_is_uniform_bounded_and_deterministic():
    w = WorldSpec(
        "j", 1.5, (FlatSpec(1.5), StairsSpec(40, -0.15, 0.3, rise_jitter=0.01, tread_jitter=0.02), FlatSpec(1.5)),
        StartPose(0.7), seed=7,
    )
    rises, treads = w.step_dimensions(1)
    assert np.all(np.abs(rises + 0.15) <= 0.01) and np.all(np.abs(treads - 0.3) <= 0.02)
    assert np.all(rises < 0)
    assert np.std(rises) > 0.003 and np.std(treads) > 0.006  # uniform: std = half-width / sqrt(3)
    r2, t2 = w.step_dimensions(1)
    np.testing.assert_array_equal(rises, r2)
    np.testing.assert_array_equal(treads, t2)
    g1, g2 = TerrainGeometry.from_spec(w), TerrainGeometry.from_spec(w)
    np.testing.assert_array_equal(g1.boxes_max, g2.boxes_max)
    other = TerrainGeometry.from_spec(WorldSpec(w.name, w.width, w.segments, w.start, seed=8))
    assert not np.array_equal(g1.boxes_max, other.boxes_max)
    # The geometry uses exactly these dimensions.
    np.testing.assert_allclose(np.diff([r.x for r in g1.risers]), treads[:-1], atol=1e-12)
    np.testing.assert_allclose([r.z_low - r.z_high for r in g1.risers], rises, atol=1e-12)


def test_no_jitter_gives_nominal_steps():
    rises, treads = small_world().step_dimensions(1)
    np.testing.assert_array_equal(rises, [0.2, 0.2])
    np.testing.assert_array_equal(treads, [0.3, 0.3])


# --------------------------------------------------------------------------- the loader
GOOD = """\
suite: t
worlds:
  - name: up_a
    width: 1.2
    segments:
      - flat: 1.5
      - stairs: {steps: 3, rise: 0.15, tread: 0.3}
      - flat: 1.5
    start: {x: 0.6, y: 0.0, yaw: 0.0}
"""

BAD_CASES = {
    # id: (replace this, with this, key the message must name, world named or None)
    "unknown_stairs_key": ("tread: 0.3}", "tread: 0.3, riser: 0.1}", "riser", "up_a"),
    "unknown_world_key": ("    width: 1.2", "    width: 1.2\n    colour: red", "colour", "up_a"),
    "unknown_suite_key": ("suite: t", "suite: t\nauthor: me", "author", None),
    "missing_tread": (", tread: 0.3}", "}", "tread", "up_a"),
    "missing_width": ("    width: 1.2\n", "", "width", "up_a"),
    "missing_start": ("    start: {x: 0.6, y: 0.0, yaw: 0.0}\n", "", "start", "up_a"),
    "wrong_type_width": ("width: 1.2", "width: wide", "width", "up_a"),
    "wrong_type_steps": ("steps: 3", "steps: 3.5", "steps", "up_a"),
    "negative_tread": ("tread: 0.3", "tread: -0.2", "tread", "up_a"),
    "zero_tread": ("tread: 0.3", "tread: 0", "tread", "up_a"),
    "rise_too_high": ("rise: 0.15", "rise: 0.9", "rise", "up_a"),
    "rise_zero": ("rise: 0.15", "rise: 0.0", "rise", "up_a"),
    "zero_steps": ("steps: 3", "steps: 0", "steps", "up_a"),
    "zero_width": ("width: 1.2", "width: 0", "width", "up_a"),
    "negative_width": ("width: 1.2", "width: -1", "width", "up_a"),
    "negative_nosing": ("tread: 0.3}", "tread: 0.3, nosing: -0.01}", "nosing", "up_a"),
    "huge_jitter": ("tread: 0.3}", "tread: 0.3, rise_jitter: 0.1}", "rise_jitter", "up_a"),
    "start_off_first_flat": ("x: 0.6", "x: 2.0", "start", "up_a"),
    "start_off_width": ("y: 0.0,", "y: 0.7,", "start", "up_a"),
    "first_segment_stairs": ("      - flat: 1.5\n      - stairs", "      - stairs", "segments", "up_a"),
    "flat_negative": ("- flat: 1.5\n    start", "- flat: -1.5\n    start", "length", "up_a"),
    "duplicate_name": (None, None, "name", "up_a"),
    "duplicate_yaml_key": ("tread: 0.3}", "tread: 0.3, tread: 0.4}", "tread", None),
}


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "worlds" / "x.yaml"
    p.parent.mkdir(exist_ok=True)
    p.write_text(text)
    return p


def test_good_suite_loads(tmp_path):
    s = load_suite(_write(tmp_path, GOOD))
    assert s.name == "t" and s.names == ("up_a",)
    w = s.world("up_a")
    assert w.segments[1] == StairsSpec(3, 0.15, 0.3)
    assert w.start == StartPose(0.6, 0.0, 0.0)
    with pytest.raises(KeyError, match="up_a"):
        s.world("nope")


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_suite_error_names_file_world_and_key(tmp_path, case):
    old, new, key, world = BAD_CASES[case]
    if case == "duplicate_name":
        text = GOOD + GOOD.split("worlds:\n", 1)[1]
    else:
        assert old in GOOD
        text = GOOD.replace(old, new, 1)
    path = _write(tmp_path, text)
    with pytest.raises(WorldSpecError) as err:
        load_suite(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: "), msg
    assert f"'{key}'" in msg, msg
    if world is not None:
        assert f"world '{world}'" in msg, msg


def test_error_message_format(tmp_path):
    path = _write(tmp_path, GOOD.replace("tread: 0.3", "tread: -0.2"))
    with pytest.raises(WorldSpecError) as err:
        load_suite(path)
    assert str(err.value) == f"{path}: world 'up_a': segments[1] (stairs): key 'tread': must be > 0, got -0.2"


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    path = _write(tmp_path, GOOD.replace("steps: 3,", "steps: [3,"))
    with pytest.raises(WorldSpecError, match=r"x\.yaml: YAML syntax error at line 7"):
        load_suite(path)


def test_missing_file(tmp_path):
    with pytest.raises(WorldSpecError, match="cannot read"):
        load_suite(tmp_path / "nope.yaml")


def test_dataclass_validation_names_the_field():
    with pytest.raises(ValueError, match="'tread'"):
        StairsSpec(3, 0.15, -0.3)
    with pytest.raises(ValueError, match="'start'"):
        WorldSpec("w", 1.0, (FlatSpec(1.0),), StartPose(1.5))


# --------------------------------------------------------------------------- the suites
def _suite(name: str):
    return load_suite(WORLDS_DIR / f"{name}.yaml")


def _kind(w: WorldSpec) -> str:
    dirs = [s.direction for s in w.segments if isinstance(s, StairsSpec)]
    return {(1,): "up", (-1,): "down", (1, -1): "updown"}.get(tuple(dirs), "other")


def _combos(suite) -> set:
    return {
        (round(s.rise * 1000), round(s.tread * 1000), s.steps)
        for w in suite for s in w.segments if isinstance(s, StairsSpec)
    }


def test_suites_load_sizes_and_resolution():
    train, test, smoke = _suite("train"), _suite("test"), _suite("smoke")
    assert len(train) >= 30 and len(test) >= 10 and len(smoke) == 1
    assert [_kind(w) for w in smoke] == ["updown"]
    assert [s.steps for s in smoke.worlds[0].segments if isinstance(s, StairsSpec)] == [3, 3]
    assert resolve_suite_path("smoke").name == "smoke.yaml"


def test_train_and_test_are_disjoint():
    train, test = _suite("train"), _suite("test")
    assert not (_combos(train) & _combos(test))
    rises = lambda s: {abs(c[0]) for c in _combos(s)}  # noqa: E731
    treads = lambda s: {c[1] for c in _combos(s)}  # noqa: E731
    assert not (rises(train) & rises(test)) and not (treads(train) & treads(test))


@pytest.mark.parametrize("name", ["train", "test"])
def test_suite_within_ranges_and_covering(name):
    suite = _suite(name)
    kinds, nosed, jittered = set(), set(), set()
    all_rises, all_treads = [], []
    for w in suite:
        g = TerrainGeometry.from_spec(w)
        kinds.add(_kind(w))
        assert 1.0 <= w.width <= 2.0
        segs = w.segments
        assert segs[0].length >= 1.5 and segs[-1].length >= 1.5
        for s in segs[1:-1]:
            if isinstance(s, FlatSpec):
                assert s.length >= 1.2
        for i, s in enumerate(segs):
            if isinstance(s, StairsSpec):
                assert 3 <= s.steps <= 8 and 0.0 <= s.nosing <= 0.03
                assert s.rise_jitter <= 0.01 and s.tread_jitter <= 0.01
                nosed.add(s.nosing > 0)
                jittered.add(s.rise_jitter > 0)
                r, t = w.step_dimensions(i)
                all_rises += list(np.abs(r))
                all_treads += list(t)
        gap = g.step_edges_x[0] - w.start.x
        assert 0.6 - 1e-9 <= gap <= 1.0 + 1e-9, (w.name, gap)
        assert abs(w.start.yaw) <= 0.2 and abs(w.start.y) <= 0.1
        assert g.tread_index(w.start.x, w.start.y) == 0
    assert kinds == {"up", "down", "updown"}
    assert nosed == {True, False} and jittered == {True, False}
    # Every step after jitter stays inside the ranges, and the ranges are spanned.
    assert 0.10 - 1e-9 <= min(all_rises) and max(all_rises) <= 0.20 + 1e-9
    assert 0.25 - 1e-9 <= min(all_treads) and max(all_treads) <= 0.35 + 1e-9
    assert max(all_rises) - min(all_rises) > 0.07 and max(all_treads) - min(all_treads) > 0.07


@pytest.mark.skipif(not TOOLS_SCRIPT.is_file(), reason="tools/ only in the source checkout")
def test_generator_reproduces_committed_suites(tmp_path):
    subprocess.run([sys.executable, str(TOOLS_SCRIPT), "--out", str(tmp_path)], check=True, capture_output=True)
    for name in ("train.yaml", "test.yaml", "smoke.yaml"):
        assert (tmp_path / name).read_text() == (WORLDS_DIR / name).read_text(), name


def test_piecewise_top_hand_values_ends_and_breakpoints():
    from sim_bridge.worlds.geometry import piecewise_top

    px, pz = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.1, 0.4, 0.2])
    x = np.array([-5.0, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 9.0])
    # the end intervals continue beyond the ends; at a breakpoint the higher neighbour
    np.testing.assert_array_equal(piecewise_top(px, pz, x), [0.1, 0.1, 0.1, 0.4, 0.4, 0.4, 0.2, 0.2, 0.2])
    assert float(piecewise_top(px, pz, 2.0)) == 0.4 and np.ndim(piecewise_top(px, pz, 2.0)) == 0
    assert float(piecewise_top(np.array([0.0, 1.0]), np.array([0.7]), -3.0)) == 0.7  # one level
