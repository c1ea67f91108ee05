"""Support-polygon margins of a ZMP (the fall criterion and the ZMP-margin metric of a walk).

Pure geometry on the feet's contact corners in the world xy plane (convex hull of the corners of
the feet in contact); exact and vectorised, no hull construction.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["hull_margins", "polygon_margin", "polygon_margins", "rectangle_margins"]

_PAIRS = {k: np.triu_indices(k, 1) for k in (2, 3, 4, 8)}


def polygon_margins(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Signed distances [m] of ``queries`` (m, 2) to the boundary of the convex hull of ``points``.

    Positive inside (distance to the nearest edge), negative outside (minus the distance to the
    hull), ``-inf`` for no points. With the support function h(u) = max_s u·s of the points, the
    margin is min over unit u of h(u) - u·q: inside, the minimum is at an outward edge normal of
    the hull, and every hull edge joins two of the points, so the normals of all point pairs
    contain it (other directions give larger values); outside, it is at the direction from the
    nearest hull point to q, an edge normal or a vertex-to-q direction, which are added for the
    queries found outside. Exact, vectorised, no hull construction.
    """
    pts = np.asarray(points, dtype=float)
    q = np.asarray(queries, dtype=float).reshape(-1, 2)
    k = pts.shape[0]
    if k == 0:
        return np.full(q.shape[0], -math.inf)
    if k == 1:
        return -np.sqrt(((q - pts[0]) ** 2).sum(axis=1))
    i, j = _PAIRS[k] if k in _PAIRS else np.triu_indices(k, 1)
    e = pts[j] - pts[i]
    n = np.empty((2 * e.shape[0], 2))
    n[: e.shape[0], 0] = e[:, 1]
    n[: e.shape[0], 1] = -e[:, 0]
    n[: e.shape[0]] /= np.maximum(np.sqrt((e * e).sum(axis=1)), 1e-15)[:, None]
    n[e.shape[0] :] = -n[: e.shape[0]]
    h = (pts @ n.T).max(axis=0)
    out = (h[:, None] - n @ q.T).min(axis=0)
    for r in np.flatnonzero(out < 0.0):
        rel = q[r] - pts
        dist = np.sqrt((rel * rel).sum(axis=1))
        far = dist > 1e-15
        if not far.all():  # q is one of the points: on the boundary
            out[r] = 0.0
            continue
        u = rel / dist[:, None]
        out[r] = min(out[r], float(((pts @ u.T).max(axis=0) - u @ q[r]).min()))
    return out


def _half_hull(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """One chain of Andrew's monotone chain over sorted points (lower for ascending, upper for
    descending), counter-clockwise; the turn test (a - o) x (b - o) <= 0 is inlined (this runs
    every double-support tick)."""
    chain: list[tuple[float, float]] = []
    for pt in pts:
        bx, by = pt
        while len(chain) >= 2:
            (ox, oy), (ax, ay) = chain[-2], chain[-1]
            if (ax - ox) * (by - oy) - (ay - oy) * (bx - ox) <= 0.0:
                chain.pop()
            else:
                break
        chain.append(pt)
    return chain


def hull_margins(points: list[tuple[float, float]], queries: list[tuple[float, float]]) -> list[float]:
    """:func:`polygon_margins` in plain floats through the hull itself (the per-tick form for the
    double support's 8 corners, where the pairwise form costs 56 normals).

    The convex hull by Andrew's monotone chain (counter-clockwise, collinear points dropped);
    inside, the margin is the smallest distance to an edge line, outside minus the distance to the
    nearest edge segment. Fewer than 3 hull vertices (degenerate points) go to
    :func:`polygon_margins`.
    """
    pts = sorted(set(points))
    hull = _half_hull(pts)[:-1] + _half_hull(pts[::-1])[:-1]
    if len(hull) < 3:
        return polygon_margins(np.array(points, dtype=float), np.array(queries, dtype=float)).tolist()
    edges = []
    for i, (ax, ay) in enumerate(hull):
        bx, by = hull[i + 1 - len(hull)]
        ex, ey = bx - ax, by - ay
        edges.append((ax, ay, ex, ey, math.hypot(ex, ey), ex * ex + ey * ey))
    out = []
    for qx, qy in queries:
        if qx != qx or qy != qy:  # NaN query: NaN margin, as the pairwise form gives
            out.append(math.nan)
            continue
        inside = math.inf
        for ax, ay, ex, ey, length, _ in edges:
            # signed distance to the edge line, positive on the hull's (left) side
            d = (ex * (qy - ay) - ey * (qx - ax)) / length
            if d < inside:
                inside = d
        if inside >= 0.0:
            out.append(inside)
            continue
        best = math.inf
        for ax, ay, ex, ey, _, e2 in edges:
            rx, ry = qx - ax, qy - ay
            u = min(max((rx * ex + ry * ey) / e2, 0.0), 1.0)
            dist = math.hypot(rx - u * ex, ry - u * ey)
            if dist < best:
                best = dist
        out.append(-best)
    return out


def rectangle_margins(corners: np.ndarray | list, queries: np.ndarray | list) -> list[float]:
    """:func:`polygon_margins` for a rectangle given by its corners (4, 2) in the order
    (+x, +y), (-x, +y), (-x, -y), (+x, -y) of its own axes (the single-support foot box).

    In the rectangle's frame, inside: min(a - |u|, b - |v|); outside: minus the distance
    hypot(max(|u| - a, 0), max(|v| - b, 0)). Plain floats: the common case of every tick
    (``corners`` and ``queries`` may also be nested lists of floats).
    """
    if isinstance(corners, np.ndarray):
        corners = corners.tolist()
    if isinstance(queries, np.ndarray):
        queries = queries.tolist()
    (x0, y0), (x1, y1), (x2, y2), _ = corners
    ax, ay = x0 - x1, y0 - y1  # 2a along the box x axis
    bx, by = x1 - x2, y1 - y2  # 2b along the box y axis
    la, lb = math.hypot(ax, ay), math.hypot(bx, by)
    ax, ay, bx, by = ax / la, ay / la, bx / lb, by / lb
    cx, cy = 0.5 * (x0 + x2), 0.5 * (y0 + y2)
    a, b = 0.5 * la, 0.5 * lb
    out = []
    for qx, qy in queries:
        u = abs(ax * (qx - cx) + ay * (qy - cy)) - a
        v = abs(bx * (qx - cx) + by * (qy - cy)) - b
        if u <= 0.0 and v <= 0.0:
            out.append(-max(u, v))
        else:
            out.append(-math.hypot(max(u, 0.0), max(v, 0.0)))
    return out


def polygon_margin(points: np.ndarray, p: np.ndarray) -> float:
    """:func:`polygon_margins` of one point ``p`` (2,) [m]."""
    return float(polygon_margins(points, np.asarray(p, dtype=float).reshape(1, 2))[0])


def support_margins(
    corners: tuple[list[tuple[float, float]], list[tuple[float, float]]],
    contact: tuple[bool, bool],
    queries: list[list[float]] | list[tuple[float, float]],
) -> list[float]:
    """Signed distances [m] of ``queries`` (points xy) to the support polygon of the feet in
    contact: the convex hull of both feet's corners (world xy, 4 x 2 each, in the order of
    :func:`rectangle_margins`) in double support, one foot's rectangle in single support, and
    -inf for every query with no foot in contact (the ZMP is undefined)."""
    left, right = contact
    if left and right:
        return hull_margins(list(corners[0]) + list(corners[1]), list(queries))
    if left or right:
        return rectangle_margins(corners[0] if left else corners[1], queries)
    return [-math.inf] * len(queries)
