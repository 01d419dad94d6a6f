"""The exact geometry of a world: the ONE builder used by the physics, the laser, the expert, the
fast training environment and the metrics.

Layout (world frame = odom, z up): segments are laid along +x from x = 0; the first flat's top is at
z = 0; each stairs step k is a riser at x_k followed by its tread [x_k, x_k + tread_k] at
z_k = z_{k-1} + rise_k. Everything is an axis-aligned box spanning y in [-width/2, +width/2]:

- one *level box* per flat segment and per step, from the common floor ``floor_z`` up to its top;
- with nosing n > 0, one *nosing slab* per riser: the upper tread's top continued n past the riser
  toward the lower side (-x when climbing, +x when descending), NOSING_THICKNESS_M thick (at most
  half the rise), with free space under it.

Beyond the width (|y| > width/2) and outside 0 <= x <= x_end there is a pit: an infinite ground
plane at ``floor_z`` = (lowest level) - PIT_DEPTH_M. A robot that walks off falls into it (and the
fall detector sees it); height_at returns floor_z there, and the laser sees the plane.

Step edges: the x of each riser's *edge*, i.e. where the top surface jumps: the nosing tip
(riser x - n climbing, riser x + n descending), equal to the riser when there is no nosing.
Surfaces are closed sets: exactly on an edge, height_at gives the higher of the two sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import FlatSpec, StairsSpec, StartPose, WorldSpec

PIT_DEPTH_M = 1.0
"""m, floor plane below the lowest level: deep enough that walking off the course is a fall."""
NOSING_THICKNESS_M = 0.03
"""m, thickness of a nosing slab (a tread plank); capped at half the step's rise."""


def piecewise_top(px: np.ndarray, pz: np.ndarray, x) -> np.ndarray:
    """Heights of the piecewise-constant profile z = pz[k] on px[k] <= x <= px[k+1] (px (n+1,)
    sorted breakpoints, pz (n,)) at x (vectorised); at a breakpoint the higher side wins; beyond
    the ends the end intervals continue."""
    # interval k holds px[k] <= x <= px[k+1]; at a breakpoint both neighbours touch it. With the
    # end levels repeated, pz_pad[r] = pz[clip(r - 1, 0, n - 1)] for r = searchsorted(px, x) in
    # 0..n+1: the end intervals continue without a clip (the hot path of the expert's replay).
    pz_pad = np.concatenate((pz[:1], pz, pz[-1:]))
    return np.maximum(pz_pad[np.searchsorted(px, x, side="right")], pz_pad[np.searchsorted(px, x, side="left")])


@dataclass(frozen=True)
class Tread:
    """A level, exposed top surface (what a foot can stand on), spanning the whole width."""

    x_start: float
    """m, lower x end (a nosing tip or riser, or 0 for the first flat)."""
    x_end: float
    """m, upper x end."""
    z: float
    """m, height of the top surface."""
    segment_index: int
    """Index into WorldSpec.segments (from 0)."""
    kind: str
    """'flat' (a flat segment) or 'tread' (a step of a stairs segment)."""
    step_index: int = -1
    """Step within its stairs segment (0 = first riser), -1 for flats."""

    @property
    def length(self) -> float:
        return self.x_end - self.x_start

    def contains(self, x: float) -> bool:
        return self.x_start <= x <= self.x_end


@dataclass(frozen=True)
class Riser:
    """One step's vertical face and the edge a foot must keep away from."""

    x: float
    """m, x of the vertical face."""
    edge_x: float
    """m, x of the upper tread's edge (nosing tip; == x without nosing)."""
    z_low: float
    z_high: float
    segment_index: int
    step_index: int
    nosing: float
    """m of overhang (0 = none)."""
    direction: int
    """+1 if the course climbs here (along +x), -1 if it descends."""


