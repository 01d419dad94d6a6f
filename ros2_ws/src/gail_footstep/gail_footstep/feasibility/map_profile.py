"""Height profiles along x from the robot's elevation map, and the step edges in them (the fitted
staircase of map_terrain.py).

Arrays: the map (n, n) [m], NaN = unknown, rows along x and columns along y in `odom`, its centre
(x, y) [m]; feet (4, 3) foot-sphere centres [m]."""

from __future__ import annotations

import numpy as np

from sim_bridge.robot.model import ANYMAL_B


def _rows(map_elevation: np.ndarray, map_centre_xy, x0_m: float, x1_m: float, y0_m: float, y1_m: float,
          resolution_m: float, half_cols: int | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """(block: the map's cells of the rows from x0_m to x1_m and of the columns from y0_m to y1_m
    (half_cols given: the column through y0_m and half_cols on either side), clipped to the map;
    x (K,) of the rows' lower boundaries [m]; x_min of the map [m])."""
    E = np.asarray(map_elevation, dtype=float)
    n = E.shape[0]
    x_min = float(map_centre_xy[0]) - 0.5 * n * resolution_m
    y_min = float(map_centre_xy[1]) - 0.5 * n * resolution_m
    r0 = max(int(np.floor((x0_m - x_min) / resolution_m)), 0)
    r1 = min(int(np.floor((x1_m - x_min) / resolution_m)) + 1, n)
    if half_cols is None:
        c0, c1 = int(np.floor((y0_m - y_min) / resolution_m)), int(np.floor((y1_m - y_min) / resolution_m)) + 1
    else:
        c = int(np.floor((y0_m - y_min) / resolution_m))
        c0, c1 = c - half_cols, c + half_cols + 1
    c0, c1 = max(c0, 0), min(c1, n)
    if r1 <= r0 or c1 <= c0:
        return np.zeros((0, 0)), np.zeros(0), x_min
    return E[r0:r1, c0:c1], x_min + (r0 + np.arange(r1 - r0)) * resolution_m, x_min


def _fill_with_feet(h: np.ndarray, x_rows: np.ndarray, x_min: float, p_odom_feet, y_m: float, max_dy_m: float,
                    resolution_m: float, foot_radius_m: float) -> None:
    """Unknown rows of h under a foot (within max_dy_m of y_m) take its contact height (z - r):
    proprioception, the cells under the stance feet are known."""
    if p_odom_feet is None or x_rows.size == 0:
        return
    r0 = int(round((x_rows[0] - x_min) / resolution_m))
    for f in np.asarray(p_odom_feet, dtype=float):
        rf = int(np.floor((f[0] - x_min) / resolution_m)) - r0
        if 0 <= rf < h.size and abs(f[1] - y_m) < max_dy_m and not np.isfinite(h[rf]):
            h[rf] = f[2] - foot_radius_m


def map_row_profile(map_elevation: np.ndarray, map_centre_xy, x0_m: float, x1_m: float, y_m: float,
                    resolution_m: float = 0.02, p_odom_feet: np.ndarray | None = None,
                    foot_radius_m: float = ANYMAL_B.foot_radius_m) -> tuple[np.ndarray, np.ndarray]:
    """(x (K,) lower boundary of each map row [m], h (K,) height [m], NaN = unknown) of the map
    rows from x0_m to x1_m along the row through y_m: the mean of the known cells of that column
    and its two neighbours; the feet (4, 3), when given, fill the unknown rows under them (within
    0.2 m in y) with their contact height."""
    block, x_rows, x_min = _rows(map_elevation, map_centre_xy, x0_m, x1_m, y_m, y_m, resolution_m, half_cols=1)
    if x_rows.size == 0 or block.shape[1] == 0:
        return np.zeros(0), np.zeros(0)
    known = np.isfinite(block)
    cnt = known.sum(axis=1)
    h = np.where(cnt > 0, np.where(known, block, 0.0).sum(axis=1) / np.maximum(cnt, 1), np.nan)
    _fill_with_feet(h, x_rows, x_min, p_odom_feet, y_m, 0.2, resolution_m, foot_radius_m)
    return x_rows, h


def profile_edges(x_rows: np.ndarray, h: np.ndarray, step_threshold_m: float) -> np.ndarray:
    """x [m] of the step edges of a row profile (map_row_profile): height jumps of more than
    step_threshold_m between consecutive known rows (comments below); (K,) possibly empty."""
    # Consecutive KNOWN rows k_j, k_{j+1} (unknown rows between them skipped) whose heights differ
    # by more than the threshold: an edge lies between them. Going up (k_{j+1} higher) it is taken
    # at the boundary before k_{j+1}: the laser sees the riser face, and the unknown rows before it
    # are the unscanned start area or the floor behind the robot. Going down it is taken right
    # after k_j: the unknown rows are the laser's shadow beyond the edge. (Avoiding the whole gap
    # instead pushed the front feet at the start onto the first tread, which is not mapped yet.)
    k = np.nonzero(np.isfinite(h))[0]
    if k.size < 2:
        return np.zeros(0)
    dh = np.diff(h[k])
    big = np.abs(dh) > step_threshold_m
    rows = np.where(dh[big] > 0, k[1:][big], k[:-1][big] + 1)
    return x_rows[rows]


def band_profile(map_elevation: np.ndarray, map_centre_xy, x0_m: float, x1_m: float, y_m: float, half_band_m: float,
                 p_odom_feet: np.ndarray, resolution_m: float = 0.02,
                 foot_radius_m: float = ANYMAL_B.foot_radius_m) -> tuple[np.ndarray, np.ndarray]:
    """(x (K,) lower boundary of each map row [m], h (K,) [m], NaN = unknown) from x0_m to x1_m:
    the median of the known cells within +- half_band_m of y_m; a row under a foot of p_odom_feet
    (4, 3) that has none takes that foot's contact height (z - foot radius; the map does not see
    the ground under the robot at the start, the feet touch it)."""
    block, x_rows, x_min = _rows(map_elevation, map_centre_xy, x0_m, x1_m, y_m - half_band_m, y_m + half_band_m,
                                 resolution_m)
    if x_rows.size == 0 or block.shape[1] == 0:
        return np.zeros(0), np.zeros(0)
    h = np.full(x_rows.size, np.nan)
    for r in np.nonzero(np.isfinite(block).any(axis=1))[0]:
        h[r] = float(np.median(block[r][np.isfinite(block[r])]))
    _fill_with_feet(h, x_rows, x_min, p_odom_feet, y_m, np.inf, resolution_m, foot_radius_m)
    return x_rows, h


def profile_levels(
    x_rows: np.ndarray, h: np.ndarray, step_threshold_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A row profile (map_row_profile, band_profile) cut into level intervals: (breaks (K + 1,)
    [m], z (K,) [m], known (K,) the number of known rows of each) with z[k] on breaks[k] <= x <
    breaks[k + 1], from the first known row to the end of the last row (the rows before the first
    known one are not in any level); K = 0 (empty arrays) when no row is known.

    The known rows are taken in order; a row joins the current interval while its height is
    within step_threshold_m of the median of the interval's heights, else it starts a new one.
    Unlike profile_edges (a jump between two neighbouring known rows) this also cuts a riser
    whose face the map smeared into a ramp of small steps (each < the threshold, so profile_edges
    finds no edge, e.g. between the start floor and the first tread of a flight). The cut between two
    intervals lies where profile_edges puts an edge: before the first row of a higher interval,
    right after the last row of a lower one's predecessor (the unknown rows between them are the
    unscanned floor before a riser, or the laser's shadow beyond a downward edge). z[k] is the
    median of the interval's heights."""
    k = np.nonzero(np.isfinite(h))[0]
    if k.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=int)
    res = float(x_rows[1] - x_rows[0]) if x_rows.size > 1 else 0.02
    starts, levels = [int(k[0])], [[float(h[k[0]])]]
    prev = int(k[0])
    for j in k[1:]:
        hj = float(h[j])
        med = float(np.median(levels[-1]))
        if abs(hj - med) <= step_threshold_m:
            levels[-1].append(hj)
        else:
            starts.append(int(j) if hj > med else prev + 1)
            levels.append([hj])
        prev = int(j)
    breaks = np.concatenate([x_rows[np.asarray(starts)], [x_rows[-1] + res]])
    return breaks, np.array([float(np.median(v)) for v in levels]), np.array([len(v) for v in levels])


def merge_dips(breaks: np.ndarray, z: np.ndarray, known: np.ndarray, max_rows: int,
               step_threshold_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levels (profile_levels' breaks (K + 1,), z (K,), known (K,)) with every dip merged away: a
    level k of at most max_rows known rows with z[k] < min(z[k - 1], z[k + 1]) and
    |z[k - 1] - z[k + 1]| <= step_threshold_m becomes part of one level from breaks[k - 1] to
    breaks[k + 2], at the known-weighted mean of z[k - 1] and z[k + 1] (the dip's own heights are
    left out), with known[k - 1] + known[k + 1] rows. Left to right; a merged level may close
    the next dip. max_rows = 0: unchanged."""
    b, zz, kk = (
        list(np.asarray(breaks, dtype=float)),
        list(np.asarray(z, dtype=float)),
        list(np.asarray(known, dtype=int)),
    )
    k = 1
    while max_rows > 0 and k < len(zz) - 1:
        if kk[k] <= max_rows and zz[k] < min(zz[k - 1], zz[k + 1]) and abs(zz[k - 1] - zz[k + 1]) <= step_threshold_m:
            n = kk[k - 1] + kk[k + 1]
            zz[k - 1] = (kk[k - 1] * zz[k - 1] + kk[k + 1] * zz[k + 1]) / max(n, 1)
            kk[k - 1] = n
            del zz[k : k + 2], kk[k : k + 2], b[k : k + 2]
        else:
            k += 1
    return np.asarray(b), np.asarray(zz), np.asarray(kk, dtype=int)
