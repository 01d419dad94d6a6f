"""World suites: the YAML schema of shared/DESIGN.md ("Worlds") as frozen dataclasses, and its loader.

A suite file::

    suite: example                      # required, the suite's name
    description: free text              # optional
    worlds:                             # required, non-empty list
      - name: up_down_a                 # required, [A-Za-z0-9_.-]+, unique in the suite
        width: 1.6                      # required, m across the stairs, centred on y = 0
        seed: 3                         # optional (0), int >= 0: draws the per-step jitter
        segments:                       # required; first and last must be flat
          - flat: 1.5                   # m of level floor
          - stairs: {steps: 5, rise: 0.16, tread: 0.29}    # rise > 0 climbs, < 0 descends
          - flat: 1.2
          - stairs: {steps: 5, rise: -0.16, tread: 0.29, nosing: 0.02,
                     rise_jitter: 0.005, tread_jitter: 0.005}
          - flat: 1.5
        start: {x: 0.6, y: 0.0, yaw: 0.0}   # on the first flat; y and yaw default to 0

Every problem (YAML syntax, unknown or missing key, wrong type, impossible value, duplicate world)
is a WorldSpecError whose message names the file, the world and the key, e.g.
``worlds/x.yaml: world 'up_a': segments[1] (stairs): key 'tread': must be > 0, got -0.2``
(segment indices count from 0, like ``Tread.segment_index`` in geometry.py).

Step convention: a stairs segment of ``steps`` = N is N risers, each followed by its tread, so the
segment is sum(treads) long and climbs N * rise; its last tread is flush with the next segment.

The module is over 400 lines because the specs, their YAML loader with line-numbered errors and
the suite lookup are one schema: splitting them would put a field's rule and its error apart.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np
import yaml

# Sane limits (m). The suites use |rise| 0.10-0.20 and tread 0.25-0.35; these only reject nonsense.
RISE_ABS_MIN_M = 0.01
RISE_ABS_MAX_M = 0.40
TREAD_MAX_M = 2.0
NOSING_MAX_M = 0.10
STEPS_MAX = 100
WIDTH_MAX_M = 20.0
FLAT_MAX_M = 100.0

_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


class WorldSpecError(ValueError):
    """A suite file or world spec is invalid; the message names the file, the world and the key."""


class _FieldError(ValueError):
    """Raised by the dataclasses' __post_init__: one field (``key``) has a bad value."""

    def __init__(self, key: str, problem: str):
        super().__init__(f"key '{key}': {problem}")
        self.key = key
        self.problem = problem


