"""The policy's view: ONE function from (200 x 200 elevation map, feet vector) to the network input.

Used by the fast env, by training on dataset pairs and by footstep_policy_node, so that the three
see exactly the same numbers.

Inputs (the dataset's array names, CONTRACTS.md grid layout):
  map_elevation (200, 200) float32, NaN = unknown; cell (r, c) centre at
      x = x_min + (r + 0.5) res, y = y_min + (c + 0.5) res, with x_min = cx - L/2, y_min = cy - L/2
      (map_centre_xy = (cx, cy), L = 200 res = 4 m, res = 0.02 m);
  p_odom_base (3,) the base position in `odom`;
  feet (8,) x, z per leg LF RF LH RH of p_odom_foot - p_odom_base (odom axes).

View (ViewConfig defaults): a crop aligned with the odom axes (every world runs along +x; the base
yaw stays within a few degrees of 0 on the course, so the view is not rotated), centred on the
base in x-y:
  rows i = 0..n_x-1 at x = x_base + x_min_m + (i + 0.5) dx, dx = res (no loss along the stairs:
      sub-cell positions come from linear interpolation between the two nearest map rows, so the
      view slides continuously with the base instead of jumping by whole cells);
  cols j = 0..n_y-1, each the mean over y_pool map columns (coarse across the stairs, where the
      terrain is constant), centred on y_base;
  channel 0: height relative to the base, (h - z_base) clipped to +-height_clip_m, 0 where unknown;
  channel 1: the known-cell mask, the fraction of the pooled/interpolated cells that are known.
So map_view has shape (2, n_x, n_y) = (2, 100, 10) by default: x from -0.8 m to +1.2 m, y +-0.4 m.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

MAP_CELLS = 200
"""Cells per side of the published elevation map (elevation_map.core.ElevationMapConfig default)."""
MAP_RESOLUTION_M = 0.02
"""Cell size of the published map [m]."""


@dataclass(frozen=True)
class ViewConfig:
    """Geometry of the policy's crop of the elevation map."""

    x_min_m: float = -0.8
    """Rear end of the crop, relative to the base x [m]."""
    n_x: int = 100
    """Rows along x, one per map cell (res) [-]."""
    y_pool: int = 4
    """Map columns averaged into one view column [-]."""
    n_y: int = 10
    """View columns across y (span n_y * y_pool * res, centred on the base) [-]."""
    height_clip_m: float = 1.0
    """Relative heights are clipped to +- this [m]."""
    resolution_m: float = MAP_RESOLUTION_M
    """Map cell size [m]."""
    map_cells: int = MAP_CELLS
    """Map cells per side [-]."""

    def __post_init__(self) -> None:
        for name in ("n_x", "y_pool", "n_y", "map_cells"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if not self.height_clip_m > 0.0:
            raise ValueError(f"height_clip_m: must be > 0, got {self.height_clip_m}")
        half = 0.5 * self.map_cells * self.resolution_m
        if self.x_min_m < -half or self.x_min_m + self.n_x * self.resolution_m > half:
            raise ValueError("x_min_m: the crop must lie inside the map around the base")
        if 0.5 * self.n_y * self.y_pool * self.resolution_m > half:
            raise ValueError("n_y: the crop must lie inside the map around the base")

    @property
    def map_shape(self) -> tuple[int, int, int]:
        return (2, self.n_x, self.n_y)

    def to_dict(self) -> dict:
        return asdict(self)


FEET_DIM = 8
"""x, z per leg LF RF LH RH."""
ACTION_DIM = 8
"""x, z displacement per leg LF RF LH RH (odom frame)."""


def policy_view(
    map_elevation: np.ndarray,
    map_centre_xy: np.ndarray,
    p_odom_base: np.ndarray,
    feet: np.ndarray,
    config: ViewConfig = ViewConfig(),
) -> dict[str, np.ndarray]:
    """{"map": (2, n_x, n_y) float32, "feet": (8,) float32} for one state (see the module doc).

    NaN or inf anywhere in the map means unknown; a non-finite base or feet raises ValueError (a
    NaN must never reach the network)."""
    p_base = np.asarray(p_odom_base, dtype=float).reshape(3)
    f = np.asarray(feet, dtype=np.float64).reshape(FEET_DIM)
    if not (np.isfinite(p_base).all() and np.isfinite(f).all()):
        raise ValueError("policy_view: p_odom_base and feet must be finite")
    E = np.asarray(map_elevation, dtype=np.float64)
    n, res = config.map_cells, config.resolution_m
    if E.shape != (n, n):
        raise ValueError(f"policy_view: map_elevation must be ({n}, {n}), got {E.shape}")
    cx, cy = float(map_centre_xy[0]), float(map_centre_xy[1])
    x_min, y_min = cx - 0.5 * n * res, cy - 0.5 * n * res
    # Rows: fractional map row of each view row centre, f = (x - x_min) / res - 0.5; linear
    # interpolation between rows floor(f) and floor(f) + 1 with weight w = f - floor(f).
    xs = p_base[0] + config.x_min_m + (np.arange(config.n_x) + 0.5) * res
    fr = (xs - x_min) / res - 0.5
    r0 = np.floor(fr).astype(int)
    w = fr - r0
    # Columns: the y_pool map columns nearest to the block centred on y_base.
    n_cols = config.n_y * config.y_pool
    c_first = int(np.round((p_base[1] - y_min) / res - 0.5 * n_cols))
    cols = c_first + np.arange(n_cols)
    rows = np.stack([r0, r0 + 1])  # (2, n_x)
    inside_r = (rows >= 0) & (rows < n)
    inside_c = (cols >= 0) & (cols < n)
    block = E[np.clip(rows, 0, n - 1)][:, :, np.clip(cols, 0, n - 1)]  # (2, n_x, n_cols)
    known = np.isfinite(block) & inside_r[:, :, None] & inside_c[None, None, :]
    h = np.where(known, block - p_base[2], 0.0)  # clipped after interpolation, so it stays exact
    wts = np.stack([1.0 - w, w])[:, :, None] * known  # (2, n_x, n_cols)
    # Pool: weighted mean of the known cells of each (2 rows x y_pool cols) block.
    wsum = wts.sum(axis=0).reshape(config.n_x, config.n_y, config.y_pool).sum(axis=2)
    hsum = (wts * h).sum(axis=0).reshape(config.n_x, config.n_y, config.y_pool).sum(axis=2)
    height = np.clip(
        np.where(wsum > 1e-9, hsum / np.maximum(wsum, 1e-9), 0.0), -config.height_clip_m, config.height_clip_m
    )
    mask = wsum / config.y_pool
    out_map = np.stack([height, mask]).astype(np.float32)
    return {"map": out_map, "feet": f.astype(np.float32)}


def policy_view_batch(
    map_elevation: np.ndarray,
    map_centre_xy: np.ndarray,
    base_pose: np.ndarray,
    feet: np.ndarray,
    config: ViewConfig = ViewConfig(),
) -> dict[str, np.ndarray]:
    """policy_view over the dataset's arrays: (N, 200, 200), (N, 2), (N, 7 or 3), (N, 8) ->
    {"map": (N, 2, n_x, n_y), "feet": (N, 8)} float32."""
    N = int(np.asarray(feet).shape[0])
    maps = np.zeros((N, *config.map_shape), dtype=np.float32)
    fv = np.zeros((N, FEET_DIM), dtype=np.float32)
    for i in range(N):
        v = policy_view(map_elevation[i], map_centre_xy[i], np.asarray(base_pose[i])[:3], feet[i], config)
        maps[i], fv[i] = v["map"], v["feet"]
    return {"map": maps, "feet": fv}


def feet_vector(p_odom_feet: np.ndarray, p_odom_base: np.ndarray) -> np.ndarray:
    """(8,) x, z per leg of p_odom_foot - p_odom_base from feet (4, 3) and base (3,)."""
    d = np.asarray(p_odom_feet, dtype=float) - np.asarray(p_odom_base, dtype=float)[None, :]
    return d[:, [0, 2]].reshape(FEET_DIM)


def action_from_targets(p_odom_targets: np.ndarray, p_odom_feet: np.ndarray) -> np.ndarray:
    """(8,) x, z displacement per leg from targets (4, 3) and current feet (4, 3)."""
    d = np.asarray(p_odom_targets, dtype=float) - np.asarray(p_odom_feet, dtype=float)
    return d[:, [0, 2]].reshape(ACTION_DIM)
