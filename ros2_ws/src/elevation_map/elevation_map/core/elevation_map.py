"""Robot-centric elevation map with per-cell height variance (Fankhauser et al. 2014).

Grid (the team contract): cell (r, c) has its centre at
    x = x_min + (r + 0.5) * res,   y = y_min + (c + 0.5) * res,
r along map x, c along map y, both ascending. The grid is aligned with the world: a cell's global
index is (floor(x / res), floor(y / res)) and x_min = origin_r * res. The map follows the robot by
whole cells (move_to) and is never rotated.

Storage is a circular buffer (grid_map's "start index"): the cell of global index (gi, gj) lives at
storage (gi mod N, gj mod N), so a move rewrites only the rows / columns that enter the map (they
are cleared) and never copies the map. The public arrays (elevation, variance, last_update_s) are
returned in contract order, which costs one copy per call (for publishing, not per scan).

Layers: elevation h [m], variance of h [m^2], last update time [s]; NaN everywhere means unknown.

Per-cell update with one measurement (z, sigma_p^2) (reference ElevationMap::add), with
m = |z - h| / sqrt(var + sigma_p^2) (the innovation's Mahalanobis distance; the reference uses
sqrt(var) alone, which, once var sits at min_variance, gates out a good share of good points):
  - unknown cell:                              h = z, var = sigma_p^2
  - m <= threshold (1-D Kalman):               h = (var z + sigma_p^2 h) / (var + sigma_p^2),
                                               var = var sigma_p^2 / (var + sigma_p^2)
  - m > threshold, cell updated within scanning_duration:
        z > h: overwrite (h = z, var = sigma_p^2): the scanner sees the top of a step;
        z < h: ignore the point;
  - m > threshold, older cell:                 var += multi_height_noise per point (h kept), so a
                                               persistent new height passes the gate or the cell
                                               is invalidated;
  - then var = max(var, min_variance); var > max_variance makes the cell unknown.

Several points in one cell in one batch (fuse_points / fuse_scan), the documented rule: the batch's
points of a cell are first reduced to one measurement, then that goes through the update above.
  1. Top surface: z_top = the highest of the cell's points; a point takes part if
     z_top - z_i <= threshold * sigma_i (points far below the top, e.g. on a riser, are dropped,
     consistent with the "keep the higher" rule of the scanning window).
  2. The kept points are combined by inverse-variance weighting,
     z = (sum z_i / sigma_i^2) / (sum 1 / sigma_i^2), sigma^2 = 1 / (sum 1 / sigma_i^2),
     which is exactly what fusing them one after another into an empty cell gives (1-D Kalman
     updates are associative); the only difference from sequential fusion is that the gate
     against the prior and the clamps act once per cell per batch.
  3. The multi-height noise, when it applies, is added once per cell per batch (the reference adds
     it per point; with a scan's one to three points per cell the two are close).
The batch reduction uses np.maximum.at / np.add.at into scratch buffers: O(points), no Python loop.

Visibility cleanup (fuse_scan, before the scan's points are fused): every ray of the scan, hits and
no-returns, is sampled every visibility_cleanup_step_m from the sensor to its end (a hit ray stops
visibility_cleanup_end_margin_m, horizontally, short of its hit point; a no-return ray at the map's
edge). A known cell with a sample below h - k sigma that was not updated within scanning_duration
is cleared: the ray passed where that cell claims there is terrain. Only the part of each ray below
the highest known elevation can pass below a cell, so the samples start there (an upper bound on the
map's elevation is kept up to date), which makes the cleanup cheap when the robot looks down at the
ground in front of it. All rays are sampled at once (np.repeat over the sample counts).

The module is over 400 lines because the fusion, the visibility cleanup and the re-centring share
one set of preallocated work buffers (the hot path of the mapper); splitting them would pass
those buffers across modules.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ElevationMapConfig
from .noise import point_height_variance


@dataclass(frozen=True)
class FuseCounts:
    """What fuse_points did with one batch (counts of points or of cells, as named)."""

    n_points: int = 0
    """Points handed in."""
    n_invalid: int = 0
    """Points dropped: non-finite coordinates or variance, or variance <= 0."""
    n_outside_map: int = 0
    """Valid points outside the map's square."""
    n_below_top: int = 0
    """Points dropped by the one-batch top-surface rule (far below their cell's highest point)."""
    n_cells: int = 0
    """Cells the batch touched."""
    n_initialised: int = 0
    """Cells that were unknown and got their first height."""
    n_fused: int = 0
    """Cells Kalman-updated (measurement within the Mahalanobis gate)."""
    n_overwritten: int = 0
    """Cells re-initialised with a higher measurement within scanning_duration."""
    n_ignored: int = 0
    """Cells whose lower, gated-out measurement was ignored within scanning_duration."""
    n_noise_added: int = 0
    """Older cells whose gated-out measurement added multi-height noise."""
    n_invalidated: int = 0
    """Cells made unknown because their variance exceeded max_variance."""


