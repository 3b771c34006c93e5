"""Exact penetration depth of convex body parts (spheres, capsules, boxes) into scene geoms.

Definition (docs/METRICS.md): the penetration depth of a body part B into a furniture geom F is
the depth of B's deepest point below F's surface,

    depth(B, F) = max(0, max_{x in B} phi_F(x)),   phi_F(x) = distance from x to the outside of F,

in metres. It is bounded by F's inradius (a capsule pushed vertically through a 4 cm table top
reads 0.02 m however long it is) and does not depend on any collision algorithm. MuJoCo's contact
``dist`` is a different quantity by design: the narrow phase's separating depth along one contact
normal (for the same capsule: the length it would have to move out, 0.03-0.23 m depending on the
release and the pose), which is why the bench no longer reads penetration from contacts.

Method. Every F handled here is convex (a mesh counts as its convex hull, as MuJoCo collides it),
so phi_F is concave, and it extends to a concave phi~_F on all of space (min_i (a_i - |x_i|) for a
box, min(R - rho, h - |z|) for a cylinder, R - dist(x, core) for a sphere or capsule, min_i (b_i -
n_i . x) for a polytope) with phi~ = phi wherever either is positive. Hence:

- sphere (centre c, radius r): psi(c) = max_{|u| <= r} phi~(c + u), closed form per kind (the
  largest erosion F_d = {phi~ >= d} the ball still meets: ||max(|c| - a + d, 0)|| = r);
- capsule (segment p(t), radius r): max_t psi(p(t)), psi(p(t)) concave in t, golden-section search
  to 1e-9 of the segment (closed form through the segment distance for sphere/capsule F);
- box in a box: closed form from the 15 separating axes (each bounds the erosion depth linearly);
  box in a sphere/capsule: R - dist(core, box) (the segment-box distance is convex along t);
- box in a cylinder: golden-section search over the height of the box's horizontal slice (the
  slice's best value is concave in the height; per slice a 2-D point-polygon distance);
- meshes (convex hull planes): the same maximisation as a small convex program per pair (linprog
  for a box, SLSQP for a sphere or capsule), re-evaluated exactly at the solution point, so it can
  only err low, by the solver's tolerance (< 1e-6 m in the tests); slower than the closed forms.

All inputs are in F's local frame (``q = (p - F.pos) @ F.rot``), vectorised over N pairs of one
(body kind, F kind): sizes follow MuJoCo (box half-extents; sphere radius; capsule radius and
half-length along z; cylinder radius and half-height).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull

from mjcf_scenes.scene import _primitive_sd

_INVPHI = (np.sqrt(5.0) - 1.0) / 2.0
GOLDEN_ITERS = 36  # 0.618^36 ~ 3e-8 of the segment length


def _golden(f, n: int, maximise: bool, iters: int = GOLDEN_ITERS) -> np.ndarray:
    """Extremum over t in [0, 1] of a unimodal vectorised f(t (n,)) -> (n,) (endpoints included)."""
    sgn = 1.0 if maximise else -1.0
    lo, hi = np.zeros(n), np.ones(n)
    x1, x2 = hi - _INVPHI, lo + _INVPHI
    f1, f2 = sgn * f(x1), sgn * f(x2)
    for _ in range(iters):
        left = f1 >= f2  # the extremum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - _INVPHI * (hi - lo), lo + _INVPHI * (hi - lo))
        fn = sgn * f(xn)
        x1, x2 = np.where(left, xn, x2), np.where(left, x1, xn)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    best = np.maximum.reduce([f1, f2, sgn * f(np.zeros(n)), sgn * f(np.ones(n))])
    return sgn * best


def _erosion_depth(e: np.ndarray, r: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Largest d <= m with ||max(e + d, 0)|| <= r, per row of e (N, K); exact (active sets)."""
    es = -np.sort(-e, axis=1)  # descending
    N, K = es.shape
    out = np.full(N, np.nan)
    S1 = np.zeros(N)
    S2 = np.zeros(N)
    for k in range(1, K + 1):
        S1 = S1 + es[:, k - 1]
        S2 = S2 + es[:, k - 1] ** 2
        disc = S1 ** 2 - k * (S2 - r ** 2)
        d = (-S1 + np.sqrt(np.maximum(disc, 0.0))) / k
        ok = (disc >= -1e-15) & (es[:, k - 1] + d >= -1e-12)
        if k < K:
            ok &= es[:, k] + d <= 1e-12
        out = np.where(np.isnan(out) & ok, d, out)
    out = np.where(np.isnan(out), -es[:, 0] + r, out)  # unreachable in exact arithmetic
    return np.minimum(out, m)


