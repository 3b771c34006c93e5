"""The per-object work of the limb clearance (adapter.clearance), compiled (numba) and culled.

``LimbClearance`` asks two questions of the remote furniture: every frame, which limbs' bone
points cut it by more than the user's own clearance (``cutting_mask``); for the limbs it then
re-solves, the linearised hinges at their bone points (``hinges_into``). Both were loops over
objects in numpy (~0.3 ms a frame with two objects, more with every object in the room); here
they are scalar loops over the compiled geoms of ``adapter.distances`` (its ``_object_sd``: the
same formulas, so the same numbers), and an object whose grown bounds miss the bounding box of
the bone points is never looked at: the cost follows the objects near the limbs, not the room's
clutter. The arguments are few plain arrays (numba's dispatch costs ~0.5 us an array and ~4 us a
tuple: more than the work of a frame with nothing near).

Glossary (as in ``adapter.clearance``): K bone points; ``pint`` (K, 2) int64 = (joint the point
rides on, its limb 0..3 in ``adapter.stages.LIMB_NAMES`` order); ``pdat`` (K, 4) = (offset in
that joint's frame (3,) m, the clearance wanted ``need``: bone radius + margin, m); the geoms
``kind, rot, off, size, start`` of ``adapter.distances.CompiledGeoms`` holding the n remote
objects as objects 0..n-1 and the same n local objects as n..2n-1 (``stack_rooms``); ``bounds``
(n, 2, 3) the remote objects' bounds grown by the reach of the query (m).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adapter.distances import CompiledGeoms, _object_sd

__all__ = ["bone_points_into", "cutting_mask", "hinges_into", "overlapping", "stack_rooms",
           "CARRY_BIT"]

#: bit of ``cutting_mask``'s result set when a limb still carries a clearance correction
CARRY_BIT = 16


def stack_rooms(remote: tuple, local: tuple) -> CompiledGeoms:
    """One ``CompiledGeoms`` of the remote objects (0..n-1) then the local ones (n..2n-1), from
    the two rooms' compiled geoms (tuples, the same object order)."""
    r, l_ = CompiledGeoms(*remote), CompiledGeoms(*local)
    return CompiledGeoms(np.concatenate([r.kind, l_.kind]), np.concatenate([r.rot, l_.rot]),
                         np.concatenate([r.off, l_.off]), np.concatenate([r.size, l_.size]),
                         np.concatenate([r.start, l_.start[1:] + r.start[-1]]))


@njit(cache=True)
def bone_points_into(pos, Rw, pint, pdat, out):
    """World positions out (K, 3) of the bone points in the pose pos (J, 3) / Rw (J, 3, 3):
    pos[joint] + Rw[joint] @ offset."""
    for k in range(pint.shape[0]):
        j = pint[k, 0]
        for a in range(3):
            out[k, a] = (pos[j, a] + Rw[j, a, 0] * pdat[k, 0] + Rw[j, a, 1] * pdat[k, 1]
                         + Rw[j, a, 2] * pdat[k, 2])


@njit(cache=True, inline="always")
def _user_sd(pos_user, Rw_user, pint, pdat, k, G, c):
    """Signed distance (m) of bone point k in the user's pose to object c of G (a local one)."""
    j = pint[k, 0]
    u0 = (pos_user[j, 0] + Rw_user[j, 0, 0] * pdat[k, 0] + Rw_user[j, 0, 1] * pdat[k, 1]
          + Rw_user[j, 0, 2] * pdat[k, 2])
    u1 = (pos_user[j, 1] + Rw_user[j, 1, 0] * pdat[k, 0] + Rw_user[j, 1, 1] * pdat[k, 1]
          + Rw_user[j, 1, 2] * pdat[k, 2])
    u2 = (pos_user[j, 2] + Rw_user[j, 2, 0] * pdat[k, 0] + Rw_user[j, 2, 1] * pdat[k, 1]
          + Rw_user[j, 2, 2] * pdat[k, 2])
    return _object_sd(G, c, u0, u1, u2)


@njit(cache=True, inline="always")
def _near_objects(pts, sel, bounds):
    """Indices (ascending) of the objects whose bounds overlap the bounding box of the points
    pts[k] with sel[k]."""
    plo = np.full(3, np.inf)
    phi = np.full(3, -np.inf)
    for k in range(pts.shape[0]):
        if sel[k]:
            for a in range(3):
                plo[a] = min(plo[a], pts[k, a])
                phi[a] = max(phi[a], pts[k, a])
    return overlapping(plo, phi, bounds)


@njit(cache=True, inline="always")
def overlapping(lo, hi, bounds):
    """Indices (ascending) of the boxes bounds (n, 2, 3) that overlap the box lo..hi (3,)."""
    out = np.empty(bounds.shape[0], dtype=np.int64)
    n = 0
    for c in range(bounds.shape[0]):
        if (bounds[c, 0, 0] <= hi[0] and bounds[c, 1, 0] >= lo[0] and bounds[c, 0, 1] <= hi[1]
                and bounds[c, 1, 1] >= lo[1] and bounds[c, 0, 2] <= hi[2]
                and bounds[c, 1, 2] >= lo[2]):
            out[n] = c
            n += 1
    return out[:n]