@dataclass(frozen=True)
class ScanFuseResult:
    """What fuse_scan did with one scan."""

    n_rays: int
    n_nan: int
    """NaN ranges (dropped)."""
    n_inf: int
    """+inf / -inf ranges (no return / too close; dropped from fusion, +inf rays used for cleanup)."""
    n_out_of_range: int
    """Finite ranges outside [range_min, range_max] (dropped)."""
    n_cleared: int
    """Cells removed by visibility cleanup."""
    n_cleanup_samples: int
    """Ray samples the visibility cleanup tested (its cost)."""
    points: FuseCounts
    """The fusion of the remaining points."""


class ElevationMap:
    """A square robot-centric grid of elevation, variance and last-update time (see module doc)."""

    def __init__(self, config: ElevationMapConfig | None = None, center_xy_m: tuple[float, float] = (0.0, 0.0)):
        self.config = config if config is not None else ElevationMapConfig()
        n = self.config.length_cells
        self._n = n
        self._res = float(self.config.resolution_m)
        self._h = np.full((n, n), np.nan)
        self._var = np.full((n, n), np.nan)
        self._t = np.full((n, n), np.nan)
        # Derived layer of the visibility cleanup: h - k sigma, the height a ray must pass below.
        self._floor = np.full((n, n), np.nan)
        # Flat views of the storage (the update path indexes cells by one integer).
        self._h_f, self._var_f, self._t_f = self._h.reshape(-1), self._var.reshape(-1), self._t.reshape(-1)
        self._floor_f = self._floor.reshape(-1)
        # Scratch buffers of the batch reduction; always left as they were found.
        self._zmax = np.full(n * n, -np.inf)
        self._wsum = np.zeros(n * n)
        self._wz = np.zeros(n * n)
        self._z_top = -np.inf  # upper bound on the floor layer (for the cleanup's pruning)
        self._set_origin(self._origin_for(*center_xy_m))
        self._work: dict[str, np.ndarray] = {}
        self._trig_angles: np.ndarray | None = None
        self._trig: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ geometry
    @property
    def resolution_m(self) -> float:
        return self._res

    @property
    def shape(self) -> tuple[int, int]:
        return (self._n, self._n)

    @property
    def origin_index(self) -> tuple[int, int]:
        """Global cell index (floor(x / res), floor(y / res)) of contract cell (0, 0)."""
        return int(self._origin[0]), int(self._origin[1])

    @property
    def x_min(self) -> float:
        """Lower x edge of the map [m] (map frame)."""
        return float(self._origin[0] * self._res)

    @property
    def y_min(self) -> float:
        """Lower y edge of the map [m] (map frame)."""
        return float(self._origin[1] * self._res)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(x (N,), y (N,)) [m]: centres of rows r and of columns c."""
        k = np.arange(self._n) + 0.5
        return (self._origin[0] + k) * self._res, (self._origin[1] + k) * self._res

    def _set_origin(self, origin: np.ndarray) -> None:
        n = self._n
        self._origin = origin
        # Storage row (times N) and column of each contract row / column: the circular buffer.
        self._wrap_r = ((np.arange(n) + int(origin[0])) % n) * n
        self._wrap_c = (np.arange(n) + int(origin[1])) % n

    def _workspace(self, n: int) -> dict[str, np.ndarray]:
        """Scratch arrays of at least n points, reused across batches (a fresh large array costs
        page faults, which at 1e5 points cost as much as the arithmetic)."""
        if not self._work or self._work["f0"].shape[0] < n:
            size = max(n, 2048)
            self._work = {k: np.empty(size) for k in ("f0", "f1", "f2")}
            self._work.update({k: np.empty(size, dtype=np.intp) for k in ("i0", "i1")})
            self._work.update({k: np.empty(size, dtype=bool) for k in ("b0", "b1")})
        return self._work

    def _origin_for(self, x_m: float, y_m: float) -> np.ndarray:
        # Robot at the map's centre, rounded to the nearest cell corner.
        half = self._n // 2
        return np.array(
            [np.floor(x_m / self._res + 0.5) - half, np.floor(y_m / self._res + 0.5) - half], dtype=np.int64
        )

    # ------------------------------------------------------------------ layers (contract order)
    def _ordered(self, layer: np.ndarray) -> np.ndarray:
        # Contract row r lives at storage row (origin_r + r) mod N: roll by -(origin mod N).
        return np.roll(layer, (-int(self._origin[0] % self._n), -int(self._origin[1] % self._n)), axis=(0, 1))

    @property
    def elevation(self) -> np.ndarray:
        """Elevation [m], (N, N) in contract order (a copy), NaN = unknown."""
        return self._ordered(self._h)

    @property
    def variance(self) -> np.ndarray:
        """Variance of the elevation [m^2], (N, N) in contract order (a copy), NaN = unknown."""
        return self._ordered(self._var)

    @property
    def last_update_s(self) -> np.ndarray:
        """Stamp of each cell's last update [s], (N, N) in contract order (a copy), NaN = unknown."""
        return self._ordered(self._t)

    def _local_index(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional contract indices (x / res - origin_r, y / res - origin_c) of map-frame points.

        The point lies in the map iff both are in [0, N) (False for NaN and inf); its cell is their
        integer part. Kept in one place so that fusion and queries agree to the last bit.
        """
        inv = 1.0 / self._res
        return x_m * inv - float(self._origin[0]), y_m * inv - float(self._origin[1])

    def _flat_storage(self, fr: np.ndarray, fc: np.ndarray, work: dict[str, np.ndarray] | None = None) -> np.ndarray:
        """Flat storage index of in-map fractional indices (see _local_index), via the wrap tables
        (storage row of contract row r = (r + origin_r) mod N, times N). Truncation == floor here.
        With work (a _workspace), the result and temporaries live in it (no new arrays)."""
        m = fr.shape[0]
        r = np.empty(m, np.intp) if work is None else work["i0"][:m]
        c = np.empty(m, np.intp) if work is None else work["i1"][:m]
        np.copyto(r, fr, casting="unsafe")
        np.copyto(c, fc, casting="unsafe")
        # mode="clip": the indices are in range; "raise" would buffer the output.
        np.take(self._wrap_r, r, out=r, mode="clip")
        r += np.take(self._wrap_c, c, out=c, mode="clip")
        return r

    def _storage_index(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(flat storage index, inside-the-map mask) of finite map-frame points; the index of a
        point outside the map is that of the nearest edge cell (mask it out)."""
        fr, fc = self._local_index(x_m, y_m)
        inside = (fr >= 0.0) & (fr < self._n) & (fc >= 0.0) & (fc < self._n)
        s = self._flat_storage(np.clip(fr, 0.0, self._n - 1), np.clip(fc, 0.0, self._n - 1))
        return s, inside

    def height_at(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray | float:
        """Elevation [m] of the cells containing map-frame points (x, y broadcast together).

        NaN where the cell is unknown or the point is off the map; a float for scalar inputs.
        """
        x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        xf, yf = x.reshape(-1), y.reshape(-1)
        finite = np.isfinite(xf) & np.isfinite(yf)
        s, inside = self._storage_index(np.where(finite, xf, 0.0), np.where(finite, yf, 0.0))
        ok = finite & inside
        out = np.full(xf.shape, np.nan)
        out[ok] = self._h_f[s[ok]]
        out = out.reshape(x.shape)
        return out if out.ndim else float(out)

    # ------------------------------------------------------------------ motion
    def clear(self) -> None:
        """Forget every cell (e.g. when time jumps back: a simulator reset)."""
        self._h.fill(np.nan)
        self._var.fill(np.nan)
        self._t.fill(np.nan)
        self._floor.fill(np.nan)
        self._z_top = -np.inf

    def move_to(self, x_m: float, y_m: float) -> tuple[int, int]:
        """Re-centre the map on map-frame (x, y) by whole cells; returns the shift (dr, dc) [cells].

        Cells that leave the map are cleared (their storage is what the entering cells reuse); the
        others keep their world position. Cost: the entering rows and columns only.
        """
        new = self._origin_for(x_m, y_m)
        shift = new - self._origin
        if not shift.any():
            return 0, 0
        n = self._n
        for axis in (0, 1):
            d = int(shift[axis])
            if d == 0:
                continue
            if abs(d) >= n:
                idx = slice(None)
            elif d > 0:  # entering global indices old + N ... new + N - 1
                idx = np.arange(self._origin[axis] + n, new[axis] + n) % n
            else:  # entering global indices new ... old - 1
                idx = np.arange(new[axis], self._origin[axis]) % n
            for layer in (self._h, self._var, self._t, self._floor):
                if axis == 0:
                    layer[idx, :] = np.nan
                else:
                    layer[:, idx] = np.nan
        self._set_origin(new)
        # The bound only has to stay an upper bound; tighten it now that cells left.
        known = self._floor[~np.isnan(self._floor)]
        self._z_top = float(known.max()) if known.size else -np.inf
        return int(shift[0]), int(shift[1])

    # ------------------------------------------------------------------ fusion
    def fuse_points(self, points_m: np.ndarray, variances_m2: np.ndarray, stamp_s: float) -> FuseCounts:
        """Fuse map-frame points (n, 3) [m] with height variances (n,) [m^2] measured at stamp_s [s].

        Invalid points (non-finite, variance <= 0) and points off the map are dropped and counted.
        Several points in one cell: the top-surface, inverse-variance rule of the module doc.
        """
        if not np.isfinite(stamp_s):
            raise ValueError(f"fuse_points: stamp_s must be finite, got {stamp_s!r}")
        p = np.asarray(points_m, dtype=float).reshape(-1, 3)
        v = np.asarray(variances_m2, dtype=float).reshape(-1)
        if v.shape[0] != p.shape[0]:
            raise ValueError(f"fuse_points: {p.shape[0]} points but {v.shape[0]} variances")
        cfg, n = self.config, self._n
        n_points = p.shape[0]
        W = self._workspace(n_points)
        inv = 1.0 / self._res
        fr = np.multiply(p[:, 0], inv, out=W["f0"][:n_points])
        fr -= float(self._origin[0])
        fc = np.multiply(p[:, 1], inv, out=W["f1"][:n_points])
        fc -= float(self._origin[1])  # = _local_index, into the workspace
        z = p[:, 2]
        # NaN / inf x or y fail the range tests; z and the variance are checked here.
        ok, b = W["b0"][:n_points], W["b1"][:n_points]
        np.greater_equal(fr, 0.0, out=ok)
        ok &= np.less(fr, n, out=b)
        ok &= np.greater_equal(fc, 0.0, out=b)
        ok &= np.less(fc, n, out=b)
        ok &= np.greater(v, 0.0, out=b)
        ok &= np.isfinite(np.add(z, v, out=W["f2"][:n_points]), out=b)
        n_ok = int(np.count_nonzero(ok))
        n_invalid = 0
        if n_ok < n_points:
            bad = ~ok
            pb, vb = p[bad], v[bad]
            n_invalid = int(np.count_nonzero(~(np.isfinite(pb).all(axis=1) & np.isfinite(vb) & (vb > 0.0))))
            keep_idx = np.flatnonzero(ok)
            fr, fc, z, v = fr[keep_idx], fc[keep_idx], z[keep_idx], v[keep_idx]
        if n_ok == 0:
            return FuseCounts(n_points=n_points, n_invalid=n_invalid, n_outside_map=n_points - n_invalid)
        s = self._flat_storage(fr, fc, W)

        # --- one batch -> one measurement per cell (module doc, rules 1-2) ---
        np.maximum.at(self._zmax, s, z)
        depth = np.take(self._zmax, s, out=W["f0"][:n_ok], mode="clip")  # fr is no longer needed
        depth -= z  # >= 0: how far below its cell's highest point
        depth *= depth
        keep = np.less_equal(
            depth, np.multiply(v, cfg.mahalanobis_threshold**2, out=W["f1"][:n_ok]), out=W["b0"][:n_ok]
        )
        n_kept = int(np.count_nonzero(keep))  # depth <= threshold * sigma_i
        w = np.divide(keep, v, out=W["f2"][:n_ok])  # inverse variance of the kept points, 0 for the others
        np.add.at(self._wsum, s, w)
        np.add.at(self._wz, s, np.multiply(w, z, out=depth))
        u = np.flatnonzero(self._wsum)  # the touched cells: each keeps at least its highest point
        wsum = self._wsum[u]
        z_m = self._wz[u] / wsum
        v_m = 1.0 / wsum
        self._zmax[u] = -np.inf
        self._wsum[u] = 0.0
        self._wz[u] = 0.0

        # --- per-cell update against the prior (module doc) ---
        h, var, t_last = self._h_f[u], self._var_f[u], self._t_f[u]
        innov = z_m - h
        S = var + v_m  # innovation variance
        with np.errstate(invalid="ignore"):
            in_gate = innov * innov <= cfg.mahalanobis_threshold**2 * S  # False for unknown cells
        gain = var / S  # 1-D Kalman gain
        h_new = h + gain * innov
        var_new = var - gain * var  # = var sigma_p^2 / (var + sigma_p^2)
        t_new = np.full(u.shape, float(stamp_s))
        out = np.flatnonzero(~in_gate)
        n_unknown = n_over = n_ignored = n_noise = 0
        if out.size:
            ho, vo, to, zo, vmo = h[out], var[out], t_last[out], z_m[out], v_m[out]
            unknown = np.isnan(ho)
            with np.errstate(invalid="ignore"):
                recent = (stamp_s - to) <= cfg.scanning_duration_s
            higher = zo > ho
            reinit = unknown | (recent & higher)  # first height, or the higher point wins
            noise = ~unknown & ~recent  # old cell disagrees: let its variance grow
            n_unknown = int(np.count_nonzero(unknown))
            n_over = int(np.count_nonzero(reinit)) - n_unknown
            n_noise = int(np.count_nonzero(noise))
            n_ignored = out.size - n_unknown - n_over - n_noise
            h_new[out] = np.where(reinit, zo, ho)
            var_new[out] = np.where(reinit, vmo, vo + noise * cfg.multi_height_noise_m2)
            t_new[out] = np.where(reinit, float(stamp_s), to)
        np.maximum(var_new, cfg.min_variance_m2, out=var_new)
        invalid = np.flatnonzero(var_new > cfg.max_variance_m2)
        if invalid.size:
            h_new[invalid] = np.nan
            var_new[invalid] = np.nan
            t_new[invalid] = np.nan
        self._h_f[u] = h_new
        self._var_f[u] = var_new
        self._t_f[u] = t_new
        floor = h_new - cfg.visibility_cleanup_sigmas * np.sqrt(var_new)
        self._floor_f[u] = floor
        top = np.nanmax(floor) if invalid.size < u.size else -np.inf
        if top > self._z_top:
            self._z_top = float(top)
        return FuseCounts(
            n_points=n_points,
            n_invalid=n_invalid,
            n_outside_map=n_points - n_invalid - n_ok,
            n_below_top=n_ok - n_kept,
            n_cells=int(u.size),
            n_initialised=n_unknown,
            n_fused=int(u.size - out.size),
            n_overwritten=n_over,
            n_ignored=n_ignored,
            n_noise_added=n_noise,
            n_invalidated=int(invalid.size),
        )

    def _beam_trig(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # A scanner's angles never change: cache cos / sin of the last angle array.
        if self._trig is None or self._trig_angles is None or not np.array_equal(angles, self._trig_angles):
            self._trig_angles = angles.copy()
            self._trig = (np.cos(angles), np.sin(angles))
        return self._trig

    def fuse_scan(
        self,
        ranges_m: np.ndarray,
        angles_rad: np.ndarray,
        T_map_laser: np.ndarray,
        stamp_s: float,
        range_min_m: float | None = None,
        range_max_m: float | None = None,
        Sigma_pose: np.ndarray | None = None,
    ) -> ScanFuseResult:
        """Fuse one planar laser scan taken from pose T_map_laser (4, 4) at stamp_s [s].

        ranges_m (n,) [m] and angles_rad (n,) [rad] (beam i along (cos a_i, sin a_i, 0) in the laser
        frame). NaN and infinite ranges and ranges outside [range_min, range_max] (defaults: the
        config's) are dropped and counted; +inf rays (no return) still clear cells they pass below.
        Sigma_pose: see noise.point_height_variance (None: ground-truth pose). The map is not moved:
        call move_to with the robot's position first.
        """
        r = np.asarray(ranges_m, dtype=float).reshape(-1)
        a = np.asarray(angles_rad, dtype=float).reshape(-1)
        if r.shape != a.shape:
            raise ValueError(f"fuse_scan: {r.shape[0]} ranges but {a.shape[0]} angles")
        T = np.asarray(T_map_laser, dtype=float)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise ValueError("fuse_scan: T_map_laser must be a finite 4 x 4 transform")
        if not np.isfinite(stamp_s):
            raise ValueError(f"fuse_scan: stamp_s must be finite, got {stamp_s!r}")
        r_min = self.config.range_min_m if range_min_m is None else float(range_min_m)
        r_max = self.config.range_max_m if range_max_m is None else float(range_max_m)
        cos_a, sin_a = self._beam_trig(a)
        R, origin = T[:3, :3], T[:3, 3]
        # u = R @ (cos a, sin a, 0)
        u = np.outer(cos_a, R[:, 0]) + np.outer(sin_a, R[:, 1])
        nan = np.isnan(r)
        inf = np.isinf(r)
        with np.errstate(invalid="ignore"):
            ok = (r >= r_min) & (r <= r_max)  # False for NaN and +-inf beyond the limits
        ok &= ~inf
        n_nan, n_inf = int(np.count_nonzero(nan)), int(np.count_nonzero(inf))
        n_out = r.shape[0] - n_nan - n_inf - int(np.count_nonzero(ok))

        n_cleared = n_samples = 0
        if self.config.visibility_cleanup:
            no_return = r == np.inf
            n_cleared, n_samples = self._visibility_cleanup(origin, u, r, ok, no_return, stamp_s)

        r_ok, u_ok = r[ok], u[ok]
        points = origin + r_ok[:, None] * u_ok
        variances = point_height_variance(r_ok, u_ok, self.config, Sigma_pose)
        counts = self.fuse_points(points, variances, stamp_s)
        return ScanFuseResult(
            n_rays=int(r.shape[0]), n_nan=n_nan, n_inf=n_inf, n_out_of_range=n_out, n_cleared=n_cleared,
            n_cleanup_samples=n_samples, points=counts
        )

    # ------------------------------------------------------------------ visibility cleanup
    def _visibility_cleanup(
        self, origin: np.ndarray, u: np.ndarray, r: np.ndarray, hit: np.ndarray, no_return: np.ndarray, stamp_s: float
    ) -> tuple[int, int]:
        """Clear stale cells that rays pass below (module doc). Returns (cells cleared, samples)."""
        cfg, n = self.config, self._n
        if self._z_top == -np.inf:
            return 0, 0
        o_r, o_c = self._local_index(origin[0], origin[1])
        if not (0.0 <= o_r < n and 0.0 <= o_c < n):  # the sensor is always inside a robot-centric map
            return 0, 0
        use = hit | no_return
        if cfg.visibility_cleanup_ray_stride > 1:
            stride = np.zeros_like(use)
            stride[:: cfg.visibility_cleanup_ray_stride] = True
            use &= stride
        idx = np.flatnonzero(use)
        if idx.size == 0:
            return 0, 0
        oz = float(origin[2])
        # Ray i in local fractional indices: (o_r, o_c) + t (ux, uy) / res; height oz + t uz.
        ur, uc, uz = u[idx, 0] / self._res, u[idx, 1] / self._res, u[idx, 2]
        major = np.maximum(np.abs(ur), np.abs(uc))  # cells per metre along the dominant axis
        with np.errstate(divide="ignore", invalid="ignore"):
            # End of the useful part: short of the hit by the horizontal margin; no-return: inf.
            t_hi = np.where(
                hit[idx], r[idx] - cfg.visibility_cleanup_end_margin_m / (np.hypot(ur, uc) * self._res), np.inf
            )
            # ... and before the ray leaves the map's square (slab method, in index units).
            tr = np.where(ur > 0, (n - o_r) / ur, np.where(ur < 0, -o_r / ur, np.inf))
            tc = np.where(uc > 0, (n - o_c) / uc, np.where(uc < 0, -o_c / uc, np.inf))
            t_hi = np.minimum(t_hi, np.minimum(tr, tc))
            # Start: only below the highest floor can a ray pass below a cell:
            # oz + t uz < z_top  <=>  t > (z_top - oz) / uz for uz < 0.
            t_lo = np.where(uz < 0, np.maximum((self._z_top - oz) / uz, 0.0), np.where(oz < self._z_top, 0.0, np.inf))
            # One sample per visibility_cleanup_step_m along the dominant horizontal axis.
            dt = (cfg.visibility_cleanup_step_m / self._res) / major
            span = (t_hi - t_lo) / dt
        n_samples = np.ceil(np.where(np.isfinite(span) & (span > 0.0), span, 0.0)).astype(np.intp)
        total = int(n_samples.sum())
        if total == 0:
            return 0, 0
        ray = np.repeat(np.arange(idx.size), n_samples)
        k = np.arange(total) - np.repeat(np.cumsum(n_samples) - n_samples, n_samples)
        t = t_lo[ray] + k * dt[ray]
        # Samples lie in the map by construction (t <= exit); the min guards the last rounding.
        rows = np.minimum((o_r + t * ur[ray]).astype(np.intp), n - 1)
        cols = np.minimum((o_c + t * uc[ray]).astype(np.intp), n - 1)
        s = self._wrap_r[rows] + self._wrap_c[cols]
        with np.errstate(invalid="ignore"):
            below = (oz + t * uz[ray]) < self._floor_f[s]  # False for unknown cells
            cand = s[below]
            stale = ~((stamp_s - self._t_f[cand]) <= cfg.scanning_duration_s)
        cells = np.unique(cand[stale])
        if cells.size:
            for layer in (self._h_f, self._var_f, self._t_f, self._floor_f):
                layer[cells] = np.nan
        return int(cells.size), total