def _point_segment(q: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance (N,) of local points q (N, 3) to the segment z in [-half, half] on the z axis."""
    z = np.clip(q[:, 2], -half, half)
    return np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2 + (q[:, 2] - z) ** 2)


def sphere_psi(kind: str, c: np.ndarray, r: np.ndarray, size: np.ndarray) -> np.ndarray:
    """max over the ball (c (N, 3), r (N,)) of phi~ of a primitive F (unclamped; m where deep)."""
    if kind == "box":
        return _erosion_depth(np.abs(c) - size, r, size.min(axis=1))
    if kind == "cylinder":
        e = np.stack([np.hypot(c[:, 0], c[:, 1]) - size[:, 0], np.abs(c[:, 2]) - size[:, 1]], 1)
        return _erosion_depth(e, r, np.minimum(size[:, 0], size[:, 1]))
    R = size[:, 0]
    core = np.linalg.norm(c, axis=1) if kind == "sphere" else _point_segment(c, size[:, 1])
    return R - np.maximum(core - r, 0.0)


def sphere_depth(kind: str, c: np.ndarray, r: np.ndarray, size: np.ndarray,
                 planes: np.ndarray | None = None) -> np.ndarray:
    """Depth (N,) m of spheres (centres c (N, 3) in F's frame, radii r (N,)) into F geoms."""
    c, r = np.asarray(c, float), np.asarray(r, float)
    if kind == "mesh":
        return _convex_depth("sphere", c, None, np.stack([r, 0 * r, 0 * r], 1), planes)
    return np.maximum(sphere_psi(kind, c, r, np.asarray(size, float)), 0.0)


def _seg_point_min(p0: np.ndarray, p1: np.ndarray, dist) -> np.ndarray:
    """min over t of dist(p0 + t (p1 - p0)) for a convex dist(points (N, 3)) -> (N,)."""
    v = p1 - p0
    return _golden(lambda t: dist(p0 + t[:, None] * v), len(p0), maximise=False)


def capsule_depth(kind: str, p0: np.ndarray, p1: np.ndarray, r: np.ndarray, size: np.ndarray,
                  planes: np.ndarray | None = None) -> np.ndarray:
    """Depth (N,) m of capsules (segment ends p0, p1 (N, 3) in F's frame, radius r) into F."""
    p0, p1, r = np.asarray(p0, float), np.asarray(p1, float), np.asarray(r, float)
    size = np.asarray(size, float)
    if kind == "mesh":
        return _convex_depth("capsule", p0, p1, np.stack([r, 0 * r, 0 * r], 1), planes)
    if kind in ("sphere", "capsule"):
        half = np.zeros(len(p0)) if kind == "sphere" else size[:, 1]
        core = _seg_point_min(p0, p1, lambda q: _point_segment(q, half))
        return np.maximum(size[:, 0] - np.maximum(core - r, 0.0), 0.0)
    v = p1 - p0
    best = _golden(lambda t: sphere_psi(kind, p0 + t[:, None] * v, r, size), len(p0),
                   maximise=True)
    return np.maximum(best, 0.0)


def _box_point_distance(q: np.ndarray, c: np.ndarray, R: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Distance (N,) from points q (N, 3) to boxes (centre c, axes R (N, 3, 3) columns, half h)."""
    w = np.einsum("nij,ni->nj", R, q - c)
    return np.linalg.norm(np.maximum(np.abs(w) - h, 0.0), axis=1)


def _box_box_depth(c: np.ndarray, R: np.ndarray, h: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Depth (N,) of boxes (c, R, h) into axis-aligned boxes |x_i| <= a_i, exact, unclamped.

    Separating axes: the eroded box |x_i| <= a_i - d meets B iff no axis L of the 15 (3 + 3 face
    normals, 9 edge crosses) separates them, |c . L| <= sum_k (a_k - d)|L_k| + sum_j h_j |b_j . L|;
    each axis bounds d linearly, so the depth is the least bound (and at most min a)."""
    B = np.swapaxes(R, 1, 2)  # rows: the box axes b_j in F's frame
    E = np.broadcast_to(np.eye(3), B.shape)
    cross = np.cross(E[:, :, None, :], B[:, None, :, :]).reshape(-1, 9, 3)
    axes = np.concatenate([E, B, cross], axis=1)  # (N, 15, 3)
    l1 = np.abs(axes).sum(axis=2)
    ra = np.einsum("nlk,nk->nl", np.abs(axes), a)
    rb = np.einsum("nlj,nj->nl", np.abs(np.einsum("nlk,njk->nlj", axes, B)), h)
    dist = np.abs(np.einsum("nlk,nk->nl", axes, c))
    valid = np.linalg.norm(axes, axis=2) > 1e-9  # parallel edges give no axis
    bound = np.where(valid, (ra + rb - dist) / np.where(valid, l1, 1.0), np.inf)
    return np.minimum(bound.min(axis=1), a.min(axis=1))


def box_depth(kind: str, c: np.ndarray, R: np.ndarray, h: np.ndarray, size: np.ndarray,
              planes: np.ndarray | None = None) -> np.ndarray:
    """Depth (N,) m of boxes (centres c (N, 3), axes R (N, 3, 3) as columns, half-extents h
    (N, 3), all in F's frame) into F geoms."""
    c, R, h = np.asarray(c, float), np.asarray(R, float), np.asarray(h, float)
    size = np.asarray(size, float)
    N = len(c)
    if kind in ("sphere", "capsule"):
        if kind == "sphere":
            core = _box_point_distance(np.zeros((N, 3)), c, R, h)
        else:
            z = np.zeros((N, 3))
            z[:, 2] = size[:, 1]
            core = _seg_point_min(-z, z, lambda q: _box_point_distance(q, c, R, h))
        return np.maximum(size[:, 0] - core, 0.0)
    if kind == "box":
        return np.maximum(_box_box_depth(c, R, h, size), 0.0)
    if kind == "cylinder":
        return np.maximum(_box_cylinder_depth(c, R, h, size), 0.0)
    return _convex_depth("box", c, R, h, planes)


_SIGNS = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
_EDGES = np.array([(i, i ^ b) for i in range(8) for b in (1, 2, 4) if i < i ^ b])  # (12, 2)
_PAIRS = np.array([(i, j) for i in range(12) for j in range(i + 1, 12)])  # (66, 2)


def _box_cylinder_depth(c: np.ndarray, R: np.ndarray, h: np.ndarray, size: np.ndarray
                        ) -> np.ndarray:
    """Depth (N,) of boxes into cylinders (radius size[:, 0], half-height size[:, 1]), unclamped.

    g(s) = max of phi~ over the box's slice at height z = s is concave in s (phi~ concave, the
    box convex), so a golden-section search over s finds the maximum; per slice, the slice is
    the convex hull of the box edges' crossings with the plane and max (R - rho) over it is
    R - (distance of the axis to that polygon): 0 inside (no angular gap of pi or more between
    the crossings around the axis), else the least distance to a segment between two crossings.
    """
    N = len(c)
    corners = c[:, None, :] + np.einsum("nij,nkj->nki", R, _SIGNS * h[:, None, :])  # (N, 8, 3)
    a, b = corners[:, _EDGES[:, 0]], corners[:, _EDGES[:, 1]]  # (N, 12, 3)
    zlo = np.maximum(corners[..., 2].min(axis=1), -size[:, 1])
    zhi = np.minimum(corners[..., 2].max(axis=1), size[:, 1])
    empty = zlo > zhi
    span = np.where(empty, 0.0, zhi - zlo)

    def g(t: np.ndarray) -> np.ndarray:
        sz = zlo + t * span
        dz = b[..., 2] - a[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (sz[:, None] - a[..., 2]) / dz
        ok = (u >= 0) & (u <= 1) & (np.abs(dz) > 1e-15)
        p = a[..., :2] + np.where(ok, u, 0.0)[..., None] * (b[..., :2] - a[..., :2])
        ang = np.where(ok, np.arctan2(p[..., 1], p[..., 0]), np.inf)
        srt = np.sort(ang, axis=1)
        n_ok = ok.sum(axis=1)
        first = srt[:, 0]
        last = np.take_along_axis(srt, np.maximum(n_ok - 1, 0)[:, None], axis=1)[:, 0]
        with np.errstate(invalid="ignore"):
            gaps = np.diff(srt, axis=1)
            gaps = np.where(np.isfinite(gaps), gaps, 0.0)
            gap = np.maximum(gaps.max(axis=1), 2 * np.pi - (last - first))
        inside = (n_ok >= 3) & (gap < np.pi)
        p0, p1 = p[:, _PAIRS[:, 0]], p[:, _PAIRS[:, 1]]
        valid = ok[:, _PAIRS[:, 0]] & ok[:, _PAIRS[:, 1]]
        v = p1 - p0
        ll = np.einsum("npk,npk->np", v, v)
        tt = np.clip(np.where(ll > 0, -np.einsum("npk,npk->np", p0, v) / np.where(ll > 0, ll, 1),
                              0.0), 0.0, 1.0)
        dseg = np.linalg.norm(p0 + tt[..., None] * v, axis=-1)
        dpt = np.where(ok, np.linalg.norm(p, axis=-1), np.inf).min(axis=1)
        dist = np.minimum(np.where(valid, dseg, np.inf).min(axis=1), dpt)
        dist = np.where(inside, 0.0, dist)
        return np.minimum(size[:, 0] - dist, size[:, 1] - np.abs(sz))

    best = _golden(g, N, maximise=True)
    return np.where(empty, -1.0, best)


# -- convex programs: meshes (convex hull planes) --------------------------------------------

def _phi_planes(x: np.ndarray, planes: np.ndarray) -> float:
    """phi~ of a polytope {n . x <= b} (planes (P, 4) = [n, b], unit n) at one point."""
    return float(np.min(planes[:, 3] - planes[:, :3] @ x))


def _convex_depth(body: str, a: np.ndarray, b: np.ndarray | None, h: np.ndarray,
                  planes: np.ndarray) -> np.ndarray:
    """Per pair: max over the body of phi~ of the polytope ``planes`` ((P, 4), or (N, P, 4)).

    body "sphere": a centres, h[:, 0] radii; "capsule": a, b segment ends, h[:, 0] radii;
    "box": a centres, b axes (N, 3, 3), h half-extents (a linear program). The optimiser's point
    is projected back into the body and phi~ evaluated there exactly, so the result never
    exceeds the true depth.
    """
    out = np.zeros(len(a))
    for i in range(len(a)):
        P = np.asarray(planes[i] if planes.ndim == 3 else planes, float)
        n, bb = P[:, :3], P[:, 3]
        if body == "box":  # max d s.t. n . (c + R w) + d <= b, |w| <= h
            A = np.concatenate([n @ b[i], np.ones((len(P), 1))], axis=1)
            res = linprog(np.array([0, 0, 0, -1.0]), A_ub=A, b_ub=bb - n @ a[i],
                          bounds=[*((-hh, hh) for hh in h[i]), (None, None)], method="highs")
            w = np.clip(res.x[:3], -h[i], h[i]) if res.status == 0 else np.zeros(3)
            out[i] = max(_phi_planes(a[i] + b[i] @ w, P), 0.0)
            continue
        r = h[i, 0]
        seg = (b[i] - a[i]) if body == "capsule" else np.zeros(3)

        def point(v, i=i, r=r, seg=seg):
            u = v[1:4]
            nu = np.linalg.norm(u)
            u = u * (r / nu) if nu > r else u
            return a[i] + np.clip(v[0], 0.0, 1.0) * seg + u

        # variables (t, u, d): max d s.t. n . (a + t seg + u) + d <= b, |u| <= r, 0 <= t <= 1
        v0 = np.array([0.5, 0.0, 0.0, 0.0, 0.0])
        v0[4] = _phi_planes(point(v0), P)
        cons = [{"type": "ineq", "fun": lambda v, r=r: r * r - v[1:4] @ v[1:4],
                 "jac": lambda v: np.concatenate([[0.0], -2.0 * v[1:4], [0.0]])},
                {"type": "ineq", "fun": lambda v, i=i, n=n, bb=bb, seg=seg:
                 bb - n @ (a[i] + v[0] * seg + v[1:4]) - v[4],
                 "jac": lambda v, n=n, seg=seg: np.concatenate(
                     [-(n @ seg)[:, None], -n, -np.ones((len(n), 1))], axis=1)}]
        res = minimize(lambda v: -v[4], v0, jac=lambda v: np.array([0, 0, 0, 0, -1.0]),
                       method="SLSQP", bounds=[(0.0, 1.0), (-r, r), (-r, r), (-r, r),
                                               (None, None)],
                       constraints=cons, options={"ftol": 1e-12, "maxiter": 300})
        out[i] = max(_phi_planes(point(res.x), P), v0[4], 0.0)
    return out


def primitive_signed_distance(kind: str, q: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distance (N,) of local points q (N, 3) to primitives of one kind, sizes (N, 3)
    (the scenes' exact formula, one geom per point; negative inside)."""
    return _primitive_sd(kind, np.asarray(q, float)[:, None, :], np.asarray(size, float))[:, 0]


def hull_planes(vertices: np.ndarray) -> np.ndarray:
    """(P, 4) planes [n, b] (unit outward n, inside n . x <= b) of the convex hull of (V, 3)."""
    eq = ConvexHull(np.asarray(vertices, float)).equations  # n . x + off <= 0 inside
    return np.concatenate([eq[:, :3], -eq[:, 3:4]], axis=1)