@njit(cache=True, inline="always")
def _inside(pts, k, bounds, c):
    """Bone point k within object c's grown bounds."""
    return (pts[k, 0] >= bounds[c, 0, 0] and pts[k, 0] <= bounds[c, 1, 0]
            and pts[k, 1] >= bounds[c, 0, 1] and pts[k, 1] <= bounds[c, 1, 1]
            and pts[k, 2] >= bounds[c, 0, 2] and pts[k, 2] <= bounds[c, 1, 2])


@njit(cache=True)
def cutting_mask(pos, Rw, pos_user, Rw_user, pint, pdat, bounds, kind, rot, off, size, start,
                 eps, x_clear, pts, prev, lead_scale, lead_max, disp):
    """Bit l (1 << l) set for each limb l whose bone points in the pose pos / Rw (into pts
    (K, 3)) cut a remote object by more than eps (m) beyond the wanted clearance
    min(need + lead, the user's own signed distance to the same local object at the same bone
    point); CARRY_BIT set if x_clear (4, 6) is not all zero. The lead: disp (K, 3) (out) =
    lead_scale (pts - prev), the points' motion over the lead time, prev (K, 3) the previous
    frame's points (then set to pts; lead_scale 0 without one), lead = min(lead_max, |disp|)
    here (an upper bound of the approach the hinges use). bounds: the remote bounds grown by
    need.max() + lead_max."""
    G = (kind, rot, off, size, start)
    n = bounds.shape[0]
    bone_points_into(pos, Rw, pint, pdat, pts)
    K = pts.shape[0]
    lead = np.empty(K)
    for k in range(K):
        for a in range(3):
            disp[k, a] = lead_scale * (pts[k, a] - prev[k, a])
            prev[k, a] = pts[k, a]
        lead[k] = min(lead_max, np.sqrt(disp[k, 0] ** 2 + disp[k, 1] ** 2 + disp[k, 2] ** 2))
    mask = 0
    for i in range(x_clear.shape[0]):
        for j in range(x_clear.shape[1]):
            if x_clear[i, j] != 0.0:
                mask = CARRY_BIT
    every = np.ones(K, dtype=np.bool_)
    for c in _near_objects(pts, every, bounds):
        for k in range(K):
            bit = 1 << pint[k, 1]
            if mask & bit or not _inside(pts, k, bounds, c):
                continue
            sd = _object_sd(G, c, pts[k, 0], pts[k, 1], pts[k, 2])
            need = pdat[k, 3] + lead[k]
            if need - sd <= eps:
                continue
            if min(need, _user_sd(pos_user, Rw_user, pint, pdat, k, G, n + c)) - sd > eps:
                mask |= bit
    return mask


@njit(cache=True)
def hinges_into(pts, pos_user, Rw_user, pint, pdat, limbs, window, bounds, kind, rot, off, size,
                start, h, disp, lead_max):
    """The linearised clearance hinges at the bone points pts (K, 3) of the limbs with
    limbs[l] True: (idx (H,) the bone point, nrm (H, 3) the remote object's outward normal
    there (forward differences of step h, m), b (H,) = excess + nrm . p, excess (H,) = want - sd)
    for every (object, point) pair with want + window > sd, want = min(need + lead, the user's
    own signed distance at the same point to the same local object), lead = min(lead_max,
    max(0, -nrm . disp)) the point's approach over the lead time (disp (K, 3), m); object by
    object (ascending), points ascending in each. bounds: the remote bounds grown by
    need.max() + window + lead_max."""
    G = (kind, rot, off, size, start)
    n = bounds.shape[0]
    K = pts.shape[0]
    sel = np.empty(K, dtype=np.bool_)
    for k in range(K):
        sel[k] = limbs[pint[k, 1]]
    near = _near_objects(pts, sel, bounds)
    cap = K * near.shape[0]
    idx = np.empty(cap, dtype=np.int64)
    nrm = np.empty((cap, 3))
    b = np.empty(cap)
    excess = np.empty(cap)
    H = 0
    for c in near:
        for k in range(K):
            if not sel[k] or not _inside(pts, k, bounds, c):
                continue
            p0, p1, p2 = pts[k, 0], pts[k, 1], pts[k, 2]
            sd = _object_sd(G, c, p0, p1, p2)
            d0, d1, d2 = disp[k, 0], disp[k, 1], disp[k, 2]
            reach = min(lead_max, np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
            if pdat[k, 3] + reach + window - sd <= 0.0:
                continue
            g0 = (_object_sd(G, c, p0 + h, p1, p2) - sd) / h
            g1 = (_object_sd(G, c, p0, p1 + h, p2) - sd) / h
            g2 = (_object_sd(G, c, p0, p1, p2 + h) - sd) / h
            nn = np.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
            if nn > 1e-9:
                g0, g1, g2 = g0 / nn, g1 / nn, g2 / nn
            else:
                g0, g1, g2 = 0.0, 0.0, 1.0
            need = pdat[k, 3] + min(lead_max, max(0.0, -(g0 * d0 + g1 * d1 + g2 * d2)))
            if need + window - sd <= 0.0:
                continue
            ex = min(need, _user_sd(pos_user, Rw_user, pint, pdat, k, G, n + c)) - sd
            if ex + window <= 0.0:
                continue
            idx[H] = k
            nrm[H, 0], nrm[H, 1], nrm[H, 2] = g0, g1, g2
            excess[H] = ex
            b[H] = ex + (g0 * p0 + g1 * p1 + g2 * p2)
            H += 1
    return idx[:H], nrm[:H], b[:H], excess[:H]
