"""Exact penetration depths of the avatar's geoms into the furniture, from geometry.

The probe's depth is the defined one of mjcf_scenes.penetration (docs/METRICS.md): per avatar
geom (capsule, sphere, box) and furniture object, the depth in metres of the geom's deepest point
below the surface of any one of the object's geoms (box, sphere, capsule, cylinder; a mesh as its
convex hull, as MuJoCo collides it). Floor depth per geom is max(0, -lowest point height), exact
for these primitives. Poses come from MuJoCo's kinematics (``geom_xpos`` / ``geom_xmat``); no
contact is read, so the figures do not depend on the narrow phase of a MuJoCo release.

Pairs are pruned by bounding spheres (MuJoCo's ``geom_rbound``) and by boxes in the furniture
geom's frame (the avatar geom's bounding box there against the furniture geom's own), both in
compiled loops (bench.probe.kernels), then by the signed distance of the avatar geom's centre:
each test is exact, a pair it rules out cannot penetrate, so the depths are those of evaluating
every pair; on a sweep cell's 2625 frames the boxes leave ~1,800 of ~9,500 capsule pairs to the
golden-section search (~25 of them penetrate). The boxes also give
:meth:`ExactDepth.separation`, a lower bound of a pair's distance for the probe's distance pass.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from bench.errors import BenchError
from bench.probe.kernels import box_separations, depth_candidates
from mjcf_scenes.penetration import (
    box_depth,
    capsule_depth,
    hull_planes,
    primitive_signed_distance,
    sphere_depth,
)

SEPARATION_TOL = 1e-9  # m: a pair is ruled out only when its boxes are this far apart (rounding)

_KIND = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
         int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
         int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_MESH): "mesh"}


class ExactDepth:
    """Furniture geoms of a compiled scene + avatar (static), and the avatar's geom shapes."""

    def __init__(self, model: Any, data: Any, geom_ids: np.ndarray, geom_column: np.ndarray
                 ) -> None:
        """``data`` after ``mj_kinematics`` (furniture poses are read once: it never moves)."""
        self.avatar_kind = []
        for g in geom_ids:
            k = _KIND.get(int(model.geom_type[g]))
            if k not in ("box", "sphere", "capsule"):
                raise BenchError(f"avatar geom {g}: unsupported type {int(model.geom_type[g])}")
            self.avatar_kind.append(k)
        self.avatar_kind = np.array(self.avatar_kind)
        self.avatar_size = model.geom_size[geom_ids].copy()
        self.avatar_rb = model.geom_rbound[geom_ids].copy()
        # the avatar shapes as a box core ``ext`` (half-extents in the geom frame) dilated by
        # ``rad``: a box is (size, 0), a capsule ((0, 0, half-length), radius), a sphere (0, r)
        self.avatar_ext = np.zeros((len(geom_ids), 3))
        self.avatar_rad = np.zeros(len(geom_ids))
        for i, k in enumerate(self.avatar_kind):
            if k == "box":
                self.avatar_ext[i] = self.avatar_size[i]
            else:
                self.avatar_rad[i] = self.avatar_size[i, 0]
                self.avatar_ext[i, 2] = self.avatar_size[i, 1] if k == "capsule" else 0.0
        furn = np.nonzero(geom_column >= 1)[0]
        kinds = []
        for g in furn:
            k = _KIND.get(int(model.geom_type[g]))
            if k is None:
                name = model.geom(int(g)).name or f"#{int(g)}"
                raise BenchError(f"furniture geom '{name}': type {int(model.geom_type[g])} is not "
                                 "supported by the exact penetration (box, sphere, capsule, "
                                 "cylinder, mesh)")
            kinds.append(k)
        self.furn = furn
        self.furn_kind = np.array(kinds, dtype=object)
        self.furn_col = geom_column[furn] - 1
        self.furn_pos = data.geom_xpos[furn].copy()
        self.furn_rot = data.geom_xmat[furn].reshape(-1, 3, 3).copy()
        self.furn_size = model.geom_size[furn].copy()
        self.furn_rb = model.geom_rbound[furn].copy()
        self.planes: dict[int, np.ndarray] = {}
        # each furniture geom's bounding box in its own frame, corners lo, hi (m)
        self.furn_hi = np.empty((len(furn), 3))
        for j in range(len(furn)):
            r, h = self.furn_size[j, 0], self.furn_size[j, 1]
            self.furn_hi[j] = {"box": self.furn_size[j], "sphere": (r, r, r),
                               "capsule": (r, r, h + r), "cylinder": (r, r, h),
                               "mesh": (0.0, 0.0, 0.0)}[kinds[j]]
        self.furn_lo = -self.furn_hi
        for j, g in enumerate(furn):
            if kinds[j] == "mesh":
                mid = int(model.geom_dataid[g])
                a, n = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
                verts = model.mesh_vert[a:a + n]
                self.planes[j] = hull_planes(verts)  # geom frame
                self.furn_rb[j] = float(np.linalg.norm(verts, axis=1).max())
                self.furn_lo[j], self.furn_hi[j] = verts.min(axis=0), verts.max(axis=0)

    def separation(self, gx: np.ndarray, gm: np.ndarray, t: np.ndarray, g: np.ndarray,
                   j: np.ndarray) -> np.ndarray:
        """(N,) distance (m) between the bounding box of avatar geom ``g[i]`` at frame ``t[i]``
        and that of furniture geom ``j[i]`` (an index into ``self.furn``), both boxes in
        ``j``'s frame; when they overlap, minus their least overlap along an axis (<= 0).

        ``gx`` (n, G, 3) / ``gm`` (n, G, 9) the avatar geom poses. A lower bound of the
        distance between the two shapes (each lies in its box); > 0 rules penetration out."""
        return box_separations(gx, gm, np.asarray(t, np.int64), np.asarray(g, np.int64),
                               np.asarray(j, np.int64), self.furn_pos, self.furn_rot,
                               self.furn_lo, self.furn_hi, self.avatar_ext, self.avatar_rad)

    def depths(self, gx: np.ndarray, gm: np.ndarray, n_objects: int) -> np.ndarray:
        """(n, G, n_objects) depth (m) of each avatar geom into each object.

        ``gx`` (n, G, 3) avatar geom centres, ``gm`` (n, G, 9) row-major rotation matrices."""
        n, G = gx.shape[:2]
        out = np.zeros((n, G, n_objects))
        if not len(self.furn):
            return out
        f, g, j = depth_candidates(gx, gm, self.furn_pos, self.furn_rot, self.furn_rb,
                                   self.furn_lo, self.furn_hi, self.avatar_rb, self.avatar_ext,
                                   self.avatar_rad, SEPARATION_TOL)
        if not len(f):
            return out
        pos, rot = self.furn_pos[j], self.furn_rot[j]
        c = np.einsum("ni,nij->nj", gx[f, g] - pos, rot)  # centre in F's frame
        # the geom lies within its bounding radius of its centre and the signed distance is
        # 1-Lipschitz: sd_F(centre) >= rbound rules a pair out exactly (meshes: hull bound above)
        sd = np.full(len(f), -np.inf)
        for f_kind in ("box", "sphere", "capsule", "cylinder"):
            sel = np.nonzero(self.furn_kind[j] == f_kind)[0]
            if len(sel):
                sd[sel] = primitive_signed_distance(f_kind, c[sel], self.furn_size[j[sel]])
        keep = np.nonzero(sd < self.avatar_rb[g])[0]
        if not len(keep):
            return out
        f, g, j, c, rot = f[keep], g[keep], j[keep], c[keep], rot[keep]
        R = gm[f, g].reshape(-1, 3, 3)
        Rl = np.einsum("nki,nkj->nij", rot, R)  # avatar axes in F's frame (columns)
        dep = np.zeros(len(f))
        ak, fk = self.avatar_kind[g], self.furn_kind[j]
        size_a, size_f = self.avatar_size[g], self.furn_size[j]
        for a_kind in ("sphere", "capsule", "box"):
            for f_kind in ("box", "sphere", "capsule", "cylinder", "mesh"):
                sel = np.nonzero((ak == a_kind) & (fk == f_kind))[0]
                if not len(sel):
                    continue
                planes = None
                if f_kind == "mesh":
                    planes = [self.planes[int(jj)] for jj in j[sel]]
                dep[sel] = self._pair(a_kind, f_kind, c[sel], Rl[sel], size_a[sel],
                                      size_f[sel], planes)
        np.maximum.at(out, (f, g, self.furn_col[j]), dep)
        return out

    @staticmethod
    def _pair(a_kind: str, f_kind: str, c: np.ndarray, R: np.ndarray, sa: np.ndarray,
              sf: np.ndarray, planes: list[np.ndarray] | None) -> np.ndarray:
        if planes is not None:  # meshes differ in plane count: one pair at a time
            out = np.empty(len(c))
            for i, P in enumerate(planes):
                out[i:i + 1] = ExactDepth._pair_one(a_kind, f_kind, c[i:i + 1], R[i:i + 1],
                                                    sa[i:i + 1], sf[i:i + 1], P)
            return out
        return ExactDepth._pair_one(a_kind, f_kind, c, R, sa, sf, None)

    @staticmethod
    def _pair_one(a_kind: str, f_kind: str, c: np.ndarray, R: np.ndarray, sa: np.ndarray,
                  sf: np.ndarray, planes: np.ndarray | None) -> np.ndarray:
        if a_kind == "sphere":
            return sphere_depth(f_kind, c, sa[:, 0], sf, planes)
        if a_kind == "capsule":
            half = R[:, :, 2] * sa[:, 1:2]
            return capsule_depth(f_kind, c - half, c + half, sa[:, 0], sf, planes)
        return box_depth(f_kind, c, R, sa, sf, planes)
