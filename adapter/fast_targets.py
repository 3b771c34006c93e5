"""Sections 5-6 of one frame in one compiled call: closest object, importance, F_P and F_O targets.

The same computation as the adapter's Python path (``SceneDistances.closest``,
``adapter.importance.importance``, ``targets.user_heading``, ``targets.floor_targets``,
``targets.object_targets`` with contact clearance), fused into one numba kernel so that a frame
pays one dispatch instead of ~90 small numpy calls (beyond the paper: speed only, the results are
those of the Python path up to float rounding). It applies when the local scene's geoms compile
(``adapter.distances``) and every map is a ``TPSMap``, ``AffineMap`` or ``IdentityMap`` (each is
a TPS with N >= 0 control points: f(p) = sum_i w_i phi(|p - s_i|) + p A + a0); with any other
map or object the adapter keeps the Python path.

Glossary: ``key`` (5,) key joints and ``body`` (11,) body points (indices into the user's joint
positions ``pos`` (J, 3)); ``omega`` (5,), ``d_key`` (5,) m, ``targets_P`` / ``targets_O`` (5, 3)
as in ``adapter.adapter``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from adapter.distances import closest_into, forward_normals_into
from adapter.mapping.tps import AffineMap, IdentityMap, TPSMap, tps_jacobian_into, tps_map_into
from adapter.targets import CULL_TOL_M, SceneDistances, offset_along_mapped_normals

__all__ = ["FALLOFF_CODES", "FastTargets", "TargetsOut", "importance_one", "map_params"]

FALLOFF_CODES = {"cosine": 0, "linear": 1, "smoothstep": 2, "inverse": 3}
NORMAL_STEP_M = 1e-5  # forward-difference step of the surface normals (targets.surface_normals)


def map_params(m: Any, dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool] | None:
    """A map as TPS parameters (S (N, d), W (N, d), A (d, d), a0 (d,), kernel is r), or None.

    TPSMap as fitted; AffineMap with N = 0; IdentityMap as A = I, a0 = 0. Only these exact
    classes (a subclass may evaluate differently).
    """
    if getattr(m, "dim", None) != dim:
        return None
    if type(m) is TPSMap:
        return m.source, m.weights, m.linear, m.offset, m.kernel == "r"
    if type(m) is AffineMap:
        return np.zeros((0, dim)), np.zeros((0, dim)), m.linear, m.offset, False
    if type(m) is IdentityMap:
        return np.zeros((0, dim)), np.zeros((0, dim)), np.eye(dim), np.zeros(dim), False
    return None


class TargetsOut(NamedTuple):
    """What the targets stage hands on: closest object c (None without objects), omega (5,),
    d_key (5,) m, heading (2,) (None when the pelvis faced up or down), targets_P / targets_O
    (5, 3) m and the avatar yaw (rad)."""

    c: int | None
    omega: np.ndarray
    d_key: np.ndarray
    heading: np.ndarray | None
    targets_P: np.ndarray
    yaw: float
    targets_O: np.ndarray


class FastTargets:
    """The compiled targets stage of one adapter (built once; ``None`` from ``build`` when the
    scene or a map does not compile)."""

    def __init__(self, local: SceneDistances, floor: tuple, objects: list[tuple], key: np.ndarray,
                 body: np.ndarray, fwd_local: np.ndarray, deltas: np.ndarray, falloff: str,
                 beta: float, contact_clearance: bool) -> None:
        self.local = local
        self.floor = tuple(np.ascontiguousarray(a, dtype=float) if isinstance(a, np.ndarray)
                           else a for a in floor)
        start = np.cumsum([0] + [len(p[0]) for p in objects]).astype(np.int64)
        self.objects = (np.ascontiguousarray(np.concatenate([p[0] for p in objects]).reshape(-1, 3)),
                        np.ascontiguousarray(np.concatenate([p[1] for p in objects]).reshape(-1, 3)),
                        np.ascontiguousarray(np.array([p[2] for p in objects], float).reshape(-1, 3, 3)),
                        np.ascontiguousarray(np.array([p[3] for p in objects], float).reshape(-1, 3)),
                        np.array([p[4] for p in objects], dtype=np.bool_), start)
        self.key, self.body = key, body
        self.fwd_local = np.ascontiguousarray(fwd_local, dtype=float)
        self.deltas = np.ascontiguousarray(deltas, dtype=float)
        self.falloff = FALLOFF_CODES[falloff]
        self.beta, self.contact_clearance = float(beta), bool(contact_clearance)
        self._misc = np.empty(5)

    @classmethod
    def build(cls, local: SceneDistances, mapping: Any, names: tuple[str, ...], key: np.ndarray,
              body: np.ndarray, fwd_local: np.ndarray, deltas: np.ndarray, cfg: Any
              ) -> FastTargets | None:
        """The compiled stage if the local scene's geoms and every map compile, else None."""
        if local.geoms is None or not names or cfg.falloff not in FALLOFF_CODES:
            return None
        floor = map_params(mapping.floor, 2)
        objects = [map_params(mapping.objects.get(n), 3) for n in names]
        if floor is None or any(p is None for p in objects):
            return None
        return cls(local, floor, objects, key, body, fwd_local, deltas, cfg.falloff, cfg.beta,
                   cfg.contact_clearance)

    def __call__(self, pos: np.ndarray, R_root: np.ndarray, last_heading: np.ndarray
                 ) -> TargetsOut:
        """Secs. 5-6 for the user's joint positions pos (J, 3) and root rotation R_root (3, 3)."""
        misc = self._misc
        omega, d_key, tP, tO = np.empty(5), np.empty(5), np.empty((5, 3)), np.empty((5, 3))
        _targets(pos, R_root, self.key, self.body, self.local.geoms, self.local.aabbs, CULL_TOL_M,
                 self.deltas, self.falloff, self.fwd_local, last_heading, self.beta, self.floor,
                 self.objects, self.contact_clearance, NORMAL_STEP_M, omega, d_key, tP, tO, misc)
        heading = misc[1:3].copy() if misc[4] > 0 else None
        return TargetsOut(int(misc[0]), omega, d_key, heading, tP, float(misc[3]), tO)


