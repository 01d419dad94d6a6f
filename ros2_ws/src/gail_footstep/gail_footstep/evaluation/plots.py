"""Per-world side-profile plot with every touchdown marked (the report's Figure 8), matplotlib Agg."""

from __future__ import annotations

import numpy as np

from sim_bridge.robot.model import ANYMAL_B


def plot_side_profile(geometry, touchdowns: list[dict], path: str, title: str = "",
                      reference: list[dict] | None = None, labels: tuple[str, str] = ("", "expert")) -> str:
    """Terrain profile at y = 0 and touchdown contact points (x, z - foot radius), coloured by leg;
    `reference` (e.g. the expert's touchdowns on the same world) drawn as hollow markers of the same
    colours, `labels` = (prefix of the filled markers, prefix of the hollow ones)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = np.linspace(0.0, float(geometry.x_end), 2000)
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot(xs, geometry.profile(xs), color="0.3", lw=1.5, label="terrain (y = 0)")
    for e in np.asarray(geometry.step_edges_x):
        ax.axvline(e, color="0.85", lw=0.6, zorder=0)
    colours = {"LF": "tab:blue", "RF": "tab:orange", "LH": "tab:green", "RH": "tab:red"}
    for leg, c in colours.items():
        pts = [(t["x"], t["z"] - ANYMAL_B.foot_radius_m) for t in touchdowns if t["leg"] == leg]
        if pts:
            p = np.array(pts)
            ax.scatter(p[:, 0], p[:, 1], s=14, color=c, label=f"{labels[0]} {leg}".strip(), zorder=3)
        ref = [(t["x"], t["z"] - ANYMAL_B.foot_radius_m) for t in reference or () if t["leg"] == leg]
        if ref:
            p = np.array(ref)
            ax.scatter(p[:, 0], p[:, 1], s=34, facecolors="none", edgecolors=c, lw=0.9,
                       label=f"{labels[1]} {leg}".strip(), zorder=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title or geometry.name)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=7, ncol=5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
