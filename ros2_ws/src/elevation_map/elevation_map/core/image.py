"""Map-to-image helper: elevation as a colour image with unknown cells marked (for plots, README).

Orientation: a top-down view with map +x up and +y to the left, i.e. image row 0 is the map's
highest x row and image column 0 its highest y column (pixel = elevation[::-1, ::-1]).
"""

from __future__ import annotations

import numpy as np

# Viridis, sampled at 9 evenly spaced points (matplotlib's values), interpolated linearly.
_VIRIDIS = np.array(
    [
        [68, 1, 84],
        [71, 44, 122],
        [59, 81, 139],
        [44, 113, 142],
        [33, 144, 141],
        [39, 173, 129],
        [92, 200, 99],
        [170, 220, 50],
        [253, 231, 37],
    ],
    dtype=float,
)
UNKNOWN_RGB: tuple[int, int, int] = (255, 0, 255)
"""Colour of unknown (NaN) cells: magenta, which the colour map never produces."""


def elevation_to_rgb(
    elevation_m: np.ndarray,
    vmin_m: float | None = None,
    vmax_m: float | None = None,
    unknown_rgb: tuple[int, int, int] = UNKNOWN_RGB,
) -> np.ndarray:
    """(N, M) elevation [m] in contract order -> (N, M, 3) uint8 RGB, top-down (module doc).

    The colour scale spans [vmin_m, vmax_m] (default: the known cells' min and max).
    """
    h = np.asarray(elevation_m, dtype=float)[::-1, ::-1]
    known = np.isfinite(h)
    lo = float(np.min(h[known])) if vmin_m is None and known.any() else (vmin_m or 0.0)
    hi = float(np.max(h[known])) if vmax_m is None and known.any() else (vmax_m if vmax_m is not None else lo + 1.0)
    if hi <= lo:
        hi = lo + 1e-6
    f = np.clip((np.where(known, h, lo) - lo) / (hi - lo), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i0 = np.minimum(f.astype(int), len(_VIRIDIS) - 2)
    frac = (f - i0)[..., None]
    rgb = _VIRIDIS[i0] * (1.0 - frac) + _VIRIDIS[i0 + 1] * frac
    rgb[~known] = unknown_rgb
    return np.round(rgb).astype(np.uint8)


def save_elevation_png(
    path: str,
    elevation_m: np.ndarray,
    vmin_m: float | None = None,
    vmax_m: float | None = None,
    scale: int = 2,
) -> str:
    """Write elevation_to_rgb(...) as a PNG, each cell scale x scale pixels. Returns path."""
    from PIL import Image  # an optional dependency of the helper only

    rgb = elevation_to_rgb(elevation_m, vmin_m, vmax_m)
    if scale > 1:
        rgb = np.repeat(np.repeat(rgb, scale, axis=0), scale, axis=1)
    Image.fromarray(rgb, mode="RGB").save(path)
    return path