@njit(cache=True)
def importance_one(d, delta, falloff):
    """``adapter.importance.importance`` of one distance d (m), threshold delta (m)."""
    t = d / delta
    if np.isnan(t):
        t = 1.0  # unknown distance: no interaction
    t = min(max(t, 0.0), 1.0)
    if falloff == 0:
        return 0.5 * (1.0 + np.cos(np.pi * t))
    if falloff == 1:
        return 1.0 - t
    if falloff == 2:
        return 1.0 - t * t * (3.0 - 2.0 * t)
    return (1.0 - t) / (1.0 + 4.0 * t)


@njit(cache=True)
def _targets(pos, R_root, key, body, G, aabbs, tol, deltas, falloff, fwd, last_heading, beta,
             floor, objects, contact_clearance, h, omega, d_key, tP, tO, misc):
    """The kernel of ``FastTargets.__call__``: omega, d_key, tP, tO filled; misc (5,) = (c,
    heading x, heading y, yaw, 1 if the pelvis gave the heading else 0 (the last one kept))."""
    P = np.empty((body.shape[0], 3))
    for i in range(body.shape[0]):
        for a in range(3):
            P[i, a] = pos[body[i], a]
    sd = np.empty(body.shape[0])
    c = closest_into(P, G, aabbs, tol, sd)
    for k in range(5):
        d_key[k] = sd[k]
        omega[k] = importance_one(sd[k], deltas[c, 0] if k == 0 else deltas[c, 1], falloff)
    # Sec. 5.1 heading d_hat: the pelvis forward axis in xy (the last one if it faces up/down)
    d0 = R_root[0, 0] * fwd[0] + R_root[0, 1] * fwd[1] + R_root[0, 2] * fwd[2]
    d1 = R_root[1, 0] * fwd[0] + R_root[1, 1] * fwd[1] + R_root[1, 2] * fwd[2]
    n = math.hypot(d0, d1)
    faced = n >= 1e-6
    if faced:
        h0, h1 = d0 / n, d1 / n
    else:
        h0, h1 = last_heading[0], last_heading[1]
    # F_P of the key joints and of the reference point r = p0 + beta d_hat (Eqs. 3-7)
    pts = np.empty((6, 3))
    for k in range(5):
        for a in range(3):
            pts[k, a] = pos[key[k], a]
    pts[5, 0] = pts[0, 0] + beta * h0
    pts[5, 1] = pts[0, 1] + beta * h1
    pts[5, 2] = pts[0, 2]
    mapped = np.empty((6, 3))
    Sf, Wf, Af, a0f, krf = floor
    tps_map_into(pts, Sf, Wf, Af, a0f, krf, mapped)
    for k in range(5):
        tP[k, 0], tP[k, 1], tP[k, 2] = mapped[k, 0], mapped[k, 1], pts[k, 2]
    yaw = 0.0
    if beta > 0:
        b0, b1 = mapped[5, 0] - mapped[0, 0], mapped[5, 1] - mapped[0, 1]
        if math.hypot(b0, b1) >= 1e-9:
            yaw = math.atan2(h0 * b1 - h1 * b0, h0 * b0 + h1 * b1)
    # F_O of the closest object (Eq. 8), with the user's clearance kept near its surface
    S_all, W_all, A_all, a0_all, kr_all, start = objects
    S, W = S_all[start[c]:start[c + 1]], W_all[start[c]:start[c + 1]]
    tps_map_into(pts[:5], S, W, A_all[c], a0_all[c], kr_all[c], tO)
    if contact_clearance:
        live = 0
        for k in range(5):
            if omega[k] > 0:
                live += 1
        if live > 0:
            idx = np.empty(live, dtype=np.int64)
            j = 0
            for k in range(5):
                if omega[k] > 0:
                    idx[j] = k
                    j += 1
            Pl = np.empty((live, 3))
            dl = np.empty(live)
            for j in range(live):
                dl[j] = d_key[idx[j]]
                for a in range(3):
                    Pl[j, a] = pts[idx[j], a]
            nrm = np.empty((live, 3))
            forward_normals_into(Pl, dl, G, c, h, nrm)
            s = np.empty((live, 3))
            for j in range(live):
                for a in range(3):
                    s[j, a] = Pl[j, a] - dl[j] * nrm[j, a]
            Fs = np.empty((live, 3))
            Jf = np.empty((live, 3, 3))
            tps_map_into(s, S, W, A_all[c], a0_all[c], kr_all[c], Fs)
            tps_jacobian_into(s, S, W, A_all[c], kr_all[c], Jf)
            tc = np.empty((live, 3))
            offset_along_mapped_normals(Fs, Jf, nrm, dl, tc)
            for j in range(live):
                k = idx[j]
                for a in range(3):
                    tO[k, a] += omega[k] * (tc[j, a] - tO[k, a])
    misc[0] = c
    misc[1], misc[2] = h0, h1
    misc[3] = yaw
    misc[4] = 1.0 if faced else 0.0
