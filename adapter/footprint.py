"""Footsteps kept off the remote furniture's footprints (beyond the paper, issue #16).

The feet follow the floor map F_P (Sec. 5.1) wherever the closest object does not matter
(omega ~ 0). F_P is a 2-D warp fitted to the room's and the footprints' corners; it does not
keep distances near a piece that turned or moved: a user turning in place 0.30 m in front of
chair_1 lands the avatar 0.15 m in front of the chair turned by 90 deg, and the shins go into
its seat (office, size 0, chair_1 yaw -90 / +90 deg: 2.5 / 2.0 cm, 33 / 15 collision frames).

Each foot's F_P target (and, with ``footprint_root``, the root's) is kept about as far from
every piece's remote footprint as the user's joint is from the same piece's local one, up to
``footprint_margin``. A footprint is the piece's bounding rectangle in its own frame
(``SceneObject.footprint_box``), sd the 2-D signed distance to it (m, negative inside),
s_u = sd(user xy, local footprint), s_t = sd(target xy, remote footprint). The target moves to
the remote distance

    s' = r + g(s_t - r),   r = min(footprint_margin, s_u - h)  (the corner rounded),

g(x) = 0 for x <= -h, x for x >= h, 2h (tau^3 - tau^4 / 2) in between (tau = (x + h) / 2h): a
C2 ramp (g' = smoothstep), so a target brushing the zone moves without a kink in its path
(no acceleration spike: the root residual reads that), one deep inside ends exactly r out, and
a target at least the user's own distance out is left alone (s_t >= r + h): an identical room
is unchanged. h is ``FOOTPRINT_SOFT_M`` for the feet, ``FOOTPRINT_SOFT_ROOT_M`` for the root.
The min is rounded over MARGIN_SOFT_M (r = s_u - h - g(s_u - h - margin)), so r too is C2 in
the user's distance: a hard min kinks the path where a user walking up to a piece passes
margin + h (measured at chair_1 yaw +90: a 0.5 m/s jump of the root's velocity there).

The move is along the ray from the footprint's core (its deepest points: the centre of a
square, the middle segment of a long rectangle) through the target, not to the nearest point:
that direction is continuous everywhere except on the core itself (inside the footprint the
nearest side flips across the medial axis, and no continuous outward push of a convex region's
interior exists), and round a corner it turns about the core instead of the corner, so a target
passing a corner close by is not swung round it faster than it moves (measured at chair_1 yaw
+90: jerk 61.4 vs 62.3 m/s^3 with the nearest point). The correction (target moved less the
F_P target) changes by less than ``footprint_rate`` m/s (8 mm a frame at 120 fps; a smooth
saturation of the step, not a clip, whose start and end would kink the path): a target that
crosses a core, or a piece moving under a foot, slides instead of jumping.

Where it applies: weight w = smoothstep(s_u / FOOTPRINT_FADE_M), so a foot the user puts on or
inside a local footprint (onto a stool, under a table) keeps the mapping, fading in as it
leaves; the root's weight is also multiplied by both feet's, so a user standing at a table with
the feet under its top keeps the mapping of the root too. Pieces are applied in order, each to
the target the previous ones left; where two pieces stand closer remotely than the user's
clearances allow, the correction is then scaled back to the largest part that leaves every
piece at least min(its r, the F_P target's distance): a push never takes a target nearer
another piece than F_P put it (held-out room 6, sofa and stool 0.84 m apart locally, ~0.15 m
remotely: the stool's push took a thigh 9.9 cm into the sofa).

Glossary: ``rects`` (n, 6) per object: centre x, y, unit axis u (x, y), half extents along u
and along v = (-u_y, u_x), m; ``joints`` (K,) rows of the 5 key-joint targets pushed (3, 4 the
feet, then 0 the root); ``corr`` (K, 2) the last corrections, m.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

__all__ = ["FOOTPRINT_FADE_M", "FOOTPRINT_SOFT_M", "FOOTPRINT_SOFT_ROOT_M", "Footprints",
           "footprint_push_into", "footprint_rects", "rect_sd"]

#: m: the push fades in over this much of the user's own footprint clearance (smoothstep)
FOOTPRINT_FADE_M = 0.05
#: m: half-width of the rounding of r = min(margin, s_u - h) (a kink there is a kink in time
#: as the user walks up to a piece: measured at chair_1 yaw +90, a 0.5 m/s root velocity jump)
MARGIN_SOFT_M = 0.1
#: m: half-width h of the C2 ramp g of the feet's push (they keep their clearance less h)
FOOTPRINT_SOFT_M = 0.02
#: m: the root's h: wider, the pelvis carries the body's mass and moves every joint (demo:
#: root residual p95 1.79 / 1.55 / 1.54 N/kg and joint step beyond the user's 10.5 / 10.2 /
#: 8.7 mm with 0.02 / 0.05 / 0.08; 0.1 let a shin 1.1 cm into chair_1 at yaw -90)
FOOTPRINT_SOFT_ROOT_M = 0.08


def footprint_rects(objects: list[Any]) -> np.ndarray:
    """Footprint rectangles (n, 6) of scene objects (see the module glossary).

    ``footprint_box()`` (the bounding rectangle in the object's own frame) when the object has
    one, else the xy of its ``aabb``.
    """
    out = np.zeros((len(objects), 6))
    for k, o in enumerate(objects):
        box = getattr(o, "footprint_box", None)
        if box is not None:
            c = np.asarray(box(), dtype=float).reshape(4, 2)
        else:
            lo, hi = np.asarray(o.aabb, dtype=float)[:, :2]
            c = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
        e1, e3 = c[1] - c[0], c[3] - c[0]
        a, b = float(np.hypot(*e1)), float(np.hypot(*e3))
        u = e1 / a if a > 1e-12 else np.array([1.0, 0.0])
        out[k] = (*c.mean(axis=0), *u, 0.5 * a, 0.5 * b)
    return out


@njit(cache=True)
def _rect_local(px, py, rect):
    """(x, y) of a point in the frame of rect (centre, u, v)."""
    dx, dy = px - rect[0], py - rect[1]
    return dx * rect[2] + dy * rect[3], -dx * rect[3] + dy * rect[2]


@njit(cache=True)
def _rect_sd(px, py, rect):
    """2-D signed distance (m) of (px, py) to rect (negative inside)."""
    x, y = _rect_local(px, py, rect)
    return _rect_sd_local(x, y, rect[4], rect[5])


def rect_sd(P: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Signed distances (M, n) of xy points P (M, 2) to footprint rectangles (n, 6), m."""
    P = np.ascontiguousarray(P, dtype=float).reshape(-1, 2)
    out = np.empty((P.shape[0], rects.shape[0]))
    _rect_sd_into(P, np.ascontiguousarray(rects, dtype=float), out)
    return out


@njit(cache=True)
def _rect_sd_into(P, rects, out):
    for i in range(P.shape[0]):
        for k in range(rects.shape[0]):
            out[i, k] = _rect_sd(P[i, 0], P[i, 1], rects[k])


@njit(cache=True)
def _fade(su, fade):
    """smoothstep(su / fade) on [0, 1]: 0 on or inside a footprint, 1 from ``fade`` m out."""
    t = min(max(su / fade, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


@njit(cache=True)
def _soft(x, h):
    """g(x): 0 below -h, x above h, in between 2h (tau^3 - tau^4 / 2), tau = (x + h) / 2h:
    C2 (g' = smoothstep(tau)), g >= max(x, 0), g(0) = 3h / 16."""
    if x <= -h:
        return 0.0
    if x >= h:
        return x
    t = (x + h) / (2.0 * h)
    return 2.0 * h * t * t * t * (1.0 - 0.5 * t)


@njit(cache=True)
def _rect_sd_local(x, y, a, b):
    """Signed distance (m) of (x, y) in a rect's frame to the rect of half extents (a, b)."""
    ex, ey = abs(x) - a, abs(y) - b
    if ex > 0.0 or ey > 0.0:
        ox, oy = max(ex, 0.0), max(ey, 0.0)
        return math.sqrt(ox * ox + oy * oy)
    return max(ex, ey)


@njit(cache=True)
def _push_one(tx, ty, rect, limit, h):
    """(dx, dy): the move of target (tx, ty) along the ray from the rect's core (module doc)
    to the distance r + g(s_t - r) of the rect, r = limit - h; (0, 0) when it is already
    ``limit`` away (compared as given: a target as far as the user's joint is not moved)."""
    a, b = rect[4], rect[5]
    x, y = _rect_local(tx, ty, rect)
    s = _rect_sd_local(x, y, a, b)
    if s >= limit:
        return 0.0, 0.0
    r = limit - h
    goal = r + _soft(s - r, h)
    # the core: the segment of the points deepest inside (a point when a == b)
    if a >= b:
        qx, qy = min(max(x, b - a), a - b), 0.0
    else:
        qx, qy = 0.0, min(max(y, a - b), b - a)
    ux, uy = x - qx, y - qy
    n = math.sqrt(ux * ux + uy * uy)
    if n < 1e-12:  # on the core: any direction; the short axis
        ux, uy = (0.0, 1.0) if a >= b else (1.0, 0.0)
    else:
        ux, uy = ux / n, uy / n
    # sd along the ray q + t u is non-decreasing (-min(a, b) at q, convex): bisect for goal
    lo, hi = 0.0, n + goal + a + b
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _rect_sd_local(qx + mid * ux, qy + mid * uy, a, b) < goal:
            lo = mid
        else:
            hi = mid
    t = 0.5 * (lo + hi)
    wx, wy = qx + t * ux - x, qy + t * uy - y  # in the rect's frame: back to the world's
    return wx * rect[2] - wy * rect[3], wx * rect[3] + wy * rect[2]


@njit(cache=True)
def _undercuts(px, py, remote, need):
    """True if (px, py) is nearer some remote footprint k than need[k] (less 1e-9 m)."""
    for k in range(remote.shape[0]):
        if _rect_sd(px, py, remote[k]) < need[k] - 1e-9:
            return True
    return False


@njit(cache=True)
def _keep_clear(x0, y0, cx, cy, remote, need):
    """The largest lam in [0, 1] (bisection, 1e-6) with x0 + lam c undercutting no piece."""
    if not _undercuts(x0 + cx, y0 + cy, remote, need):
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        if _undercuts(x0 + mid * cx, y0 + mid * cy, remote, need):
            hi = mid
        else:
            lo = mid
    return lo


@njit(cache=True)
def footprint_push_into(user_xy, targets, joints, local, remote, margin, margin_soft, fade, h,
                        h_root, max_step, started, corr):
    """Push the targets' xy (5, 3) rows ``joints`` (in place) off the remote footprints.

    user_xy (K, 2) the user's joints (the feet first when the root, row 0, is pushed too);
    local / remote (n, 6) footprint rectangles; margin, margin_soft (the rounding of
    r = min(margin, s_u - h)), fade, h (feet), h_root (m); max_step
    (m) the most a correction changes from the last one (corr, K x 2, in/out) when
    ``started``. Objects are applied in order, each to the target the previous ones left.
    """
    n = local.shape[0]
    need = np.empty(n)  # each piece's clearance the push must not undercut (-inf: none)
    for j in range(joints.shape[0]):
        row = joints[j]
        x0, y0 = targets[row, 0], targets[row, 1]
        tx, ty = x0, y0
        for k in range(n):
            need[k] = -np.inf
            su = _rect_sd(user_xy[j, 0], user_xy[j, 1], local[k])
            if su <= 0.0:
                continue
            w = _fade(su, fade)
            if row == 0:  # the root: only where both feet are pushed too
                for f in range(2):
                    w *= _fade(_rect_sd(user_xy[f, 0], user_xy[f, 1], local[k]), fade)
            if w <= 0.0:
                continue
            hj = h_root if row == 0 else h
            # r = min(margin, su - hj), the corner rounded (C2): r as smooth in time as su
            r = su - hj - _soft(su - hj - margin, margin_soft)
            need[k] = min(r, _rect_sd(x0, y0, remote[k]))
            dx, dy = _push_one(tx, ty, remote[k], min(r + hj, su), hj)
            tx += w * dx
            ty += w * dy
        # two pieces closer remotely than the user's clearances allow: the later push may have
        # taken the target into an earlier piece's zone; keep the largest part of the
        # correction that leaves every piece at least its F_P clearance (or its own r)
        lam = _keep_clear(x0, y0, tx - x0, ty - y0, remote, need)
        tx, ty = x0 + lam * (tx - x0), y0 + lam * (ty - y0)
        cx, cy = tx - x0, ty - y0
        if started:
            ex, ey = cx - corr[j, 0], cy - corr[j, 1]
            e = math.sqrt(ex * ex + ey * ey)
            if e > 0.0:
                # a smooth saturation of the step, e / (1 + (e / max)^4)^(1/4) < max: the
                # correction's speed stays a smooth function of the wanted one (a clip would
                # kink it as it starts and stops acting)
                x4 = (e / max_step) ** 4
                f = 1.0 / math.sqrt(math.sqrt(1.0 + x4))
                cx, cy = corr[j, 0] + f * ex, corr[j, 1] + f * ey
        corr[j, 0], corr[j, 1] = cx, cy
        targets[row, 0] = x0 + cx
        targets[row, 1] = y0 + cy


class Footprints:
    """The footprint push of one adapter, built once from the two rooms' objects (same order).

    ``__call__(key_pos, targets_P, dt)`` moves the F_P targets of the feet (and the root with
    ``footprint_root``) in place; ``reset`` forgets the last corrections (a new stream, an
    accepted teleport). Off (nothing moves) with ``footprint_margin`` 0, the paper.
    """

    def __init__(self, cfg: Any, local_objects: list[Any], remote_objects: list[Any]) -> None:
        self.margin = float(cfg.footprint_margin)
        self.rate = float(cfg.footprint_rate)
        self.on = self.margin > 0 and len(local_objects) > 0
        self.local = np.ascontiguousarray(footprint_rects(local_objects))
        self.remote = np.ascontiguousarray(footprint_rects(remote_objects))
        rows = [3, 4] + ([0] if cfg.footprint_root else [])
        self.joints = np.array(rows, dtype=np.int64)
        self.corr = np.zeros((len(rows), 2))
        self._user = np.zeros((len(rows), 2))
        self.started = False

    def reset(self) -> None:
        """Forget the last corrections (the next frame is not rate-limited)."""
        self.corr[:] = 0.0
        self.started = False

    def __call__(self, key_pos: np.ndarray, targets_P: np.ndarray, dt: float) -> None:
        """Move targets_P (5, 3) rows of the pushed joints, from the user's key joints key_pos
        (5, 3) m, frame step dt (s)."""
        if not self.on:
            return
        self._user[:] = key_pos[self.joints, :2]
        footprint_push_into(self._user, targets_P, self.joints, self.local, self.remote,
                            self.margin, MARGIN_SOFT_M, FOOTPRINT_FADE_M, FOOTPRINT_SOFT_M,
                            FOOTPRINT_SOFT_ROOT_M, self.rate * dt, self.started, self.corr)
        self.started = True
