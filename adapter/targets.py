"""Target acquisition (paper Sec. 5): global placement by F_P and key-joint targets by F_O.

Glossary: ``key_pos`` (5, 3) user key-joint positions in the order root, lhand, rhand, lfoot,
rfoot (``KEY_JOINTS``); ``heading`` (2,) unit xy forward direction; ``yaw`` radians about +z.
Mappings are objects with ``map(P (M,3)) -> (M,3)`` and ``jacobian(P (M,3)) -> (M,3,3)``; the
floor map F_P keeps the height of the points it maps (2-D warp of x, y).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numba import njit

from adapter.distances import (
    CompiledObject,
    closest_into,
    compile_geoms,
    objects_sd_into,
    tip_depths_into,
)

_Z = np.array([0.0, 0.0, 1.0])
CULL_MIN_OBJECTS = 8  # below this many objects one batched query beats culling
CULL_TOL_M = 1e-9  # bounds within this of the best distance are queried (rounding)


class PointMap(Protocol):
    """The part of adapter.mapping.space's Mapping interface the adapter uses."""

    def map(self, P: np.ndarray) -> np.ndarray: ...

    def jacobian(self, P: np.ndarray) -> np.ndarray: ...


def forward_axis_local(rest_left_hip: np.ndarray, rest_right_hip: np.ndarray) -> np.ndarray:
    """Pelvis forward axis in the root frame: perpendicular to hip-to-hip and up, at rest.

    With z up, left hip minus right hip crossed with up points forward (left at +y, facing +x).
    """
    h = np.asarray(rest_left_hip, float) - np.asarray(rest_right_hip, float)
    f = np.cross(h, _Z)
    n = float(np.linalg.norm(f))
    if n < 1e-9:
        raise ValueError("hips coincide or are vertical in the rest pose: no forward axis")
    return f / n


def user_heading(R_root: np.ndarray, fwd_local: np.ndarray) -> np.ndarray | None:
    """Unit xy forward direction of the user (Sec. 5.1 d_hat), None if the pelvis faces up/down."""
    d = R_root @ fwd_local
    n = math.hypot(d[0], d[1])
    if n < 1e-6:
        return None
    return np.array([d[0] / n, d[1] / n])


def yaw_between(d: np.ndarray, d_bar: np.ndarray) -> float:
    """Signed angle (rad) rotating xy direction d onto d_bar about +z (Eq. 7 axis and angle)."""
    return math.atan2(d[0] * d_bar[1] - d[1] * d_bar[0], d[0] * d_bar[0] + d[1] * d_bar[1])


def floor_targets(floor: PointMap, key_pos: np.ndarray, heading: np.ndarray, beta: float
                  ) -> tuple[np.ndarray, float]:
    """F_P targets of the key joints (5, 3), heights kept (Eq. 3), and the avatar yaw (Eqs. 4-7).

    One call of F_P maps the five key joints and the reference point r = p0 + beta d_hat.
    """
    pts = np.empty((6, 3))
    pts[:5] = key_pos
    pts[5, :2] = key_pos[0, :2] + beta * heading
    pts[5, 2] = key_pos[0, 2]
    mapped = np.asarray(floor.map(pts), dtype=float)
    targets = mapped[:5].copy()
    targets[:, 2] = key_pos[:, 2]  # Sec. 5.1: the user's height is kept
    if beta <= 0:
        return targets, 0.0
    d_bar = mapped[5, :2] - mapped[0, :2]
    if math.hypot(d_bar[0], d_bar[1]) < 1e-9:
        return targets, 0.0
    return targets, yaw_between(heading, d_bar)


def signed_distances(objects: list[Any], P: np.ndarray) -> np.ndarray:
    """Signed distances (M, n_objects) of points P (M, 3) to each object (negative inside)."""
    out = np.empty((P.shape[0], len(objects)))
    for k, obj in enumerate(objects):
        out[:, k] = obj.signed_distance(P)
    return out


