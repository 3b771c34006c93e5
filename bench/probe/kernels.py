"""The probe's pair pruning, compiled (numba): which avatar/furniture geom pairs of a chunk of
frames the exact depth (bench.probe.depth) and the distance pass (bench.probe.probe) look at.

Both tests are the numpy ones of those modules written as scalar loops over (frame, avatar geom,
furniture geom): bounding spheres first, then the bounding boxes in the furniture geom's frame
(``ExactDepth.separation``: the boxes' distance when apart, minus their least overlap when not).
In numpy each chunk built (frames x geoms x furniture x 3) temporaries (~14 ms of the ~37 ms of a
2048-frame chunk's depths); here a pair costs a few flops unless its spheres meet. A pruned pair
is one the exact computation would give zero depth or a distance no nearer than the best, so
the probe's numbers do not depend on these loops (tests/bench/probe/test_probe_bounds.py).

Glossary: n frames, G avatar geoms, Jf furniture geoms; ``gx`` (n, G, 3) avatar geom centres,
``gm`` (n, G, 9) their row-major rotations (MuJoCo's geom_xpos / geom_xmat); ``fpos`` (Jf, 3),
``frot`` (Jf, 3, 3) the furniture geom poses, ``flo`` / ``fhi`` (Jf, 3) their boxes in their
frames; ``ext`` (G, 3) and ``rad`` (G,) the avatar shapes as a dilated box core (m).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import adapter  # noqa: F401 - first: numba's cache folder keyed by the adapter's source

__all__ = ["box_separations", "depth_candidates", "distance_candidates"]


@njit(cache=True, inline="always")
def _box_separation(gx, gm, t, g, fpos, frot, flo, fhi, j, ext, rad):
    """ExactDepth.separation of avatar geom g at frame t and furniture geom j (m)."""
    worst = -math.inf
    sq = 0.0
    for a in range(3):  # centre and half-width of the avatar geom's box along axis a of j
        c = ((gx[t, g, 0] - fpos[j, 0]) * frot[j, 0, a] + (gx[t, g, 1] - fpos[j, 1]) * frot[j, 1, a]
             + (gx[t, g, 2] - fpos[j, 2]) * frot[j, 2, a])
        e = rad[g]
        for k in range(3):  # column k of the avatar axes, component a in j's frame
            r = (frot[j, 0, a] * gm[t, g, k] + frot[j, 1, a] * gm[t, g, 3 + k]
                 + frot[j, 2, a] * gm[t, g, 6 + k])
            e += abs(r) * ext[g, k]
        gap = max(flo[j, a] - (c + e), (c - e) - fhi[j, a])
        worst = max(worst, gap)
        if gap > 0.0:
            sq += gap * gap
    return math.sqrt(sq) if worst > 0.0 else worst


@njit(cache=True)
def box_separations(gx, gm, t, g, j, fpos, frot, flo, fhi, ext, rad):
    """(N,) box separations (m) of the pairs (frame t[i], avatar geom g[i], furniture j[i])."""
    out = np.empty(len(t))
    for i in range(len(t)):
        out[i] = _box_separation(gx, gm, t[i], g[i], fpos, frot, flo, fhi, j[i], ext, rad)
    return out


@njit(cache=True)
def depth_candidates(gx, gm, fpos, frot, frb, flo, fhi, arb, ext, rad, tol):
    """(f, g, j) int arrays of the pairs that may penetrate, in (frame, geom, furniture) order:
    bounding spheres overlapping (``|x_g - x_j|^2 < (rb_g + rb_j)^2``) and boxes no farther
    apart than ``tol`` (m)."""
    n, G = gx.shape[0], gx.shape[1]
    J = fpos.shape[0]
    rows = np.empty((1024, 3), np.int64)
    m = 0
    for t in range(n):
        for g in range(G):
            for j in range(J):
                d0 = gx[t, g, 0] - fpos[j, 0]
                d1 = gx[t, g, 1] - fpos[j, 1]
                d2 = gx[t, g, 2] - fpos[j, 2]
                reach = arb[g] + frb[j]
                if d0 * d0 + d1 * d1 + d2 * d2 >= reach * reach:
                    continue
                if _box_separation(gx, gm, t, g, fpos, frot, flo, fhi, j, ext, rad) >= tol:
                    continue
                if m == len(rows):
                    rows = _grow(rows)
                rows[m, 0], rows[m, 1], rows[m, 2] = t, g, j
                m += 1
    return rows[:m, 0].copy(), rows[:m, 1].copy(), rows[:m, 2].copy()


@njit(cache=True)
def _grow(a):
    """``a`` (n, ...) in an array of twice the rows."""
    out = np.empty((2 * a.shape[0],) + a.shape[1:], a.dtype)
    out[:a.shape[0]] = a
    return out


@njit(cache=True)
def distance_candidates(gx, gm, kl, keys, cols, fpos, frot, frb, flo, fhi, arb, ext, rad,
                        key_dist, margin, dm, tol):
    """The distance pass's pairs of key geoms ``kl`` (local avatar geom indices; ``keys`` their
    key joint) and furniture geoms (``cols`` their object), grouped by (frame, key joint, object)
    in that order and nearest first by their lower bound within a group.

    A pair is listed when its group is not already within ``margin`` by the contacts
    (``key_dist`` (n, 5, n_objects)) and its lower bound, max(sphere gap, box separation) - tol,
    is below ``dm``. Returns (t, geom, furniture, bound, group start) arrays; group s spans
    rows start[s]:start[s + 1] (the last entry is the row count)."""
    n = gx.shape[0]
    K, J = kl.shape[0], fpos.shape[0]
    n_obj = key_dist.shape[2]
    rows = np.empty((1024, 3), np.int64)  # (t, geom, furniture)
    bound = np.empty(1024)
    starts = np.empty(n * 5 * max(n_obj, 1) + 1, np.int64)
    m = 0
    n_groups = 0
    for t in range(n):
        for k in range(5):
            for c in range(n_obj):
                if key_dist[t, k, c] < margin:
                    continue
                first = m
                for i in range(K):
                    if keys[i] != k:
                        continue
                    g = kl[i]
                    for j in range(J):
                        if cols[j] != c:
                            continue
                        d0 = gx[t, g, 0] - fpos[j, 0]
                        d1 = gx[t, g, 1] - fpos[j, 1]
                        d2 = gx[t, g, 2] - fpos[j, 2]
                        gap = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - arb[g] - frb[j]
                        if gap >= dm:
                            continue
                        sep = _box_separation(gx, gm, t, g, fpos, frot, flo, fhi, j, ext, rad)
                        lb = max(gap, sep) - tol
                        if lb >= dm:
                            continue
                        if m == len(bound):
                            rows, bound = _grow(rows), _grow(bound)
                        # insertion into the group, nearest first (stable for equal bounds)
                        q = m
                        while q > first and bound[q - 1] > lb:
                            rows[q] = rows[q - 1]
                            bound[q] = bound[q - 1]
                            q -= 1
                        rows[q, 0], rows[q, 1], rows[q, 2], bound[q] = t, g, j, lb
                        m += 1
                if m > first:
                    starts[n_groups] = first
                    n_groups += 1
    starts[n_groups] = m
    return (rows[:m, 0].copy(), rows[:m, 1].copy(), rows[:m, 2].copy(), bound[:m].copy(),
            starts[:n_groups + 1].copy())
