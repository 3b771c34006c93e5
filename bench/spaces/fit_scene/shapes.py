"""Furniture shapes under contacts: rectangles, resolution against the body, cushions, legs,
control points, clusters, obstacles."""

from __future__ import annotations

import numpy as np

from bench.spaces.fit_scene.body import _Body
from bench.spaces.fit_scene.model import BoxGeom, FitConfig, FittedObject
from metrics import CONTACT_DIST_M


def _frame_of(points_xy: np.ndarray, fallback: np.ndarray) -> float:
    """Yaw of the principal direction of xy points (or of ``fallback`` points)."""
    P = points_xy if np.ptp(points_xy, axis=0).max() > 0.3 else fallback
    P = P - P.mean(axis=0)
    if len(P) < 2 or np.abs(P).max() < 1e-6:
        return 0.0
    _, _, vt = np.linalg.svd(P, full_matrices=False)
    return float(np.arctan2(vt[0, 1], vt[0, 0]))


def _rect(points_xy: np.ndarray, yaw: float, margin: float, min_size: float = 0.3
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre xy, lo, hi) of the rectangle in the yaw frame around points, grown by margin."""
    c, s = np.cos(yaw), np.sin(yaw)
    R2 = np.array([[c, -s], [s, c]])
    q = points_xy @ R2
    lo, hi = q.min(axis=0) - margin, q.max(axis=0) + margin
    grow = np.maximum(min_size - (hi - lo), 0) / 2
    lo, hi = lo - grow, hi + grow
    mid = (lo + hi) / 2
    return R2 @ mid, lo - mid, hi - mid


def _resolve(obj: FittedObject, body: _Body, keep: np.ndarray, cfg: FitConfig,
             frames_ok: np.ndarray | None = None, max_iter: int = 60,
             points_ok: np.ndarray | None = None) -> bool:
    """Shrink the object's geoms face by face until no body point is deeper than the tolerance.

    ``keep`` (K, 2) world xy contact points stay at least 1 cm inside the top geom's footprint.
    Points in ``frames_ok`` (bool over frames) are not checked (not needed for contact frames,
    whose points lie above the surface by construction), nor those of ``points_ok`` (F, N) bool
    (a seated pelvis sinking into its own seat). Returns False if it could not.
    """
    skip = body.skip if frames_ok is None else (body.skip | frames_ok)
    use = np.broadcast_to(~skip[:, None], body.points.shape[:2])
    if points_ok is not None:
        use = use & ~points_ok
    P = body.points[use]
    rad = np.broadcast_to(body.radius, body.points.shape[:2])[use]
    bb = np.stack([P.min(axis=0), P.max(axis=0)])
    R = obj.rot()
    keep_l = (np.concatenate([keep, np.zeros((len(keep), 1))], axis=1)
              - [*obj.center, 0.0]) @ R if len(keep) else np.zeros((0, 3))
    for _ in range(max_iter):
        lo_w = np.min(obj.footprint(), axis=0) - 0.1
        hi_w = np.max(obj.footprint(), axis=0) + 0.1
        m_near = np.all((P[:, :2] >= np.maximum(lo_w, bb[0, :2])) & (P[:, :2] <= hi_w), axis=1)
        near, r_near = P[m_near], rad[m_near]
        if len(near) == 0:
            return True
        d = obj.signed_distance(near) - r_near  # a body sphere of radius r inside by -d
        m_bad = d < -cfg.penetration_tol
        bad, r_bad = near[m_bad], r_near[m_bad]
        if len(bad) == 0:
            return True
        q = (bad - [*obj.center, 0.0]) @ R
        # the deepest offending sphere, in the geom it is most inside
        best = None
        for gi, g in enumerate(obj.geoms):
            qq = np.abs(q - g.pos) - g.half - r_bad[:, None]
            inside = qq.max(axis=1) < -cfg.penetration_tol
            if not inside.any():
                continue
            k = np.argmin(qq[inside].max(axis=1))
            p, rp = q[inside][k], r_bad[inside][k]
            for ax in (0, 1):
                for sign in (-1.0, 1.0):
                    face = g.pos[ax] + sign * g.half[ax]
                    new_face = p[ax] - sign * (cfg.penetration_tol + 0.005 + rp)
                    cut = abs(face - new_face)
                    lo = g.pos[ax] - g.half[ax]
                    hi = g.pos[ax] + g.half[ax]
                    lo, hi = (lo, new_face) if sign > 0 else (new_face, hi)
                    if hi - lo < 0.05:
                        continue
                    if gi == 0 and len(keep_l) and (
                            (keep_l[:, ax] < lo + 0.01).any() or (keep_l[:, ax] > hi - 0.01).any()):
                        continue
                    if best is None or cut < best[0]:
                        best = (cut, gi, ax, lo, hi)
        if best is None:
            return False
        _, gi, ax, lo, hi = best
        g = obj.geoms[gi]
        pos, half = g.pos.copy(), g.half.copy()
        pos[ax], half[ax] = (lo + hi) / 2, (hi - lo) / 2
        obj.geoms[gi] = BoxGeom(g.name, pos, half)
        if gi == 0 and obj.kind == "table":
            _table_legs(obj)
    return False


def _cushion(obj: FittedObject, body: _Body, keep: np.ndarray, cfg: FitConfig, n: int = 3,
             max_drop: float = 0.08, rest: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
    """Split a chair's seat (geom 0) into n x n cells, each lowered under the body volume that
    comes down onto it from above (sphere centres above the seat top; a thigh over the front
    edge, a heel), by at most ``max_drop``, leaving it ``cushion_sink`` deep in the cell (as into
    a cushion, within the probe's 1 cm). A cell the resting contact volume ``rest`` (frames (F,)
    bool, body point indices) comes within CONTACT_DIST_M of is never lowered: the key body
    rests on it (lowering it under a pelvis that tilts lower getting on and off would leave the
    resting pelvis above the seat, out of contact: 75_17). The cell under the contact points
    ``keep`` (K, 2) stays geom 0, named "seat". False if nothing was lowered."""
    g = obj.geoms[0]
    R = obj.rot()
    top = g.pos[2] + g.half[2]
    P = body.points[~body.skip]
    q = (P - [*obj.center, 0.0]) @ R  # (F, N, 3) object frame
    r = body.radius
    above = q[..., 2] > top - 0.5 * max_drop  # from above, or a little below the top
    edges = [np.linspace(g.pos[ax] - g.half[ax], g.pos[ax] + g.half[ax], n + 1) for ax in (0, 1)]
    cells: list[BoxGeom] = []
    lowered = False
    for i in range(n):
        for k in range(n):
            x0, x1, y0, y1 = edges[0][i], edges[0][i + 1], edges[1][k], edges[1][k + 1]
            dx = np.maximum(np.maximum(x0 - q[..., 0], q[..., 0] - x1), 0.0)
            dy = np.maximum(np.maximum(y0 - q[..., 1], q[..., 1] - y1), 0.0)
            d2 = dx * dx + dy * dy
            over = above & (d2 <= r * r)
            # lowest point of each sphere above the cell rectangle
            bottom = q[..., 2] - np.sqrt(np.maximum(r * r - d2, 0.0))
            low = float(np.where(over, bottom, np.inf).min())
            t = min(top, max(low + cfg.cushion_sink, top - max_drop))
            if rest is not None:
                f, idx = rest
                qr = q[f[~body.skip]][:, idx]
                rr = r[idx]
                ex = np.maximum(np.maximum(x0 - qr[..., 0], qr[..., 0] - x1), 0.0)
                ey = np.maximum(np.maximum(y0 - qr[..., 1], qr[..., 1] - y1), 0.0)
                e2 = ex * ex + ey * ey
                gap = np.sqrt(e2 + np.maximum(qr[..., 2] - top, 0.0) ** 2) - rr
                if qr.size and gap.min() < CONTACT_DIST_M:
                    t = top  # the key body rests on this cell
            lowered |= t < top - 1e-6
            cells.append(BoxGeom(f"cushion{i}{k}", np.array([(x0 + x1) / 2, (y0 + y1) / 2,
                                                             t - g.half[2]]),
                                 np.array([(x1 - x0) / 2, (y1 - y0) / 2, g.half[2]])))
    if not lowered:
        return False
    kc = ((np.array([*keep.mean(axis=0), 0.0]) - [*obj.center, 0.0]) @ R)[:2]
    i = int(np.clip(np.searchsorted(edges[0], kc[0]) - 1, 0, n - 1))
    k = int(np.clip(np.searchsorted(edges[1], kc[1]) - 1, 0, n - 1))
    main = cells.pop(i * n + k)
    obj.geoms[0:1] = [BoxGeom(g.name, main.pos, main.half), *cells]
    return True


def _table_legs(obj: FittedObject) -> None:
    """(Re)place four legs under the corners of the table top (geom 0)."""
    top = obj.geoms[0]
    z_under = top.pos[2] - top.half[2]
    legs = []
    for k, (sx, sy) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
        c = top.pos[:2] + np.array([sx, sy]) * (top.half[:2] - 0.03)
        legs.append(BoxGeom(f"leg{k}", np.array([c[0], c[1], z_under / 2]),
                            np.array([0.025, 0.025, z_under / 2])))
    obj.geoms[1:] = legs


def _box_cps(obj: FittedObject) -> list[np.ndarray]:
    """Object-frame control points: every geom's 8 corners, plus the top geom's top centre
    (each point once)."""
    pts = []
    for g in obj.geoms[:1] if obj.kind == "table" else obj.geoms:
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    pts.append(g.pos + g.half * np.array([sx, sy, sz]))
    top = obj.geoms[0]
    pts.append(top.pos + np.array([0, 0, top.half[2]]))
    if obj.kind == "table":
        pts += [np.array([g.pos[0], g.pos[1], 0.0]) for g in obj.geoms[1:]]
    if obj.kind == "chair":
        pts += [top.pos + top.half * np.array([sx, 0, 1]) for sx in (-1, 1)]
        pts += [top.pos + top.half * np.array([0, sy, 1]) for sy in (-1, 1)]
    out: list[np.ndarray] = []  # adjacent seat cells share corners: keep each point once
    for q in pts:
        if all(np.abs(q - o).max() > 1e-4 for o in out):
            out.append(q)
    return out


def _cluster(items: list, height_tol: float = 0.05, dist: float = 1.0) -> list[list]:
    """Group contacts by height and xy proximity (greedy, in order of height)."""
    groups: list[list] = []
    for it in sorted(items, key=lambda c: c.height):
        for g in groups:
            hmin = min(x.height for x in g)
            cen = np.concatenate([x.points for x in g]).mean(axis=0)
            if abs(it.height - hmin) < height_tol and np.linalg.norm(
                    it.points.mean(axis=0) - cen) < dist:
                g.append(it)
                break
        else:
            groups.append([it])
    return groups


def _obstacles(root_xy: np.ndarray, body: _Body, cfg: FitConfig,
               existing: list[FittedObject]) -> list[FittedObject]:
    """Two boxes either side of the path's middle, ``clearance`` from the pelvis path."""
    seg = np.linalg.norm(np.diff(root_xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    mid = s[-1] / 2
    i0, i1, im = (int(np.searchsorted(s, v)) for v in (mid - 0.5, mid + 0.5, mid))
    i1 = min(i1, len(s) - 1)
    d = root_xy[i1] - root_xy[i0]
    d = d / max(np.linalg.norm(d), 1e-9)
    n = np.array([-d[1], d[0]])
    yaw = float(np.arctan2(d[1], d[0]))
    half = np.array(cfg.obstacle_size) / 2
    out = []
    for side, label in ((1.0, "left"), (-1.0, "right")):
        def make(off: float, side: float = side, label: str = label) -> FittedObject:
            c = root_xy[im] + side * n * off
            return FittedObject(f"obstacle_{label}", "obstacle", c, yaw,
                                [BoxGeom("body", np.array([0, 0, half[2]]), half.copy())])

        def gap(off: float) -> float:
            P = np.concatenate([root_xy, np.zeros((len(root_xy), 1))], axis=1)
            P[:, 2] = 0.5 * cfg.obstacle_size[2]
            return float(make(off).signed_distance(P).min())

        a, b = 0.0, 5.0
        if gap(b) < cfg.clearance:
            continue
        for _ in range(50):  # bisection: gap(off) = clearance
            m = 0.5 * (a + b)
            if gap(m) < cfg.clearance:
                a = m
            else:
                b = m
        obj = make(b)
        clash = any(np.min(o.signed_distance(np.c_[obj.footprint(), np.full(4, 0.1)])) < 0.1
                    for o in existing)
        vol = obj.signed_distance(body.points[~body.skip].reshape(-1, 3)).reshape(
            -1, len(body.radius)) - body.radius
        if clash or vol.min() < 0.02:
            continue
        obj.cps = _box_cps(obj)
        out.append(obj)
    return out