def _real(obj: Any, key: str) -> float:
    """The field ``key`` of ``obj`` as a finite float (ints accepted, bools and strings not)."""
    v = getattr(obj, key)
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise _FieldError(key, f"must be a number, got {type(v).__name__} {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise _FieldError(key, f"must be finite, got {v}")
    object.__setattr__(obj, key, v)
    return v


def _int(obj: Any, key: str) -> int:
    v = getattr(obj, key)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise _FieldError(key, f"must be an integer, got {type(v).__name__} {v!r}")
    object.__setattr__(obj, key, int(v))
    return int(v)


def _check(cond: bool, key: str, problem: str) -> None:
    if not cond:
        raise _FieldError(key, problem)


@dataclass(frozen=True)
class FlatSpec:
    """A level floor segment."""

    length: float
    """m along x, > 0."""

    def __post_init__(self):
        v = _real(self, "length")
        _check(0.0 < v <= FLAT_MAX_M, "length", f"must be in (0, {FLAT_MAX_M}] m, got {v}")


@dataclass(frozen=True)
class StairsSpec:
    """A flight of ``steps`` identical steps (before jitter): riser then tread, repeated."""

    steps: int
    """Number of risers (>= 1); each is followed by its tread."""
    rise: float
    """m per step, signed: > 0 climbs (+z along +x), < 0 descends. |rise| in [0.01, 0.40]."""
    tread: float
    """m along x per step (riser to riser), > 0."""
    nosing: float = 0.0
    """m that each tread slab overhangs its riser toward the lower side (-x climbing, +x
    descending), 0 <= nosing <= min(0.10, (tread - tread_jitter) / 2)."""
    rise_jitter: float = 0.0
    """m, half-width of the uniform per-step perturbation of |rise|, 0 <= rise_jitter < |rise| / 2."""
    tread_jitter: float = 0.0
    """m, half-width of the uniform per-step perturbation of tread, 0 <= tread_jitter < tread / 2."""

    def __post_init__(self):
        n = _int(self, "steps")
        _check(1 <= n <= STEPS_MAX, "steps", f"must be in [1, {STEPS_MAX}], got {n}")
        r = _real(self, "rise")
        _check(
            RISE_ABS_MIN_M <= abs(r) <= RISE_ABS_MAX_M,
            "rise",
            f"|rise| must be in [{RISE_ABS_MIN_M}, {RISE_ABS_MAX_M}] m (sign = direction), got {r}",
        )
        t = _real(self, "tread")
        _check(0.0 < t, "tread", f"must be > 0, got {t}")
        _check(t <= TREAD_MAX_M, "tread", f"must be <= {TREAD_MAX_M} m, got {t}")
        rj = _real(self, "rise_jitter")
        _check(0.0 <= rj < abs(r) / 2, "rise_jitter", f"must be in [0, |rise|/2 = {abs(r) / 2}), got {rj}")
        tj = _real(self, "tread_jitter")
        _check(0.0 <= tj < t / 2, "tread_jitter", f"must be in [0, tread/2 = {t / 2}), got {tj}")
        nz = _real(self, "nosing")
        nmax = min(NOSING_MAX_M, (t - tj) / 2)
        _check(0.0 <= nz <= nmax, "nosing", f"must be in [0, {nmax:g}] m, got {nz}")

    @property
    def direction(self) -> int:
        """+1 climbing, -1 descending."""
        return 1 if self.rise > 0 else -1


SegmentSpec = Union[FlatSpec, StairsSpec]


@dataclass(frozen=True)
class StartPose:
    """Where the robot's base starts: on the first flat segment (z follows from the terrain)."""

    x: float
    """m, world x of the base origin."""
    y: float = 0.0
    """m, world y of the base origin."""
    yaw: float = 0.0
    """rad about +z (0 = facing +x, up the course), |yaw| <= pi."""

    def __post_init__(self):
        _real(self, "x")
        _real(self, "y")
        yaw = _real(self, "yaw")
        _check(abs(yaw) <= math.pi, "yaw", f"must be in [-pi, pi] rad, got {yaw}")


@dataclass(frozen=True)
class WorldSpec:
    """One course: segments laid along +x from x = 0, ``width`` wide, centred on y = 0."""

    name: str
    width: float
    """m across the course (y), 0 < width <= 20."""
    segments: tuple[SegmentSpec, ...]
    """First and last are FlatSpec (start area, final flat)."""
    start: StartPose
    seed: int = 0
    """Seeds the per-step jitter (numpy default_rng([seed, segment_index]))."""

    def __post_init__(self):
        _check(
            isinstance(self.name, str) and bool(_NAME_RE.match(self.name)),
            "name",
            f"must be a non-empty string of [A-Za-z0-9_.-], got {self.name!r}",
        )
        w = _real(self, "width")
        _check(0.0 < w <= WIDTH_MAX_M, "width", f"must be in (0, {WIDTH_MAX_M}] m, got {w}")
        s = _int(self, "seed")
        _check(s >= 0, "seed", f"must be >= 0, got {s}")
        object.__setattr__(self, "segments", tuple(self.segments))
        segs = self.segments
        _check(len(segs) >= 1, "segments", "must not be empty")
        for i, seg in enumerate(segs):
            _check(isinstance(seg, (FlatSpec, StairsSpec)), "segments", f"segments[{i}] is {seg!r}")
        _check(isinstance(segs[0], FlatSpec), "segments", "the first segment must be flat (the start area)")
        _check(isinstance(segs[-1], FlatSpec), "segments", "the last segment must be flat (the final flat)")
        # A flat between two nosed flights loses its ends to their overhangs; keep some of it.
        for i, seg in enumerate(segs):
            if isinstance(seg, FlatSpec):
                eaten = sum(
                    segs[j].nosing for j in (i - 1, i + 1) if 0 <= j < len(segs) and isinstance(segs[j], StairsSpec)
                )
                _check(
                    seg.length > eaten,
                    "segments",
                    f"segments[{i}] flat of {seg.length} m is covered by {eaten} m of nosing",
                )
        if not isinstance(self.start, StartPose):
            raise _FieldError("start", f"must be a StartPose, got {self.start!r}")
        # The first flat's exposed end: a climbing first flight's nosing overhangs it.
        nxt = segs[1] if len(segs) > 1 else None
        first = segs[0].length - (nxt.nosing if isinstance(nxt, StairsSpec) and nxt.rise > 0 else 0.0)
        _check(
            0.0 < self.start.x < first and abs(self.start.y) < w / 2,
            "start",
            f"({self.start.x}, {self.start.y}) is not on the first flat (0 < x < {first:g}, |y| < {w / 2:g})",
        )

    def step_dimensions(self, segment_index: int) -> tuple[np.ndarray, np.ndarray]:
        """(rises (N,), treads (N,)) in m of a stairs segment after jitter (signed rises).

        rise_k = rise + sign(rise) * U(-rise_jitter, rise_jitter), tread_k = tread + U(-tj, tj),
        drawn from numpy default_rng([seed, segment_index]): deterministic, and independent of the
        other segments.
        """
        seg = self.segments[segment_index]
        if not isinstance(seg, StairsSpec):
            raise TypeError(f"segments[{segment_index}] of world '{self.name}' is not stairs")
        rng = np.random.default_rng([self.seed, segment_index])
        u_rise = rng.uniform(-1.0, 1.0, seg.steps)
        u_tread = rng.uniform(-1.0, 1.0, seg.steps)
        rises = seg.rise + seg.direction * seg.rise_jitter * u_rise
        treads = seg.tread + seg.tread_jitter * u_tread
        return rises, treads


@dataclass(frozen=True)
class SuiteSpec:
    """A suite file: a named, ordered set of worlds with unique names."""

    name: str
    worlds: tuple[WorldSpec, ...]
    path: str
    """The file it was loaded from ('' if built in code)."""
    description: str = ""
    _by_name: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "worlds", tuple(self.worlds))
        by_name = {}
        for w in self.worlds:
            if w.name in by_name:
                raise _FieldError("name", f"duplicate world name '{w.name}'")
            by_name[w.name] = w
        object.__setattr__(self, "_by_name", by_name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(w.name for w in self.worlds)

    def world(self, name: str) -> WorldSpec:
        """The world called ``name``; KeyError listing the suite's names otherwise."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(
                f"suite '{self.name}' ({self.path}) has no world '{name}'; worlds: {list(self.names)}"
            ) from None

    def __len__(self) -> int:
        return len(self.worlds)

    def __iter__(self):
        return iter(self.worlds)


# ---------------------------------------------------------------------------------------- loader
class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    out = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in out:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)

_SUITE_KEYS = {"suite": True, "worlds": True, "description": False}  # key -> required
_WORLD_KEYS = {"name": True, "width": True, "segments": True, "start": True, "seed": False}
_STAIRS_KEYS = {
    "steps": True,
    "rise": True,
    "tread": True,
    "nosing": False,
    "rise_jitter": False,
    "tread_jitter": False,
}
_START_KEYS = {"x": True, "y": False, "yaw": False}


def _keys(d: Any, allowed: dict[str, bool], where: str, fail) -> dict:
    """Check that ``d`` is a mapping with only ``allowed`` keys and all the required ones."""
    if not isinstance(d, Mapping):
        fail(f"{where}must be a mapping, got {type(d).__name__} {d!r}")
    for k in d:
        if k not in allowed:
            fail(f"{where}key '{k}': unknown key (allowed: {', '.join(allowed)})")
    for k, req in allowed.items():
        if req and k not in d:
            fail(f"{where}key '{k}': missing required key")
    return dict(d)


def _parse_world(raw: Any, index: int, fail) -> WorldSpec:
    label = raw.get("name") if isinstance(raw, Mapping) and isinstance(raw.get("name"), str) else f"#{index}"
    ctx = f"world '{label}': "

    def wfail(msg: str):
        fail(ctx + msg)

    d = _keys(raw, _WORLD_KEYS, "", wfail)
    raw_segs = d["segments"]
    if not isinstance(raw_segs, list) or not raw_segs:
        wfail(f"key 'segments': must be a non-empty list, got {raw_segs!r}")
    segments = []
    for i, s in enumerate(raw_segs):
        if not isinstance(s, Mapping) or len(s) != 1 or next(iter(s)) not in ("flat", "stairs"):
            wfail(f"segments[{i}]: must be a one-key mapping 'flat: <m>' or 'stairs: {{...}}', got {s!r}")
        kind, value = next(iter(s.items()))
        sctx = f"segments[{i}] ({kind}): "
        try:
            if kind == "flat":
                if isinstance(value, Mapping):
                    wfail(f"{sctx}key 'length': flat takes a number (m), got {value!r}")
                segments.append(FlatSpec(length=value))
            else:
                segments.append(StairsSpec(**_keys(value, _STAIRS_KEYS, sctx, wfail)))
        except _FieldError as e:
            wfail(sctx + str(e))
    start = d["start"]
    try:
        start = StartPose(**_keys(start, _START_KEYS, "start: ", wfail))
    except _FieldError as e:
        wfail(f"start: {e}")
    try:
        return WorldSpec(
            name=d["name"], width=d["width"], segments=tuple(segments), start=start, seed=d.get("seed", 0)
        )
    except _FieldError as e:
        wfail(str(e))
    raise AssertionError("unreachable")


def load_suite(path: Union[str, os.PathLike]) -> SuiteSpec:
    """Load and validate a suite file; WorldSpecError naming the file, world and key on any problem."""
    path_s = str(path)

    def fail(msg: str):
        raise WorldSpecError(f"{path_s}: {msg}")

    try:
        text = Path(path).read_text()
    except OSError as e:
        fail(f"cannot read: {e.strerror or e}")
    try:
        raw = yaml.load(text, Loader=_StrictLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e)
        what = "YAML error" if isinstance(e, yaml.constructor.ConstructorError) else "YAML syntax error"
        fail(f"{what}{where}: {problem}")
    d = _keys(raw, _SUITE_KEYS, "", fail)
    if not isinstance(d["suite"], str) or not d["suite"]:
        fail(f"key 'suite': must be a non-empty string, got {d['suite']!r}")
    description = d.get("description", "")
    if not isinstance(description, str):
        fail(f"key 'description': must be a string, got {description!r}")
    raw_worlds = d["worlds"]
    if not isinstance(raw_worlds, list) or not raw_worlds:
        fail(f"key 'worlds': must be a non-empty list, got {raw_worlds!r}")
    worlds: list[WorldSpec] = []
    seen: set[str] = set()
    for i, rw in enumerate(raw_worlds):
        w = _parse_world(rw, i, fail)
        if w.name in seen:
            fail(f"world '{w.name}': key 'name': duplicate world name (worlds[{i}])")
        seen.add(w.name)
        worlds.append(w)
    return SuiteSpec(name=d["suite"], worlds=tuple(worlds), path=path_s, description=description)


def resolve_suite_path(name_or_path: Union[str, os.PathLike]) -> Path:
    """A suite file from a path, or from a bare name ('train', 'smoke.yaml') looked up in the
    installed share/sim_bridge/worlds of every prefix on AMENT_PREFIX_PATH, then in the source
    tree's worlds/ next to this package. FileNotFoundError listing where it looked."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    fname = p.name if p.suffix in (".yaml", ".yml") else p.name + ".yaml"
    candidates = [
        Path(prefix) / "share" / "sim_bridge" / "worlds" / fname
        for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
        if prefix
    ]
    candidates.append(Path(__file__).resolve().parents[2] / "worlds" / fname)
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError(f"suite '{name_or_path}' not found; looked in: {[str(c) for c in candidates]}")
