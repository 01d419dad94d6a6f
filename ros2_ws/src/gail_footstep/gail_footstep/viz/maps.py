"""A labelled picture of one elevation map (matplotlib, Agg; core, no rclpy)."""

from __future__ import annotations

import numpy as np


def plot_elevation_map(
    elevation_m: np.ndarray,
    centre_xy_m: np.ndarray,
    resolution_m: float,
    path: str,
    title: str = "",
    p_base_xy_m: np.ndarray | None = None,
) -> str:
    """Top view of a (rows along x, cols along y) map in odom coordinates: x up, y to the left as
    seen from above, a colour bar in metres, unknown cells grey, the base marked if given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_x, n_y = elevation_m.shape
    x0 = centre_xy_m[0] - 0.5 * n_x * resolution_m
    y0 = centre_xy_m[1] - 0.5 * n_y * resolution_m
    # imshow row 0 at the top: flip rows so x grows upward, columns so +y is on the left.
    image = np.ma.masked_invalid(elevation_m[::-1, ::-1])
    cmap = matplotlib.colormaps["viridis"].copy()
    cmap.set_bad("0.8")
    fig, ax = plt.subplots(figsize=(5.2, 4.6))
    im = ax.imshow(
        image, cmap=cmap, extent=(y0 + n_y * resolution_m, y0, x0, x0 + n_x * resolution_m), interpolation="nearest"
    )
    if p_base_xy_m is not None:
        ax.plot(p_base_xy_m[1], p_base_xy_m[0], marker="^", color="red", markersize=9, label="base")
        ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel("y [m] (odom)")
    ax.set_ylabel("x [m] (odom)")
    ax.set_title(title or "elevation map (grey: unknown)", fontsize=10)
    fig.colorbar(im, ax=ax, label="elevation [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