@dataclass(frozen=True, eq=False)
class TerrainGeometry:
    """Exact geometry of one world. Arrays are read-only; build it with ``from_spec``."""

    world: WorldSpec
    width: float
    """m, course width (y in [-width/2, width/2])."""
    boxes_min: np.ndarray
    """(N, 3) m, lower corners of the terrain boxes (level boxes then nosing slabs)."""
    boxes_max: np.ndarray
    """(N, 3) m, upper corners."""
    box_kind: tuple[str, ...]
    """(N,) 'level' or 'nosing' for each box."""
    floor_z: float
    """m, the infinite ground plane of the pit (below every level)."""
    treads: tuple[Tread, ...]
    """Exposed level surfaces in +x order (adjacent ones may share z: a flight's last tread and the
    next flat)."""
    risers: tuple[Riser, ...]
    """Every step, in +x order."""
    step_edges_x: np.ndarray
    """(M,) m, sorted x of every step edge (Riser.edge_x)."""
    x_end: float
    """m, end of the final flat (the course is 0 <= x <= x_end)."""
    # piecewise-constant top profile on the course: z = _prof_z[k] for _prof_x[k] < x < _prof_x[k+1]
    _prof_x: np.ndarray
    _prof_z: np.ndarray

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_spec(cls, world: WorldSpec) -> "TerrainGeometry":
        half_w = world.width / 2
        # 1) levels: (x_a, x_b, z, segment_index, kind, step_index) = extent of each level box.
        levels: list[tuple[float, float, float, int, str, int]] = []
        risers_raw: list[tuple[float, float, float, int, int, float]] = []  # x, z_lo, z_hi, seg, k, n
        x, z = 0.0, 0.0
        for si, seg in enumerate(world.segments):
            if isinstance(seg, FlatSpec):
                levels.append((x, x + seg.length, z, si, "flat", -1))
                x += seg.length
            elif isinstance(seg, StairsSpec):
                rises, treads = world.step_dimensions(si)
                for k, (r, t) in enumerate(zip(rises, treads)):
                    z_new = z + float(r)
                    risers_raw.append((x, min(z, z_new), max(z, z_new), si, k, seg.nosing))
                    levels.append((x, x + float(t), z_new, si, "tread", k))
                    x += float(t)
                    z = z_new
            else:  # pragma: no cover - WorldSpec validates this
                raise TypeError(seg)
        x_end = x
        z_levels = [lv[2] for lv in levels]
        floor_z = min(z_levels) - PIT_DEPTH_M

        # 2) exposed treads: each level's top, shortened where a neighbour's nosing covers it.
        t_start = [lv[0] for lv in levels]
        t_end = [lv[1] for lv in levels]
        risers: list[Riser] = []
        nosing_boxes: list[tuple[list[float], list[float]]] = []
        # Riser j sits between levels[i-1] and levels[i], where levels[i] is its step's tread.
        level_of_riser = [i for i, lv in enumerate(levels) if lv[4] == "tread"]
        for (rx, z_lo, z_hi, si, k, n), i in zip(risers_raw, level_of_riser):
            climbing = levels[i][2] > levels[i - 1][2]
            edge = rx - n if climbing else rx + n
            risers.append(Riser(rx, edge, z_lo, z_hi, si, k, n, 1 if climbing else -1))
            # The top surface jumps at the edge: the previous tread ends and this one starts there.
            t_end[i - 1] = edge
            t_start[i] = edge
            if n > 0.0:
                thick = min(NOSING_THICKNESS_M, 0.5 * (z_hi - z_lo))
                xa, xb = (edge, rx) if climbing else (rx, edge)
                nosing_boxes.append(([xa, -half_w, z_hi - thick], [xb, half_w, z_hi]))
        treads = tuple(
            Tread(t_start[i], t_end[i], lv[2], lv[3], lv[4], lv[5]) for i, lv in enumerate(levels)
        )

        # 3) boxes: level boxes down to the floor, then nosing slabs.
        bmin = [[lv[0], -half_w, floor_z] for lv in levels] + [b[0] for b in nosing_boxes]
        bmax = [[lv[1], half_w, lv[2]] for lv in levels] + [b[1] for b in nosing_boxes]
        kinds = ("level",) * len(levels) + ("nosing",) * len(nosing_boxes)

        # 4) the top profile at |y| <= width/2: breakpoints at every tread end.
        prof_x = np.array([treads[0].x_start] + [t.x_end for t in treads])
        prof_z = np.array([t.z for t in treads])

        def ro(a):
            a = np.asarray(a, dtype=float)
            a.setflags(write=False)
            return a

        return cls(
            world=world,
            width=world.width,
            boxes_min=ro(bmin),
            boxes_max=ro(bmax),
            box_kind=kinds,
            floor_z=float(floor_z),
            treads=treads,
            risers=tuple(risers),
            step_edges_x=ro(sorted(r.edge_x for r in risers)),
            x_end=float(x_end),
            _prof_x=ro(prof_x),
            _prof_z=ro(prof_z),
        )

    # ------------------------------------------------------------------ queries
    @property
    def name(self) -> str:
        return self.world.name

    @property
    def start_pose(self) -> StartPose:
        return self.world.start

    @property
    def start_z(self) -> float:
        """m, terrain height under the start pose (the first flat: 0)."""
        return float(self.height_at(self.world.start.x, self.world.start.y))

    @property
    def first_flat(self) -> Tread:
        return self.treads[0]

    @property
    def final_flat(self) -> Tread:
        return self.treads[-1]

    @property
    def highest_level_z(self) -> float:
        return float(max(t.z for t in self.treads))

    @property
    def lowest_level_z(self) -> float:
        return float(min(t.z for t in self.treads))

    @property
    def num_boxes(self) -> int:
        return int(self.boxes_min.shape[0])

    def height_at(self, x, y):
        """Top surface z (m) at world (x, y), vectorised (broadcasts x and y); floor_z in the pit.

        On the course the surface is piecewise constant in x; at a breakpoint the higher side wins.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        px = self._prof_x
        z = piecewise_top(px, self._prof_z, x)
        on = (np.abs(y) <= self.width / 2) & (x >= px[0]) & (x <= px[-1])
        out = np.where(on, z, self.floor_z)
        return float(out) if out.ndim == 0 else out

    def profile(self, xs):
        """Heights (m) along the centre line y = 0 at ``xs`` (vectorised)."""
        return self.height_at(xs, 0.0)

    def edge_distance(self, x):
        """|x - nearest step edge| in m, vectorised; +inf for a world without steps."""
        x = np.asarray(x, dtype=float)
        e = self.step_edges_x
        if e.size == 0:
            out = np.full(x.shape, np.inf)
        else:
            j = np.searchsorted(e, x)
            lo = e[np.clip(j - 1, 0, e.size - 1)]
            hi = e[np.clip(j, 0, e.size - 1)]
            out = np.minimum(np.abs(x - lo), np.abs(x - hi))
        return float(out) if out.ndim == 0 else out

    def tread_index(self, x, y=None):
        """Index into ``treads`` of the surface under x (and y, if given), vectorised; -1 off the
        course (x outside [0, x_end] or |y| > width/2). On an edge: the higher tread."""
        x = np.asarray(x, dtype=float)
        px, pz = self._prof_x, self._prof_z
        n = pz.shape[0]
        k_right = np.clip(np.searchsorted(px, x, side="right") - 1, 0, n - 1)
        k_left = np.clip(np.searchsorted(px, x, side="left") - 1, 0, n - 1)
        k = np.where(pz[k_left] > pz[k_right], k_left, k_right)
        on = (x >= px[0]) & (x <= px[-1])
        if y is not None:
            on = on & (np.abs(np.asarray(y, dtype=float)) <= self.width / 2)
        out = np.where(on, k, -1)
        return int(out) if out.ndim == 0 else out

    def tread_at(self, x, y=None):
        """The Tread under (x, y), or None off the course (scalar version of tread_index)."""
        i = self.tread_index(float(x), None if y is None else float(y))
        return None if i < 0 else self.treads[i]