class SceneDistances:
    """Signed distances (M, n) of points to a scene's objects ``names``, in that order.

    When every object is made of primitive geoms, the queries run in the compiled kernels of
    ``adapter.distances`` and ``objects`` are their fast views (``CompiledObject``, the same
    interface and attributes); otherwise the scene's one-call ``signed_distance`` (all objects
    at once) when its object order is ``names``, else one call per object. ``aabbs`` (n, 2, 3)
    are the objects' world bounds, ``tops`` (n,) their top heights (m) and ``floor_z`` the
    scene's floor height (m).
    """

    def __init__(self, scene: Any, names: tuple[str, ...]) -> None:
        sources = [scene.objects[n] for n in names]
        self.tops = np.array([o.top_z for o in sources], dtype=float)
        self.floor_z = float(getattr(scene, "floor_z", 0.0))
        self._whole = (tuple(getattr(scene, "object_names", ())) == tuple(names)
                       and hasattr(scene, "signed_distance") and len(names) > 0)
        self._scene = scene
        unbounded = np.array([[-np.inf] * 3, [np.inf] * 3])
        self.aabbs = np.array([np.asarray(getattr(o, "aabb", unbounded), float)
                               for o in sources]).reshape(-1, 2, 3)
        geoms = compile_geoms(sources) if sources else None
        #: the compiled geoms (``adapter.distances.CompiledGeoms`` as a tuple) or None
        self.geoms: tuple | None = None if geoms is None else tuple(geoms)
        self.objects: list[Any] = (sources if geoms is None else
                                   [CompiledObject(o, geoms, k) for k, o in enumerate(sources)])
        self._all = np.arange(len(sources), dtype=np.int64)

    def warm_up(self) -> None:
        """Load (or compile) every kernel of the compiled path now, not in a stream's first frame
        (one query of one point each; nothing is kept)."""
        if self.geoms is None:
            return
        p = np.zeros((1, 3))
        self(p)
        self.closest(p)
        self.objects[0].forward_normals(p, self.objects[0].signed_distance(p), 1e-5)
        tip_depths_into(p, self.geoms, self.aabbs, self.tops, self.floor_z, np.empty(1))

    def __call__(self, P: np.ndarray) -> np.ndarray:
        if self.geoms is not None:
            P = np.ascontiguousarray(P, dtype=float).reshape(-1, 3)
            out = np.empty((P.shape[0], len(self.objects)))
            objects_sd_into(P, self.geoms, self._all, out)
            return out
        if self._whole:
            return np.asarray(self._scene.signed_distance(P), dtype=float)
        return signed_distances(self.objects, P)

    def lower_bounds(self, P: np.ndarray) -> np.ndarray:
        """Lower bounds (n,) of each object's least signed distance over the points P (M, 3).

        The distance between the points' bounding box and the object's (the object lies
        inside its box, the points inside theirs), -inf where the boxes touch (a point may be
        inside the object). One (n, 3) computation, whatever the number of points.
        """
        gap = np.maximum(np.maximum(self.aabbs[:, 0] - P.max(axis=0), P.min(axis=0)
                                    - self.aabbs[:, 1]), 0.0)
        d = np.sqrt(np.einsum("na,na->n", gap, gap))
        return np.where(np.all(gap == 0.0, axis=1), -np.inf, d)

    def closest(self, P: np.ndarray) -> tuple[int, np.ndarray]:
        """The object closest to points P (M, 3) (least signed distance over the points, the
        first such object on a tie, as ``closest_object``) and its signed distances (M,).

        Objects whose bounds are farther from every point than the best signed distance of a
        nearer object are never queried (beyond the paper: cost independent of far clutter).
        """
        if self.geoms is not None:
            P = np.ascontiguousarray(P, dtype=float)
            sd = np.empty(P.shape[0])
            return int(closest_into(P, self.geoms, self.aabbs, CULL_TOL_M, sd)), sd
        n = len(self.objects)
        if n <= CULL_MIN_OBJECTS:
            sd = self(P)
            c = closest_object(sd)
            return c, sd[:, c]
        bound = self.lower_bounds(P)
        first = int(np.argmin(bound))
        best = float(np.min(np.asarray(self.objects[first].signed_distance(P), float)))
        live = np.nonzero(bound <= best + CULL_TOL_M)[0]
        sd = signed_distances([self.objects[k] for k in live], P)
        k = closest_object(sd)
        return int(live[k]), sd[:, k]


