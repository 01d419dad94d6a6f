"""Support-polygon math of the crawl: signed distance to a polygon's edges, the support triangle
shrunk by a margin, and the closest point inside a triangle (gait/crawl.py uses them to keep the
CoM's ground projection inside the stance feet's triangle).

Points are (x, y) in `odom` [m].
"""

from __future__ import annotations

import math

import numpy as np


# ----------------------------------------------------------------------------- polygon math
# The polygon and base-pose math runs on Python floats (points as (x, y) / (x, y, z) tuples, R as
# three row tuples): on 2- and 3-vectors numpy's per-call overhead is most of the cost, and
# pre_swing_base_pose runs 5-13 times per policy step. The public functions take and return
# arrays.
def _ccw(poly: list) -> list:
    """The polygon [(x, y), ...] with counter-clockwise vertex order: twice its signed area,
    sum_i (x_i y_{i+1} - x_{i+1} y_i), is >= 0."""
    n = len(poly)
    s_fwd = s_bwd = 0.0
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        s_fwd += x0 * y1
        s_bwd += x1 * y0
    return poly if s_fwd - s_bwd >= 0.0 else poly[::-1]


def _xy_list(poly_xy) -> list:
    """An (N, 2) array-like as [(x, y), ...] of floats."""
    return [(x, y) for x, y in np.asarray(poly_xy, dtype=float).tolist()]


def _edge_distance(px: float, py: float, poly: list) -> float:
    """signed_edge_distance for a CCW polygon [(x, y), ...] (NaN if any edge gives NaN)."""
    n = len(poly)
    best = math.inf
    for i in range(n):
        (ax, ay), (bx, by) = poly[i], poly[(i + 1) % n]
        ux, uy = bx - ax, by - ay
        length = max(math.sqrt(ux * ux + uy * uy), 1e-12)
        ux, uy = ux / length, uy / length
        d = -uy * (px - ax) + ux * (py - ay)  # n . (p - a), n = (-u_y, u_x)
        if d != d:
            return d
        if d < best:
            best = d
    return best


def signed_edge_distance(p_xy: np.ndarray, poly_xy: np.ndarray) -> float:
    """Signed distance of p (2,) to the boundary of the convex polygon (N, 2): > 0 inside.

    For a CCW edge a->b with unit direction u, the inward normal is n = (-u_y, u_x) and the
    distance of p from that edge's line is n . (p - a); the minimum over edges is the distance to
    the boundary for points inside (and a lower bound of minus the distance outside).
    """
    px, py = np.asarray(p_xy, dtype=float).reshape(2).tolist()
    return _edge_distance(px, py, _ccw(_xy_list(poly_xy)))


def support_margin_ok(p_com_xy: np.ndarray, stance_xy: np.ndarray, margin_m: float) -> bool:
    """True when the CoM projection lies inside the support polygon shrunk by margin_m."""
    return signed_edge_distance(p_com_xy, stance_xy) >= margin_m


def _shrink_triangle(tri: list, margin_m: float) -> list | None:
    """shrink_triangle on [(x, y)] * 3; the result is CCW."""
    tri = _ccw(tri)
    (ax, ay), (bx, by), (cx, cy) = tri
    # side lengths opposite each vertex
    la = math.sqrt((bx - cx) * (bx - cx) + (by - cy) * (by - cy))
    lb = math.sqrt((cx - ax) * (cx - ax) + (cy - ay) * (cy - ay))
    lc = math.sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by))
    perimeter = la + lb + lc
    area = 0.5 * abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))
    if perimeter <= 0.0 or area <= 0.0:
        return None
    r = 2.0 * area / perimeter
    if margin_m >= r:
        return None
    # incentre I = (la a + lb b + lc c) / perimeter; vertices v -> I + (v - I) (r - margin) / r
    ix = (la * ax + lb * bx + lc * cx) / perimeter
    iy = (la * ay + lb * by + lc * cy) / perimeter
    ratio = (r - margin_m) / r
    return [(ix + (x - ix) * ratio, iy + (y - iy) * ratio) for x, y in tri]


def shrink_triangle(tri_xy: np.ndarray, margin_m: float) -> np.ndarray | None:
    """The triangle (3, 2) with every edge moved inward by margin_m, or None when the margin is at
    least the inradius (nothing is left). For a triangle the inset is homothetic about the
    incentre I with ratio (r - margin) / r, r the inradius."""
    tri = _shrink_triangle(_xy_list(tri_xy), margin_m)
    return None if tri is None else np.array(tri)


def _closest_point_in_triangle(px: float, py: float, tri: list) -> tuple[float, float] | None:
    """closest_point_in_triangle on floats and [(x, y)] * 3."""
    tri = _ccw(tri)
    if _edge_distance(px, py, tri) >= 0.0:
        return px, py
    best, best_d = None, math.inf
    for i in range(3):
        (ax, ay), (bx, by) = tri[i], tri[(i + 1) % 3]
        abx, aby = bx - ax, by - ay
        # q = a + s (b - a), s = clip((p - a) . ab / |ab|^2, 0, 1): the nearest point of the edge
        s = ((px - ax) * abx + (py - ay) * aby) / max(abx * abx + aby * aby, 1e-12)
        s = min(max(s, 0.0), 1.0)
        qx, qy = ax + s * abx, ay + s * aby
        d = math.sqrt((px - qx) * (px - qx) + (py - qy) * (py - qy))
        if d < best_d:
            best, best_d = (qx, qy), d
    return best


def closest_point_in_triangle(p_xy: np.ndarray, tri_xy: np.ndarray) -> np.ndarray:
    """The point of the (closed) triangle (3, 2) nearest to p (2,)."""
    px, py = np.asarray(p_xy, dtype=float).reshape(2).tolist()
    q = _closest_point_in_triangle(px, py, _xy_list(tri_xy))
    return None if q is None else np.array(q)
