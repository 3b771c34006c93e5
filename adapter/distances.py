"""Signed distances of the furniture's primitive geoms, compiled for the per-frame path (numba).

The reference is ``mjcf_scenes.scene`` (``_primitive_sd`` over a ``GeomSet``, numpy): the same
formulas, written as scalar loops so that a query of a dozen points costs microseconds instead of
the ~30 numpy calls of the batched version, and so that objects can be skipped per point. Only
boxes, spheres, capsules and cylinders compile; an object with a mesh geom (or any object that
is not made of ``Geom``-like parts) keeps its own ``signed_distance`` (``compile_geoms`` returns
None and the caller stays on the numpy path).

Glossary: ``P`` query points (M, 3) world, m; the compiled geoms ``G`` = (kind (g,) int64
(``KIND_CODES``), rot (g, 3, 3) columns = local axes, off (g, 3) = pos @ rot, size (g, 3) MuJoCo
sizes, start (n + 1,) int64: the geoms of object k are start[k]:start[k + 1]); ``aabbs`` (n, 2, 3)
object bounds; ``sd`` signed distance, m, negative inside.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

__all__ = ["KIND_CODES", "CompiledGeoms", "CompiledObject", "compile_geoms", "closest_into",
           "forward_normals_into", "objects_sd_into", "tip_depths_into"]

KIND_CODES = {"box": 0, "sphere": 1, "capsule": 2, "cylinder": 3}


class CompiledGeoms(NamedTuple):
    """The primitive geoms of n objects, stacked object by object (see the module glossary)."""

    kind: np.ndarray
    rot: np.ndarray
    off: np.ndarray
    size: np.ndarray
    start: np.ndarray


def compile_geoms(objects: list[Any]) -> CompiledGeoms | None:
    """Stack the geoms of ``objects`` for the kernels; None if any object has a geom that does not
    compile (a mesh) or no ``geoms`` of its own (an object known only by its signed distance)."""
    kind, rot, off, size, start = [], [], [], [], [0]
    for obj in objects:
        geoms = getattr(obj, "geoms", None)
        if not geoms:
            return None
        for g in geoms:
            if getattr(g, "kind", None) not in KIND_CODES:
                return None
            R = np.asarray(g.rot, dtype=float)
            kind.append(KIND_CODES[g.kind])
            rot.append(R)
            off.append(np.asarray(g.pos, dtype=float) @ R)
            size.append(np.asarray(g.size, dtype=float))
        start.append(len(kind))
    return CompiledGeoms(np.array(kind, dtype=np.int64), np.array(rot, dtype=float).reshape(-1, 3, 3),
                         np.array(off, dtype=float).reshape(-1, 3),
                         np.array(size, dtype=float).reshape(-1, 3), np.array(start, dtype=np.int64))


@njit(cache=True, inline="always")
def _geom_sd(kind, rot, off, size, g, p0, p1, p2):
    """Signed distance (m) of point (p0, p1, p2) to geom g (``_primitive_sd`` of one point)."""
    q0 = p0 * rot[g, 0, 0] + p1 * rot[g, 1, 0] + p2 * rot[g, 2, 0] - off[g, 0]
    q1 = p0 * rot[g, 0, 1] + p1 * rot[g, 1, 1] + p2 * rot[g, 2, 1] - off[g, 1]
    q2 = p0 * rot[g, 0, 2] + p1 * rot[g, 1, 2] + p2 * rot[g, 2, 2] - off[g, 2]
    k = kind[g]
    if k == 0:  # box
        d0, d1, d2 = abs(q0) - size[g, 0], abs(q1) - size[g, 1], abs(q2) - size[g, 2]
        e0, e1, e2 = max(d0, 0.0), max(d1, 0.0), max(d2, 0.0)
        return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) + min(max(d0, max(d1, d2)), 0.0)
    if k == 1:  # sphere
        return np.sqrt(q0 * q0 + q1 * q1 + q2 * q2) - size[g, 0]
    if k == 2:  # capsule: segment along local z
        z = min(max(q2, -size[g, 1]), size[g, 1])
        return np.sqrt(q0 * q0 + q1 * q1 + (q2 - z) ** 2) - size[g, 0]
    dr = np.sqrt(q0 * q0 + q1 * q1) - size[g, 0]  # cylinder: 2-D box in (radial, |z|)
    dz = abs(q2) - size[g, 1]
    er, ez = max(dr, 0.0), max(dz, 0.0)
    return np.sqrt(er * er + ez * ez) + min(max(dr, dz), 0.0)


@njit(cache=True, inline="always")
def _object_sd(G, k, p0, p1, p2):
    """Signed distance of a point to object k: the least over its geoms."""
    kind, rot, off, size, start = G
    best = np.inf
    for g in range(start[k], start[k + 1]):
        d = _geom_sd(kind, rot, off, size, g, p0, p1, p2)
        if d < best:
            best = d
    return best


@njit(cache=True)
def objects_sd_into(P, G, ks, out):
    """out[:, i] = signed distances (M,) of points P (M, 3) to object ks[i] (out (M, len(ks)))."""
    for i in range(ks.shape[0]):
        for m in range(P.shape[0]):
            out[m, i] = _object_sd(G, ks[i], P[m, 0], P[m, 1], P[m, 2])


@njit(cache=True)
def closest_into(P, G, aabbs, tol, out):
    """Index of the object with the least signed distance over points P (M, 3), the first on a tie
    (``adapter.targets.closest_object``); its distances (M,) into ``out``.

    Objects whose bounds are farther from the points' bounding box than the best distance of the
    object with the nearest bounds (+ ``tol``) are never evaluated: they cannot be closer, since
    an object lies inside its box (``SceneDistances.lower_bounds``, the same bound).
    """
    n = aabbs.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = np.inf
        hi[a] = -np.inf
        for m in range(P.shape[0]):
            lo[a] = min(lo[a], P[m, a])
            hi[a] = max(hi[a], P[m, a])
    bound = np.empty(n)
    first = 0
    for k in range(n):
        s = 0.0
        touch = True
        for a in range(3):
            gap = max(max(aabbs[k, 0, a] - hi[a], lo[a] - aabbs[k, 1, a]), 0.0)
            if gap != 0.0:
                touch = False
            s += gap * gap
        bound[k] = -np.inf if touch else np.sqrt(s)
        if bound[k] < bound[first]:
            first = k
    best = np.inf
    for m in range(P.shape[0]):
        best = min(best, _object_sd(G, first, P[m, 0], P[m, 1], P[m, 2]))
    c = -1
    c_min = np.inf
    for k in range(n):
        if bound[k] > best + tol:
            continue
        k_min = np.inf
        for m in range(P.shape[0]):
            k_min = min(k_min, _object_sd(G, k, P[m, 0], P[m, 1], P[m, 2]))
        if c < 0 or k_min < c_min:
            c, c_min = k, k_min
    for m in range(P.shape[0]):
        out[m] = _object_sd(G, c, P[m, 0], P[m, 1], P[m, 2])
    return c


@njit(cache=True)
def forward_normals_into(P, d, G, k, h, out):
    """Unit outward normals (M, 3) of object k's signed distance at P (M, 3) by forward
    differences of step h (m) from its distances d (M,) (``adapter.targets.surface_normals``);
    +z where the gradient vanishes."""
    for m in range(P.shape[0]):
        g0 = (_object_sd(G, k, P[m, 0] + h, P[m, 1], P[m, 2]) - d[m]) / h
        g1 = (_object_sd(G, k, P[m, 0], P[m, 1] + h, P[m, 2]) - d[m]) / h
        g2 = (_object_sd(G, k, P[m, 0], P[m, 1], P[m, 2] + h) - d[m]) / h
        nrm = np.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        if nrm > 1e-9:
            out[m, 0], out[m, 1], out[m, 2] = g0 / nrm, g1 / nrm, g2 / nrm
        else:
            out[m, 0], out[m, 1], out[m, 2] = 0.0, 0.0, 1.0


@njit(cache=True)
def tip_depths_into(tips, G, aabbs, tops, floor_z, out):
    """Penetration depth (M,) of tips (M, 3), m (``adapter.refine.tip_depths``): the floor depth,
    or inside an object min(top - z, -sd) if larger; objects whose box does not hold the tip are
    skipped (a tip inside an object is inside its box)."""
    for m in range(tips.shape[0]):
        p0, p1, p2 = tips[m, 0], tips[m, 1], tips[m, 2]
        depth = floor_z - p2
        for k in range(aabbs.shape[0]):
            if (p0 < aabbs[k, 0, 0] or p0 > aabbs[k, 1, 0] or p1 < aabbs[k, 0, 1]
                    or p1 > aabbs[k, 1, 1] or p2 < aabbs[k, 0, 2] or p2 > aabbs[k, 1, 2]):
                continue
            sd = _object_sd(G, k, p0, p1, p2)
            if sd < 0.0:
                depth = max(depth, min(tops[k] - p2, -sd))
        out[m] = depth


class CompiledObject:
    """One object of a ``CompiledGeoms`` with the ``signed_distance`` interface of the object it
    stands for (every other attribute is that object's): the adapter's fast view of it."""

    def __init__(self, source: Any, geoms: CompiledGeoms, k: int) -> None:
        self.source = source
        self._G = tuple(geoms)
        self._k = np.array([k], dtype=np.int64)
        self.index = k

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["source"], name)

    def signed_distance(self, P: np.ndarray) -> np.ndarray:
        """Signed distances (M,) of world points (M, 3) (or one point (3,)) to the object, m."""
        P = np.ascontiguousarray(P, dtype=float).reshape(-1, 3)
        out = np.empty((P.shape[0], 1))
        objects_sd_into(P, self._G, self._k, out)
        return out[:, 0]

    def forward_normals(self, P: np.ndarray, d: np.ndarray, h: float) -> np.ndarray:
        """Unit outward normals (M, 3) at P (M, 3) from the distances d (M,) there (step h, m)."""
        P = np.ascontiguousarray(P, dtype=float)
        out = np.empty((P.shape[0], 3))
        forward_normals_into(P, np.ascontiguousarray(d, dtype=float), self._G, self.index, h, out)
        return out
