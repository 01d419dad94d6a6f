"""A staircase fitted to the robot's own elevation map: the terrain the safety verifier replays
the crawl on (nothing privileged: the map, the feet and the robot model).

    profile:  h(x), the median of the known cells within half_band_m of the feet's mean y
              (map_profile.band_profile; rows under a stance foot that the map lacks take its
              contact height);
    treads:   the known rows cut into level intervals, a row joining the current one while its
              height is within step_threshold_m of the interval's median
              (map_profile.profile_levels: a riser smeared into a ramp is still cut), each at the
              median of its heights; a level of <= max_dip_rows rows lower than both of its
              (equal) neighbours is noise inside one tread and merged into it
              (map_profile.merge_dips); the cuts are the edges, an up-edge rise_offset_cells into
              the first higher row; a level is a tread (footholds allowed) with at least
              min_tread_rows known rows or a stance foot on it;
    z(x, y):  piecewise constant in x (the higher side at an edge), independent of y.

It offers the terrain interface the feasibility rules read (height_at, profile, step_edges_x,
treads, final_flat, x_end). Units: metres; frame `odom`; feet are foot-sphere centres (4, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gail_footstep.feasibility.map_profile import band_profile, merge_dips, profile_levels
from sim_bridge.robot.model import ANYMAL_B, RobotModel
from sim_bridge.worlds.geometry import piecewise_top


@dataclass(frozen=True)
class MapTerrainConfig:
    """How the staircase is fitted to the map (module doc)."""

    step_threshold_m: float = 0.04
    """Height jump between known map rows that starts a new level [m]."""
    half_band_m: float = 0.3
    """The profile is the median of the known cells within this of the feet's mean y: the
    staircase spans the course, and a single column holds too few known cells at the start [m]."""
    min_tread_rows: int = 3
    """A level with fewer known rows is not a tread (no foothold on it), unless a stance foot
    stands on it: a riser face seen from below fills one or two rows at heights between the two
    treads [rows]."""
    smear_high: bool = True
    """A non-tread level between two others (a riser face smeared over a cell or two) takes the
    higher neighbour's height, so that the shank clearance errs safe [-]."""
    max_dip_rows: int = 2
    """A level of at most this many known rows lower than both its neighbours, while they are
    within step_threshold_m of each other, is a noisy row inside one tread (the riser face under a
    nosing) and is merged into them (0: no merging) [rows]."""
    rise_offset_cells: float = 1.0
    """An up-edge is put this many cells past the lower boundary of the first map row of the
    higher level (1: at that row's far boundary). The map keeps the highest return of a cell, and
    the nosing lends the upper height to the rows before the riser, so a cut at the row's lower
    boundary lies early; on a map that samples the surface at the cell centres 1.0 lies 1-3 cm
    late [cells]."""
    behind_m: float = 0.8
    """The fitted profile starts this far behind the hindmost foot [m]."""
    ahead_m: float = 1.2
    """... and ends this far ahead of the foremost foot [m]."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rise_offset_cells) and 0.0 <= self.rise_offset_cells <= 1.0):
            raise ValueError(f"rise_offset_cells: must be in [0, 1] cells, got {self.rise_offset_cells}")
        if not self.max_dip_rows >= 0:
            raise ValueError(f"max_dip_rows: must be >= 0, got {self.max_dip_rows}")
        if not self.min_tread_rows >= 1:
            raise ValueError(f"min_tread_rows: must be >= 1, got {self.min_tread_rows}")
        for name in ("step_threshold_m", "half_band_m", "behind_m", "ahead_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {v}")


@dataclass(frozen=True)
class MapTread:
    """A level interval of the fitted staircase (the fields of sim_bridge's Tread that the rules
    read)."""

    x_start: float
    x_end: float
    z: float


class MapTerrain:
    """A piecewise-constant staircase along x fitted to the robot's map (module doc). No side
    limit: width is 1 km (the map does not bound the course)."""

    width = 1000.0

    def __init__(self, breaks_x: np.ndarray, levels_z: np.ndarray, footable: np.ndarray | None = None):
        """breaks_x (K + 1,) increasing [m], levels_z (K,) [m]: z = levels_z[k] on
        breaks_x[k] <= x <= breaks_x[k + 1]; footable (K,) which levels are treads a foot may use
        (default all; the others, a riser face's smear, still shape the terrain)."""
        self._px = np.asarray(breaks_x, dtype=float)
        self._pz = np.asarray(levels_z, dtype=float)
        if self._px.ndim != 1 or self._px.size != self._pz.size + 1 or self._pz.size < 1:
            raise ValueError(
                f"MapTerrain: need K + 1 breakpoints for K >= 1 levels, got {self._px.size} and {self._pz.size}"
            )
        if np.any(np.diff(self._px) <= 0.0) or not np.isfinite(self._pz).all():
            raise ValueError("MapTerrain: breakpoints must increase and every level be finite")
        use = np.ones(self._pz.size, dtype=bool) if footable is None else np.asarray(footable, dtype=bool)
        self._footable = use.copy()
        self.step_edges_x = self._px[1:-1].copy()
        self.treads = tuple(MapTread(float(a), float(b), float(z))
                            for a, b, z, ok in zip(self._px[:-1], self._px[1:], self._pz, use) if ok)
        if not self.treads:
            raise ValueError("MapTerrain: no level is a tread")
        self.x_end = float(self._px[-1])

    @classmethod
    def from_map(cls, map_elevation: np.ndarray, map_centre_xy, p_odom_feet: np.ndarray, resolution_m: float = 0.02,
                 config: MapTerrainConfig = MapTerrainConfig(), model: RobotModel = ANYMAL_B) -> "MapTerrain | None":
        """The staircase under and ahead of the feet (4, 3); None when the profile has fewer than
        two known rows or no tread."""
        feet = np.asarray(p_odom_feet, dtype=float)
        x0 = float(np.min(feet[:, 0])) - config.behind_m
        x1 = float(np.max(feet[:, 0])) + config.ahead_m
        x_rows, h = band_profile(map_elevation, map_centre_xy, x0, x1, float(np.mean(feet[:, 1])), config.half_band_m,
                                 feet, resolution_m, model.foot_radius_m)
        if int(np.isfinite(h).sum()) < 2:
            return None
        breaks, z, known = profile_levels(x_rows, h, config.step_threshold_m)
        breaks, z, known = merge_dips(breaks, z, known, config.max_dip_rows, config.step_threshold_m)
        if config.rise_offset_cells > 0.0 and z.size > 1:
            rise = np.concatenate([[False], z[1:] > z[:-1], [False]])
            # ... but a level of one row keeps its up-edge at the row's centre (the cut must stay
            # before the next one: a one-row level at 1 cell would have no width)
            nxt = np.concatenate([breaks[1:], [np.inf]])
            moved = np.minimum(breaks + config.rise_offset_cells * resolution_m, nxt - 0.5 * resolution_m)
            breaks = np.where(rise, moved, breaks)  # >= the break: every level is >= a row wide
        footable = known >= config.min_tread_rows
        # A level a stance foot stands on is a tread, however few of its rows the map knows: at the
        # start the map has not scanned the floor between the hind and front feet, so the floor's
        # only known rows are the ones under the feet.
        contact = feet[:, 2] - model.foot_radius_m
        for k in range(z.size):
            on = (
                (feet[:, 0] >= breaks[k])
                & (feet[:, 0] < breaks[k + 1])
                & (np.abs(contact - z[k]) <= config.step_threshold_m)
            )
            footable[k] |= bool(on.any())
        if config.smear_high:
            # A short level between two others is a riser face's smear: the terrain there is one of
            # its neighbours, so the higher one is taken (the shank clearance errs safe).
            for k in np.nonzero(~footable)[0]:
                nb = [z[j] for j in (k - 1, k + 1) if 0 <= j < z.size]
                if len(nb) == 2:
                    z[k] = max(z[k], max(nb))
        if breaks[0] > x_rows[0] + 1e-9:
            # Before the first known row nothing is known (the floor the hind feet have left is
            # behind the scan line): the first level's height, no foothold.
            breaks, z, footable = (
                np.concatenate([[x_rows[0]], breaks]),
                np.concatenate([[z[0]], z]),
                np.concatenate([[False], footable]),
            )
        return cls(breaks, z, footable) if footable.any() else None

    @property
    def final_flat(self) -> MapTread:
        return self.treads[-1]

    def height_at(self, x, y):
        """z [m] at (x, y), vectorised; y is ignored; beyond the ends the end treads continue."""
        out = piecewise_top(self._px, self._pz, np.asarray(x, dtype=float) + 0.0 * np.asarray(y, dtype=float))
        return float(out) if np.ndim(out) == 0 else out

    def profile(self, xs):
        return self.height_at(xs, 0.0)
