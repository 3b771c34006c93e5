"""Geometric support contacts of the avatar (for the root residual), from exact distances.

A contact is a sample point of an avatar geom whose surface is within ``tol`` of the floor or of
a furniture geom: capsules are sampled at 5 points along their segment, spheres at their centre
(both with their radius), boxes at their 8 corners. The contact sits on the scene surface under
the point (``p - sd * n``) and pushes along the surface normal n there (the gradient of the
signed distance). Built from the same geometry as the exact penetration (bench.probe.depth), so
the residual does not depend on a MuJoCo release's narrow phase (whose contact sets differ
between 4.0 and 4.1, e.g. none for a capsule through a box in 4.0.1).
"""

from __future__ import annotations

import numpy as np

from bench.probe.depth import ExactDepth
from mjcf_scenes.penetration import primitive_signed_distance

CAPSULE_SAMPLES = np.linspace(-1.0, 1.0, 5)
_CORNERS = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
_STEP = 1e-6  # m, central differences of the signed distance


class GeometricContacts:
    """Sample points of the avatar's geoms and the scene they may touch (floor + furniture)."""

    def __init__(self, exact: ExactDepth, floor_z: float) -> None:
        self.exact = exact
        self.floor_z = float(floor_z)

    def points(self, gx: np.ndarray, gm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, 3) world sample points and (P,) radii of one frame's avatar geoms
        (``gx`` (G, 3) centres, ``gm`` (G, 9) row-major rotations)."""
        ex = self.exact
        pts, rad = [], []
        R = gm.reshape(-1, 3, 3)
        for g, kind in enumerate(ex.avatar_kind):
            s = ex.avatar_size[g]
            if kind == "capsule":
                pts.append(gx[g] + np.outer(CAPSULE_SAMPLES * s[1], R[g][:, 2]))
                rad.append(np.full(len(CAPSULE_SAMPLES), s[0]))
            elif kind == "sphere":
                pts.append(gx[g][None])
                rad.append(np.array([s[0]]))
            else:
                pts.append(gx[g] + (_CORNERS * s) @ R[g].T)
                rad.append(np.zeros(8))
        return np.concatenate(pts), np.concatenate(rad)

    def contacts(self, gx: np.ndarray, gm: np.ndarray, tol: float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) contact points and (n, 3) unit normals (pointing out of the scene, towards the
        avatar) of one frame: every sample point whose surface is closer than ``tol`` (m)."""
        P, r = self.points(gx, gm)
        pos, nrm = [], []
        low = P[:, 2] - r - self.floor_z
        on = low < tol
        if on.any():
            c = P[on].copy()
            c[:, 2] = self.floor_z
            pos.append(c)
            nrm.append(np.tile([0.0, 0.0, 1.0], (int(on.sum()), 1)))
        ex = self.exact
        for j in range(len(ex.furn)):
            q = (P - ex.furn_pos[j]) @ ex.furn_rot[j]  # local frame
            near = np.linalg.norm(q, axis=1) - r < ex.furn_rb[j] + tol
            if not near.any():
                continue
            qn, rn = q[near], r[near]
            sd, grad = self._sd_grad(j, qn)
            hit = sd - rn < tol
            if not hit.any():
                continue
            n_loc = grad[hit] / np.maximum(np.linalg.norm(grad[hit], axis=1, keepdims=True),
                                           1e-12)
            surf = qn[hit] - sd[hit, None] * n_loc
            pos.append(ex.furn_pos[j] + surf @ ex.furn_rot[j].T)
            nrm.append(n_loc @ ex.furn_rot[j].T)
        if not pos:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate(pos), np.concatenate(nrm)

    def _sd_grad(self, j: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (M,) and its gradient (M, 3) at local points of furniture geom j."""
        ex = self.exact
        kind = ex.furn_kind[j]
        if kind == "mesh":  # convex hull: max over planes (exact inside, a bound outside)
            P = ex.planes[j]
            v = q @ P[:, :3].T - P[:, 3]
            k = v.argmax(axis=1)
            return v[np.arange(len(q)), k], P[k, :3]
        size = np.broadcast_to(ex.furn_size[j], (len(q), 3))
        E = np.concatenate([np.eye(3), -np.eye(3)]) * _STEP
        Q = (q[:, None, :] + E[None]).reshape(-1, 3)
        d = primitive_signed_distance(kind, Q, np.repeat(size, 6, axis=0)).reshape(-1, 6)
        grad = (d[:, :3] - d[:, 3:]) / (2 * _STEP)
        return primitive_signed_distance(kind, q, size), grad


def pyramid_columns(points: np.ndarray, normals: np.ndarray, root: np.ndarray, mu: float
                    ) -> np.ndarray:
    """(6, 4 n) wrench at the root (world) of unit edge forces of the friction pyramids
    (4 edges n +- mu t1, n +- mu t2 per contact; torque rows with the lever from ``root``)."""
    if not len(points):
        return np.zeros((6, 0))
    n = normals
    a = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    edges = np.concatenate([n + mu * t1, n - mu * t1, n + mu * t2, n - mu * t2])
    lever = np.tile(points - root, (4, 1))
    return np.concatenate([edges, np.cross(lever, edges)], axis=1).T
