"""Floor-plane path planning for the motion generator: visibility graph around furniture.

Glossary: ``poly`` a convex counter-clockwise polygon (K, 2) in the floor plane (metres);
an obstacle is a furniture footprint grown by the walker's clearance radius.
"""

from __future__ import annotations

import heapq

import numpy as np

from bench.errors import BenchError
from mjcf_scenes.geometry import polygon_signed_distance


def inflate(poly: np.ndarray, r: float) -> np.ndarray:
    """Convex CCW polygon grown by ``r`` (edges pushed out, mitred corners: conservative)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1, keepdims=True)
    # vertex i joins edge i-1 and edge i
    n_prev = np.roll(n, 1, axis=0)
    bis = n + n_prev
    cos_half = np.sum(n * bis, axis=1) / np.maximum(np.linalg.norm(bis, axis=1), 1e-12)
    bis = bis / np.maximum(np.linalg.norm(bis, axis=1, keepdims=True), 1e-12)
    return poly + bis * (r / np.maximum(cos_half, 0.2))[:, None]


def segment_hits(p: np.ndarray, q: np.ndarray, poly: np.ndarray, eps: float = 1e-7) -> bool:
    """True if the open segment p-q passes through the interior of convex CCW ``poly``."""
    t0, t1 = 0.0, 1.0
    d = q - p
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    for k in range(len(poly)):
        n = np.array([e[k, 1], -e[k, 0]])  # outward normal
        num = float(n @ (a[k] - p))  # inside: n.(x - a) < 0
        den = float(n @ d)
        if abs(den) < 1e-15:
            if num < eps:  # parallel and outside (or on the edge)
                return False
            continue
        t = num / den
        if den < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 >= t1 - eps:
            return False
    return t1 - t0 > eps


def plan_path(start: np.ndarray, goal: np.ndarray, footprints: list[np.ndarray], r: float,
              room: np.ndarray | None, what: str, r_min: float = 0.15) -> np.ndarray:
    """Shortest polyline (N, 2) from start to goal around footprints grown by ``r`` (m).

    A footprint closer than ``r`` to the start or goal (the walker stands beside it) is grown
    only to just below that distance, but at least ``r_min``. BenchError naming ``what`` when
    no path exists.
    """
    obs = []
    for fp in footprints:
        d = float(polygon_signed_distance(np.stack([start, goal]), fp).min())
        ri = min(r, d - 0.02)
        if ri < r_min:
            raise BenchError(f"{what}: {np.round(start, 2).tolist()} or "
                             f"{np.round(goal, 2).tolist()} is {max(d, 0.0):.2f} m from "
                             f"furniture (< {r_min + 0.02:.2f} m)")
        obs.append(inflate(fp, ri))
    nodes = [np.asarray(start, float), np.asarray(goal, float)]
    for o in obs:
        for v in inflate(o, 1e-3):
            if any(polygon_signed_distance(v, o2)[0] < 0 for o2 in obs):
                continue
            if room is not None and polygon_signed_distance(v, room)[0] > 0:
                continue
            nodes.append(v)
    n = len(nodes)

    def free(i: int, j: int) -> bool:
        return not any(segment_hits(nodes[i], nodes[j], o) for o in obs)

    dist = np.full(n, np.inf)
    prev = np.full(n, -1)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = np.zeros(n, bool)
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        for j in range(n):
            if done[j] or j == i:
                continue
            nd = d + float(np.linalg.norm(nodes[j] - nodes[i]))
            if nd < dist[j] and free(i, j):
                dist[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if not np.isfinite(dist[1]):
        raise BenchError(f"{what}: no collision-free path from {np.round(start, 2).tolist()} "
                         f"to {np.round(goal, 2).tolist()}")
    out = [1]
    while out[-1] != 0:
        out.append(int(prev[out[-1]]))
    return np.array([nodes[i] for i in out[::-1]])


def smooth_polyline(points: np.ndarray, corner: float = 0.35, ds: float = 0.005
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Round the corners of a polyline with quadratic Bezier arcs and resample by arc length.

    Each interior corner is replaced by a Bezier from ``corner`` m before it to ``corner`` m
    after it (less on short legs). Returns (xy (N, 2), s (N,) arc length) with spacing ~``ds``.
    """
    pts = [points[0]]
    keep = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - keep[-1]) > 1e-6:
            keep.append(p)
    pts = np.array(keep)
    if len(pts) == 1:
        return pts.copy(), np.zeros(1)
    dense = [pts[0][None]]
    for k in range(1, len(pts) - 1):
        a, c, b = pts[k - 1], pts[k], pts[k + 1]
        ra = min(corner, 0.45 * np.linalg.norm(c - a))
        rb = min(corner, 0.45 * np.linalg.norm(b - c))
        p0 = c + (a - c) / np.linalg.norm(a - c) * ra
        p2 = c + (b - c) / np.linalg.norm(b - c) * rb
        u = np.linspace(0, 1, 60)[:, None]
        dense.append(((1 - u) ** 2) * p0 + 2 * u * (1 - u) * c + u**2 * p2)
    dense.append(pts[-1][None])
    D = np.concatenate(dense)
    seg = np.linalg.norm(np.diff(D, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep_idx = np.concatenate([[True], seg > 1e-9])
    D, s = D[keep_idx], s[keep_idx]
    n = max(2, int(np.ceil(s[-1] / ds)) + 1)
    s_new = np.linspace(0, s[-1], n)
    xy = np.stack([np.interp(s_new, s, D[:, 0]), np.interp(s_new, s, D[:, 1])], axis=1)
    return xy, s_new