def closest_object(sd: np.ndarray) -> int:
    """Index of the object closest to the body: smallest signed distance over all body points."""
    return int(np.argmin(np.min(sd, axis=0)))


def surface_normals(obj: Any, P: np.ndarray, d: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """Unit outward normals (M, 3) of obj's signed distance field at P (forward differences).

    ``obj.forward_normals`` (a compiled object of ``adapter.distances``) does the same in one
    call, when the object has it.
    """
    fast = getattr(obj, "forward_normals", None)
    if fast is not None:
        return fast(P, d, h)
    M = P.shape[0]
    Q = np.repeat(P, 3, axis=0)
    Q[np.arange(3 * M), np.tile(np.arange(3), M)] += h
    g = (np.asarray(obj.signed_distance(Q), float).reshape(M, 3) - d[:, None]) / h
    n = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(n > 1e-9, g / np.where(n > 1e-9, n, 1.0), _Z)


def clearance_targets(obj: Any, fmap: PointMap, P: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Targets that keep the user's clearance d to object obj (beyond the paper, NOTES.md Sec. 4).

    The closest surface point s = P - d n is mapped by F_O and offset by d along the mapped
    normal n_bar = J^-T n / |J^-T n| (normals transform by the inverse transpose).
    """
    n = surface_normals(obj, P, d)
    s = P - d[:, None] * n
    out = np.empty(s.shape)
    offset_along_mapped_normals(np.ascontiguousarray(fmap.map(s), dtype=float),
                                 np.ascontiguousarray(fmap.jacobian(s), dtype=float), n,
                                 np.ascontiguousarray(d, dtype=float), out)
    return out


@njit(cache=True)
def offset_along_mapped_normals(Fs, Jf, n, d, out):
    """out_k = Fs_k + d_k J_k^-T n_k / |J_k^-T n_k| (Fs (K, 3), Jf (K, 3, 3), n (K, 3), d (K,)).

    J^-T = cof(J) / det J (the cofactor matrix), and the normalisation keeps only the sign of
    det J; a singular J (a folded map) keeps the unmapped normal n.
    """
    for k in range(Fs.shape[0]):
        J = Jf[k]
        c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
        c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
        c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
        c10 = J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]
        c11 = J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
        c12 = J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]
        c20 = J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]
        c21 = J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]
        c22 = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        det = J[0, 0] * c00 + J[0, 1] * c01 + J[0, 2] * c02
        n0, n1, n2 = n[k, 0], n[k, 1], n[k, 2]
        if det != 0.0:
            x0 = (c00 * n0 + c01 * n1 + c02 * n2) / det
            x1 = (c10 * n0 + c11 * n1 + c12 * n2) / det
            x2 = (c20 * n0 + c21 * n1 + c22 * n2) / det
        else:
            x0, x1, x2 = n0, n1, n2
        s = max(np.sqrt(x0 * x0 + x1 * x1 + x2 * x2), 1e-12)
        out[k, 0] = Fs[k, 0] + d[k] * (x0 / s)
        out[k, 1] = Fs[k, 1] + d[k] * (x1 / s)
        out[k, 2] = Fs[k, 2] + d[k] * (x2 / s)


def object_targets(fmap: PointMap, obj: Any, key_pos: np.ndarray, omega: np.ndarray,
                   d_key: np.ndarray, contact_clearance: bool) -> np.ndarray:
    """F_O targets (5, 3) of the key joints for the closest object (Sec. 5.2, Eq. 8).

    With ``contact_clearance`` (beyond the paper) each joint with omega > 0 moves toward its
    clearance target (``clearance_targets``) by its importance: near the surface the user's
    clearance d_key (5,) m is kept rather than scaled by the map.
    """
    targets = np.asarray(fmap.map(key_pos), dtype=float)
    if contact_clearance and np.any(omega > 0):
        live = omega > 0
        tc = clearance_targets(obj, fmap, key_pos[live], d_key[live])
        targets[live] += omega[live, None] * (tc - targets[live])
    return targets
