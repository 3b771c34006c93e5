"""Planar polygon toolkit: the one home for inside tests and distances to room and footprint
polygons (floor plane, metres). Pure numpy, no MuJoCo, so the adapter, the metrics and the bench
share it.

Glossary: ``xy`` points (M, 2) in metres; ``poly`` a simple polygon (K, 2), corners in order,
either winding, not closed (the last corner joins the first). Every function takes the points
first and the polygon second. Signed distances are negative inside.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["points_in_polygon", "polygon_area", "polygon_centroid", "polygon_signed_distance",
           "segment_distance"]


def _as_xy(a: npt.ArrayLike) -> np.ndarray:
    return np.atleast_2d(np.asarray(a, dtype=float))[:, :2]


def _edge_distance(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (M,) of each point to the nearest edge of ``poly`` (the boundary)."""
    a = poly
    e = np.roll(poly, -1, axis=0) - a  # (K, 2) edges
    rel = xy[:, None, :] - a[None]  # (M, K, 2)
    t = np.clip((rel * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-300), 0.0, 1.0)
    return np.sqrt(((rel - t[..., None] * e) ** 2).sum(-1)).min(axis=1)


def points_in_polygon(xy: npt.ArrayLike, poly: npt.ArrayLike, tol: float = 0.0) -> np.ndarray:
    """Boolean (M,): points strictly inside ``poly`` by the even-odd (ray casting) rule, or within
    ``tol`` metres of its boundary when ``tol > 0``."""
    p = _as_xy(xy)
    a = _as_xy(poly)
    b = np.roll(a, -1, axis=0)
    x, y = p[:, 0:1], p[:, 1:2]
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    dy = np.where(b[:, 1] == a[:, 1], 1e-300, b[:, 1] - a[:, 1])
    xint = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / dy
    inside = np.count_nonzero(crosses & (x < xint), axis=1) % 2 == 1
    if tol > 0:
        inside |= _edge_distance(p, a) <= tol
    return inside


def polygon_signed_distance(xy: npt.ArrayLike, poly: npt.ArrayLike) -> np.ndarray:
    """Signed distance (M,) in metres from each point to the boundary of ``poly``: negative
    inside, positive outside, exact for any simple polygon (convex or not)."""
    p = _as_xy(xy)
    a = _as_xy(poly)
    d = _edge_distance(p, a)
    return np.where(points_in_polygon(p, a), -d, d)


def segment_distance(xy: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike) -> np.ndarray:
    """Distance (M,) in metres from each point to the segment a-b (any dimension)."""
    p = np.atleast_2d(np.asarray(xy, dtype=float))
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def polygon_area(poly: npt.ArrayLike) -> float:
    """Signed area (m^2) by the shoelace formula: positive for counter-clockwise corners."""
    a = _as_xy(poly)
    x, y = a[:, 0], a[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_centroid(poly: npt.ArrayLike) -> np.ndarray:
    """Area centroid (2,) of a simple polygon; the corner mean if it is degenerate (area ~ 0)."""
    a = _as_xy(poly)
    x, y = a[:, 0], a[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return a.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)
