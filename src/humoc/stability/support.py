"""Base of support and margin of stability (thesis §4.1, eq. 4.23), numpy only.

The base of support (BoS) is the convex hull of the ground contact points in contact (§4.1).
Polygons are (k, 2) arrays of x, y vertices [m] in counter-clockwise order.
"""

from __future__ import annotations

import numpy as np


def convex_hull(points) -> np.ndarray:
    """Convex hull of ground points, counter-clockwise, as (k, 2) [m] (monotone chain).

    Points are projected on the ground (only x, y are used); NaN points are dropped. Fewer than
    three distinct points give a degenerate hull (a segment or a point).
    """
    xy = np.asarray(points, dtype=float).reshape(-1, np.shape(points)[-1])[:, :2]
    xy = xy[np.isfinite(xy).all(axis=1)]
    unique = sorted({(float(x), float(y)) for x, y in xy})
    if len(unique) <= 2:
        return np.array(unique, dtype=float).reshape(-1, 2)

    def turn(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in unique:
        while len(lower) >= 2 and turn(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(unique):
        while len(upper) >= 2 and turn(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _distance_to_segment(point, a, b) -> float:
    ab = b - a
    length2 = ab @ ab
    s = 0.0 if length2 == 0 else float(np.clip((point - a) @ ab / length2, 0.0, 1.0))
    return float(np.linalg.norm(point - (a + s * ab)))


def contains(polygon, point) -> bool:
    """Whether a ground point lies in a convex counter-clockwise polygon (border included)."""
    polygon = np.asarray(polygon, dtype=float)
    p = np.asarray(point, dtype=float)[:2]
    if len(polygon) < 3:
        return False
    edges = np.roll(polygon, -1, axis=0) - polygon
    offsets = p - polygon
    return bool(np.all(edges[:, 0] * offsets[:, 1] - edges[:, 1] * offsets[:, 0] >= -1e-12))


def margin_of_stability(point, direction, polygon) -> float:
    """Margin of stability b, eq. (4.23) [m]: from the xCoM to the BoS border along its travel.

    ``b = |r_cop,max - r_xcom|`` where ``r_cop,max`` is where the ray from the extrapolated COM
    ``point`` along ``direction`` (its direction of travel, e.g. the COM velocity) leaves the
    base of support ``polygon``. Positive inside the BoS; outside it the margin is minus the
    distance from the point to the polygon (stability is lost). NaN for a degenerate polygon
    or a NaN point.
    """
    polygon = np.asarray(polygon, dtype=float)
    p = np.asarray(point, dtype=float)[:2]
    d = np.asarray(direction, dtype=float)[:2]
    if len(polygon) < 3 or not np.isfinite(p).all():
        return float("nan")
    following = np.roll(polygon, -1, axis=0)
    if not contains(polygon, p):
        return -min(_distance_to_segment(p, a, b) for a, b in zip(polygon, following, strict=True))
    norm = np.linalg.norm(d)
    if not np.isfinite(norm) or norm == 0:
        return min(_distance_to_segment(p, a, b) for a, b in zip(polygon, following, strict=True))
    d = d / norm
    edges = following - polygon
    outward = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # right normal of a CCW edge
    approach = outward @ d
    slack = np.einsum("ij,ij->i", outward, polygon - p)
    leaving = approach > 1e-15
    return float(np.min(slack[leaving] / approach[leaving]))
