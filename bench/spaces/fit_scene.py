"""Fitted local scenes for real clips: furniture placed under the contacts a clip shows.

``fit_scene(motion) -> FitResult`` grounds the clip (floor = the lowest stance level), detects
sustained contacts and builds a local room in which they are real and the motion is collision-free:

- a foot held still above the floor (a stance on a raised surface, as in 03_01/03_02) -> a box
  whose top is the probe's sole depth (BodyShape.toe_clearance) below the lowest toe of those
  stances;
- a hand held still at surface height (0.45-1.3 m), away from the body -> a table top under it;
- the pelvis low and static (sitting) -> a chair whose seat top is ``volume_gap`` below the
  pelvis's body volume (the probe's pelvis capsules, bench.probe.avatar_model BodyShape);
- a walk or run over >= 1.5 m -> two obstacle boxes either side of the middle of the root path at
  ``clearance`` (horizontal distance from the pelvis path to the box, the corridor of Fig. 13).

Each piece of furniture is shrunk face by face until the clip's body volume (spheres along the
MuJoCo probe's capsule bones, same radii, see ``_Body``) is nowhere more than ``penetration_tol``
inside it (contact points are kept on it); a table top sits under the hand's volume (forearm and
hand capsules), not under the wrist joint. ``write_pair`` writes local.xml and
remote.xml (made by bench.spaces.variants: room 10 % larger, objects moved with it) with cp.NAME.K
sites and cp.floor.K (room corners + footprint corners) per mjcf_scenes/README.md, plus the
grounded clip and its labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.bvh import write_bvh
from adapter.motion.roles import KEY_JOINTS, roles_for
from adapter.motion.skeleton import Motion, end_site_positions, fk
from bench.clips.sanity import load_clip
from bench.clips.signals import runs, smoothed_speed
from bench.errors import BenchError
from bench.motion_gen.labels import Labels
from bench.probe.avatar_model import BodyShape, _bone_radii, _foot_geoms, _hand_tip
from bench.spaces.variants import make_variant


@dataclass(frozen=True)
class FitConfig:
    """Detection thresholds and furniture sizes (conventions of this bench, not the paper's)."""

    stance_speed: float = 0.3  # m/s, smoothed foot point speed below which it may be planted
    min_stance_s: float = 0.1
    foot_clearance: float = 0.02  # joint centres / End Sites sit this far above the ground
    raised_min: float = 0.10  # m, a stance this much above the floor stands on something
    hand_speed: float = 0.1  # m/s
    min_hand_s: float = 0.5
    hand_z: tuple[float, float] = (0.45, 1.3)  # m, surface heights a hand can rest on
    hand_reach_min: float = 0.2  # m, hand this far ahead of the pelvis (not a hanging arm)
    sit_ratio: float = 0.7  # pelvis below this fraction of its standing height ...
    sit_speed: float = 0.3  # ... and slower than this (m/s) = sitting
    min_sit_s: float = 0.3
    clearance: float = 0.35  # m, walking obstacles from the pelvis path
    obstacle_size: tuple[float, float, float] = (0.6, 0.6, 1.0)
    min_path: float = 1.5  # m of root travel for walking obstacles
    margin: float = 0.08  # m, furniture extends this beyond the contact points
    penetration_tol: float = 0.008  # m, body volume allowed this deep inside fitted furniture
    volume_gap: float = 0.004  # m, a fitted table top / seat below the resting body volume
    cushion_sink: float = 0.005  # m, body coming down onto a seat may sink this far into it
    room_margin: float = 1.0
    remote_scale: float = 1.1


@dataclass(frozen=True)
class BoxGeom:
    """A box geom in its object's frame: name suffix, centre (3,), half sizes (3,)."""

    name: str
    pos: np.ndarray
    half: np.ndarray


@dataclass
class FittedObject:
    """A fitted piece of furniture: world xy centre, yaw (rad), kind, box geoms (object frame)."""

    name: str
    kind: str
    center: np.ndarray  # (2,)
    yaw: float
    geoms: list[BoxGeom]
    cps: list[np.ndarray] = field(default_factory=list)  # object-frame control points

    def rot(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def signed_distance(self, P: np.ndarray) -> np.ndarray:
        """Exact signed distance (M,) of world points to the union of the boxes."""
        R = self.rot()
        q0 = (P - np.array([*self.center, 0.0])) @ R  # object frame
        out = np.full(len(P), np.inf)
        for g in self.geoms:
            q = np.abs(q0 - g.pos) - g.half
            d = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
            out = np.minimum(out, d)
        return out

    def footprint(self) -> np.ndarray:
        """(4, 2) world xy corners of the bounding rectangle (CCW)."""
        lo = np.min([g.pos[:2] - g.half[:2] for g in self.geoms], axis=0)
        hi = np.max([g.pos[:2] + g.half[:2] for g in self.geoms], axis=0)
        c = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        return self.center + c @ self.rot()[:2, :2].T

    @property
    def top_z(self) -> float:
        return float(max(g.pos[2] + g.half[2] for g in self.geoms))


@dataclass(frozen=True)
class Contact:
    """A detected sustained contact of key joint ``joint`` over frames start..end (inclusive)."""

    kind: str  # "foot" | "hand" | "seat"
    joint: str  # one of KEY_JOINTS
    start: int
    end: int
    height: float  # m above the floor: lowest contact point (foot, hand) or the pelvis (seat)
    points: np.ndarray  # (K, 2) xy of the contact points
    obj: str = ""


@dataclass
class FitResult:
    """The grounded clip, the applied floor shift (m), contacts and fitted furniture."""

    motion: Motion
    floor_shift: float
    contacts: list[Contact]
    objects: list[FittedObject]
    obstacle_clearance: float | None = None  # m, set when walking obstacles were placed
    notes: list[str] = field(default_factory=list)
    checked: np.ndarray | None = None  # (F,) frames checked for penetration (not around jumps)

    def labels(self) -> Labels:
        """Per-frame labels: contacts from the fit; action sit/step_up/touch/walk/idle."""
        F = len(self.motion)
        cont = [["", "", "", "", ""] for _ in range(F)]
        act = np.where(smoothed_speed(self.motion.root_pos[:, None], self.motion.fps)[:, 0] > 0.3,
                       "walk", "idle").astype(object)
        names = {"seat": "sit", "foot": "step_up", "hand": "touch"}
        for c in self.contacts:
            if not c.obj:
                continue
            k = KEY_JOINTS.index(c.joint)
            for f in range(c.start, c.end + 1):
                cont[f][k] = c.obj
            act[c.start:c.end + 1] = names[c.kind]
        return Labels(self.motion.fps, tuple(str(a) for a in act),
                      tuple(tuple(r) for r in cont))


# ----------------------------------------------------------------------------------------------




def _chain(skel: Any, top: int, bottom: int) -> list[int]:
    """Joints below ``top`` down to ``bottom`` (bones top -> ... -> bottom, by end joint)."""
    out = []
    j = bottom
    while j != top and j >= 0:
        out.append(j)
        j = int(skel.parents[j])
    return out[::-1]


class _Body:
    """FK of a clip once: joints + End Sites (F, N, 3), feet points per side, roles, and the
    body volume as the MuJoCo probe sees it: sphere centres along each capsule bone of
    bench.probe.avatar_model (BodyShape radii), spaced at most half a radius apart (so the union of
    spheres is within 0.03 r of the capsule), with their radii ``radius`` (N,)."""

    def __init__(self, motion: Motion, shape: BodyShape | None = None) -> None:

        self.motion = motion
        self.roles = r = roles_for(motion.skeleton)
        self.shape = shape = shape or BodyShape()
        sk = motion.skeleton
        pos, rot = fk(sk, motion.root_pos, motion.rotations)
        ends = end_site_positions(sk, rot, pos)
        self.pos = pos
        self.skip = np.zeros(len(motion), bool)  # frames not checked for penetration
        self.feet = []
        for s in (0, 1):
            js = [r.foot[s]] + ([r.toe[s]] if r.toe is not None else [])
            pts = [pos[:, j] for j in js] + [ends[j] for j in js if j in ends]
            self.feet.append(np.stack(pts, axis=1))
        radii = _bone_radii(sk, r, shape)
        pts = [pos] + [e[:, None] for e in ends.values()]
        rad = [np.zeros(sk.n_joints), np.zeros(len(ends))]
        owner: list[np.ndarray] = [np.full(sk.n_joints + len(ends), -1)]  # bone end joint
        for j, rj in radii.items():
            n = max(2, int(np.ceil(np.linalg.norm(sk.offsets[j]) / (0.5 * rj))) + 1)
            t = np.linspace(0.0, 1.0, n)
            a, b = pos[:, int(sk.parents[j])], pos[:, j]
            pts.append(a[:, None] + t[None, :, None] * (b - a)[:, None])
            rad.append(np.full(n, rj))
            owner.append(np.full(n, j))
        for s in (0, 1):  # hand capsules: wrist to fingers (bench.probe.avatar_model._hand_tip)
            tip = pos[:, r.hand[s]] + np.einsum("fab,b->fa", rot[:, r.hand[s]],
                                                _hand_tip(sk, r.hand[s], shape))
            t = np.linspace(0.0, 1.0, 5)
            h = pos[:, r.hand[s]]
            pts.append(h[:, None] + t[None, :, None] * (tip - h)[:, None])
            rad.append(np.full(5, shape.hand))
            owner.append(np.full(5, -2 - s))
        for s in (0, 1):  # foot boxes: a 5 x 3 x 2 grid on each box (bench.probe.avatar_model)
            toe = r.toe[s] if r.toe is not None else None
            for j, kw in _foot_geoms(sk, r.foot[s], toe, shape):
                w, x, y, z = kw["quat"]
                yaw = 2.0 * np.arctan2(z, w)
                Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                               [0.0, 0.0, 1.0]])
                g = np.stack(np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 3),
                                         [-1.0, 1.0], indexing="ij"), axis=-1).reshape(-1, 3)
                local = np.asarray(kw["pos"], float) + (g * np.asarray(kw["size"], float)) @ Rz.T
                pts.append(pos[:, j, None] + np.einsum("fab,pb->fpa", rot[:, j], local))
                rad.append(np.zeros(len(local)))
                owner.append(np.full(len(local), -4))
        self.points = np.concatenate(pts, axis=1)
        self.radius = np.concatenate(rad)
        own = np.concatenate(owner)
        # volume points of the probe's key bodies: the pelvis (root -> hip joints and the first
        # spine bone) and each hand with its forearm
        pelvis = [j for s in (0, 1) for j in _chain(sk, r.root, r.hip[s])]
        pelvis.append(_chain(sk, r.root, r.spine[-1])[0])
        self.pelvis_idx = np.flatnonzero(np.isin(own, pelvis))
        self.hand_idx = [np.flatnonzero((own == -2 - s) | np.isin(own, _chain(sk, r.elbow[s],
                                                                              r.hand[s])))
                         for s in (0, 1)]

    def low(self, idx: np.ndarray, frames: slice) -> np.ndarray:
        """(frames,) lowest body-volume point (sphere bottom) among points ``idx``."""
        return (self.points[frames][:, idx, 2] - self.radius[idx]).min(axis=1)

    def shifted(self, dz: float) -> None:
        for a in [self.pos, self.points, *self.feet]:
            a[..., 2] += dz


def _stances(body: _Body, cfg: FitConfig) -> list[tuple[int, int, int, float, np.ndarray]]:
    """(side, start, end, lowest slow point height, slow points xy (K, 2)) per stance phase."""
    fps = body.motion.fps
    out = []
    for s, pts in enumerate(body.feet):
        v = smoothed_speed(pts, fps)
        slow = v < cfg.stance_speed
        for a, b in runs(slow.any(axis=1), max(1, int(round(cfg.min_stance_s * fps)))):
            seg, sl = pts[a:b + 1], slow[a:b + 1]
            h = np.where(sl, seg[..., 2], np.inf).min()
            out.append((s, a, b, float(h), seg[sl][:, :2]))
    return out


def _floor_level(stances: list, body: _Body, cfg: FitConfig) -> float:
    """Height of the lowest stance level minus the clearance: the lowest stance's low point
    (the 5th percentile of them when there are 10 or more stances)."""
    if stances:
        lows = [st[3] for st in stances]
        low = float(np.percentile(lows, 5) if len(lows) >= 10 else min(lows))
    else:
        low = float(min(p[..., 2].min() for p in body.feet))
    return low - cfg.foot_clearance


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
             frames_ok: np.ndarray | None = None, max_iter: int = 60) -> bool:
    """Shrink the object's geoms face by face until no body point is deeper than the tolerance.

    ``keep`` (K, 2) world xy contact points stay at least 1 cm inside the top geom's footprint.
    Points in ``frames_ok`` (bool over frames) are not checked (not needed for contact frames,
    whose points lie above the surface by construction). Returns False if it could not.
    """
    skip = body.skip if frames_ok is None else (body.skip | frames_ok)
    P = body.points[~skip]
    rad = np.broadcast_to(body.radius, P.shape[:2]).reshape(-1)
    P = P.reshape(-1, 3)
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
             max_drop: float = 0.08) -> bool:
    """Split a chair's seat (geom 0) into n x n cells, each lowered under the body volume that
    comes down onto it from above (sphere centres above the seat top; the pelvis tilting as it
    gets on and off, a thigh over the front edge), by at most ``max_drop``, leaving it
    ``cushion_sink`` deep in the cell (as into a cushion, within the probe's 1 cm), so the
    resting pelvis still touches the seat. The cell under the contact
    points ``keep`` (K, 2) stays geom 0, named "seat". False if nothing was lowered."""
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


def glitches(motion: Motion, factor: float = 3.0, min_jump: float = 0.1
             ) -> tuple[int, np.ndarray]:
    """Leading frames to drop and a mask (F,) of interior jump frames.

    A jump is a frame where some joint moves more than ``factor`` times the clip's median
    per-frame largest displacement and more than ``min_jump`` m (the cgspeed files blend in
    from the T-pose over their first frames; 03_02 has a 0.29 m jump at frame 49)."""
    P = motion.positions()
    d = np.linalg.norm(np.diff(P, axis=0), axis=-1).max(axis=1)
    if len(d) == 0:
        return 0, np.zeros(len(motion), bool)
    jump = d > max(factor * float(np.median(d)), min_jump)
    lead = 0
    while lead < len(jump) and jump[lead]:
        lead += 1
    mask = np.zeros(len(motion), bool)
    for k in np.flatnonzero(jump[lead:]) + lead:
        mask[max(k - 2, 0):k + 3] = True
    return lead, mask[lead:]


def fit_scene(motion: Motion, config: FitConfig | None = None) -> FitResult:
    """Ground ``motion``, detect its sustained contacts and fit furniture under them.

    Leading frames that jump (blend-in from the T-pose) are dropped first; frames around an
    interior jump are not checked for penetration (both are reported in ``notes``)."""
    cfg = config or FitConfig()
    lead, jumps = glitches(motion)
    pre_notes = []
    if lead:
        motion = motion.drop_first(lead)
        pre_notes.append(f"dropped {lead} leading frame(s) that jump")
    if jumps.any():
        pre_notes.append(f"{int(jumps.sum())} frame(s) around jumps not checked for penetration")
    body = _Body(motion)
    body.skip = jumps
    r = body.roles
    fps = motion.fps
    stances = _stances(body, cfg)
    floor = _floor_level(stances, body, cfg)
    root = motion.root_pos.copy()
    root[:, 2] -= floor
    grounded = Motion(motion.skeleton, fps, root, motion.rotations, f"{motion.source} grounded")
    body.shifted(-floor)
    level = floor + cfg.foot_clearance  # stance level before the shift
    notes = pre_notes + [f"floor {floor:+.3f} m (lowest stance level - {cfg.foot_clearance} m): "
             f"shifted by {-floor:+.3f} m"]
    contacts: list[Contact] = []
    for s, a, b, h, xy in stances:
        if h - level > cfg.raised_min:
            contacts.append(Contact("foot", ("lfoot", "rfoot")[s], a, b, h - floor, xy))
    # hands at rest on a surface
    for s in (0, 1):
        hp = body.pos[:, r.hand[s]]
        v = smoothed_speed(hp[:, None], fps)[:, 0]
        for a, b in runs(v < cfg.hand_speed, max(1, int(round(cfg.min_hand_s * fps)))):
            z = float(np.median(hp[a:b + 1, 2]))
            # a hand resting on a surface is ahead of the pelvis (forward = left x up) or far
            # to its side; a hanging arm is neither
            hipv = body.pos[a:b + 1, r.hip[0], :2] - body.pos[a:b + 1, r.hip[1], :2]
            fwd = np.stack([hipv[:, 1], -hipv[:, 0]], axis=1)
            fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
            rel = hp[a:b + 1, :2] - body.pos[a:b + 1, r.root, :2]
            ahead = float(np.median(np.sum(rel * fwd, axis=1)))
            side = float(np.median(np.abs(rel[:, 0] * fwd[:, 1] - rel[:, 1] * fwd[:, 0])))
            if cfg.hand_z[0] <= z <= cfg.hand_z[1] and (ahead >= cfg.hand_reach_min
                                                          or side >= 0.4):
                contacts.append(Contact("hand", ("lhand", "rhand")[s], a, b,
                                        float(hp[a:b + 1, 2].min()), hp[a:b + 1, :2]))
    # sitting
    rest_pos, _ = fk(motion.skeleton, np.zeros(3), np.tile([1.0, 0, 0, 0],
                                                           (motion.skeleton.n_joints, 1)))
    standing = float(rest_pos[r.root, 2] - rest_pos[list(r.foot), 2].min() + 0.08)
    pz = body.pos[:, r.root, 2]
    low = (pz < cfg.sit_ratio * standing) & (smoothed_speed(body.pos[:, [r.root]], fps)[:, 0]
                                             < cfg.sit_speed)
    for a, b in runs(low, max(1, int(round(cfg.min_sit_s * fps)))):
        contacts.append(Contact("seat", "root", a, b, float(np.median(pz[a:b + 1])),
                                body.pos[a:b + 1, r.root, :2]))

    root_xy = body.pos[:, r.root, :2]
    objects: list[FittedObject] = []
    out_contacts: list[Contact] = []
    counters = {"box": 0, "table": 0, "chair": 0}

    def contact_frames(group: list[Contact]) -> np.ndarray:
        m = np.zeros(len(grounded), bool)
        for c in group:
            m[c.start:c.end + 1] = True
        return m

    for kind in ("foot", "hand", "seat"):
        tol = {"foot": 0.015, "hand": 0.015, "seat": 0.03}[kind]
        for group in _cluster([c for c in contacts if c.kind == kind], tol):
            pts = np.concatenate([c.points for c in group])
            if kind == "foot":
                okind = "box"
                # the probe's foot box soles are BodyShape.toe_clearance below the lowest toe
                # point (the same offset as the floor below the stance level)
                top = (min(c.height for c in group) - body.shape.toe_clearance
                       - cfg.volume_gap)
                yaw = _frame_of(pts, root_xy)
                cen, lo, hi = _rect(pts, yaw, cfg.margin)
                geoms = [BoxGeom("top", np.array([0, 0, top / 2]),
                                 np.array([*(hi - lo) / 2, top / 2]))]
            elif kind == "hand":
                okind = "table"
                # under the hand's volume (the probe's forearm and hand capsules), not its joint
                top = min(float(body.low(body.hand_idx[KEY_JOINTS.index(c.joint) - 1],
                                         slice(c.start, c.end + 1)).min())
                          for c in group) - cfg.volume_gap
                f0, f1 = group[0].start, group[0].end
                d = pts.mean(axis=0) - root_xy[f0:f1 + 1].mean(axis=0)
                yaw = float(np.arctan2(d[1], d[0]))
                cen, lo, hi = _rect(pts, yaw, 0.12)
                c_, s_ = np.cos(yaw), np.sin(yaw)
                hi = hi + np.array([0.45, 0.0])  # the table reaches away from the user
                mid = (lo + hi) / 2
                cen = cen + np.array([[c_, -s_], [s_, c_]]) @ mid
                lo, hi = lo - mid, hi - mid
                geoms = [BoxGeom("top", np.array([0, 0, top - 0.02]),
                                 np.array([*(hi - lo) / 2, 0.02]))]
            else:
                okind = "chair"
                # the pelvis capsules rest on the seat (typical seated frame of each contact)
                top = float(min(np.percentile(body.low(body.pelvis_idx,
                                                       slice(c.start, c.end + 1)), 2)
                                for c in group)) - cfg.volume_gap
                f0, f1 = group[0].start, group[0].end
                hipv = (body.pos[f0:f1 + 1, r.hip[0], :2] - body.pos[f0:f1 + 1, r.hip[1], :2]
                        ).mean(axis=0)
                fwd = np.array([hipv[1], -hipv[0]])  # forward = left x up
                yaw = float(np.arctan2(fwd[1], fwd[0]))
                cen, lo, hi = _rect(pts, yaw, 0.0, min_size=0.42)
                cen = cen - 0.04 * fwd / np.linalg.norm(fwd)
                geoms = [BoxGeom("seat", np.array([0, 0, top - 0.025]),
                                 np.array([*(hi - lo) / 2, 0.025]))]
            if top < 0.05:
                notes.append(f"{kind} contact at {top:.2f} m: too low for furniture, skipped")
                continue
            counters[okind] += 1
            name = f"{okind}_{counters[okind]}"
            obj = FittedObject(name, okind, np.asarray(cen, float), yaw, geoms)
            if okind == "table":
                obj.geoms.extend([None] * 4)  # legs placed by _table_legs
                _table_legs(obj)
            if okind == "chair":
                g = obj.geoms[0]
                z_under = g.pos[2] - g.half[2]
                for k, (sx, sy) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
                    c = g.pos[:2] + np.array([sx, sy]) * (g.half[:2] - 0.025)
                    obj.geoms.append(BoxGeom(f"leg{k}", np.array([c[0], c[1], z_under / 2]),
                                             np.array([0.02, 0.02, z_under / 2])))
            if okind in ("chair", "box") and _cushion(obj, body, pts, cfg):
                low = min(float(g.pos[2] + g.half[2]) for g in obj.geoms[:9])
                notes.append(f"{name}: top cells lowered under the body coming down onto "
                             f"them (lowest {low:.2f} m)")
            ok = _resolve(obj, body, pts, cfg, contact_frames(group))
            if not ok:
                notes.append(f"{name}: could not clear the body from it, skipped")
                counters[okind] -= 1
                continue
            if not _resolve(obj, body, pts, cfg):  # contact frames too (limbs beside the contact)
                notes.append(f"{name}: body inside it during its contact, skipped")
                counters[okind] -= 1
                continue
            obj.cps = _box_cps(obj)
            objects.append(obj)
            out_contacts += [Contact(c.kind, c.joint, c.start, c.end, c.height, c.points, name)
                             for c in group]

    clearance = None
    path = float(np.linalg.norm(np.diff(root_xy, axis=0), axis=1).sum())
    if path >= cfg.min_path:
        obs = _obstacles(root_xy, body, cfg, objects)
        if obs:
            objects += obs
            clearance = cfg.clearance
        else:
            notes.append("no room for walking obstacles beside the path")
    return FitResult(grounded, -floor, out_contacts, objects, clearance, notes, ~body.skip)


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


# ----------------------------------------------------------------------------------------------
# MJCF


def _f(v: np.ndarray | float) -> str:
    return " ".join(f"{x:.4f}" for x in np.atleast_1d(v))


def _scene_xml(name: str, room: np.ndarray, objects: list[FittedObject]) -> str:
    lo, hi = room.min(axis=0), room.max(axis=0)
    c, size = (lo + hi) / 2, (hi - lo) / 2
    lines = [f'<mujoco model="{name}">', '  <compiler angle="radian"/>', "  <worldbody>",
             '    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>',
             f'    <geom name="floor" type="plane" pos="{_f(c)} 0" size="{_f(size)} 0.05"/>']
    for k, p in enumerate(room):
        lines.append(f'    <site name="room.{k}" pos="{_f(p)} 0" size="0.02" group="4"/>')
    floor_pts = list(room) + [p for o in objects for p in o.footprint()]
    for k, p in enumerate(floor_pts):
        lines.append(f'    <site name="cp.floor.{k}" pos="{_f(p)} 0" size="0.02" group="4"/>')
    for o in objects:
        lines.append(f'    <body name="{o.name}" pos="{_f(o.center)} 0" euler="0 0 {o.yaw:.6f}">')
        for g in o.geoms:
            lines.append(f'      <geom name="{o.name}.{g.name}" type="box" pos="{_f(g.pos)}" '
                         f'size="{_f(g.half)}"/>')
        for k, p in enumerate(o.cps):
            lines.append(f'      <site name="cp.{o.name}.{k}" pos="{_f(p)}" size="0.02" '
                         'group="4"/>')
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


def _room(body_xy: np.ndarray, objects: list[FittedObject], margin: float) -> np.ndarray:
    pts = np.concatenate([body_xy] + [o.footprint() for o in objects])
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def write_pair(result: FitResult, out_local: str | Path, config: FitConfig | None = None
               ) -> Path:
    """Write local.xml (at ``out_local``), remote.xml, user.bvh and user.labels.csv beside it."""

    cfg = config or FitConfig()
    out_local = Path(out_local)
    d = out_local.parent
    d.mkdir(parents=True, exist_ok=True)
    body_xy = _Body(result.motion).points[..., :2].reshape(-1, 2)
    room = _room(body_xy, result.objects, cfg.room_margin)
    out_local.write_text(_scene_xml(f"{d.name}_local", room, result.objects))
    # the remote room comes from the sweeps' own variant code (bench.spaces.variants), so a fitted pair
    # is swept exactly like a shipped one: room scaled about its centre, objects moved with it

    (d / "remote.xml").write_text(make_variant(out_local, size=cfg.remote_scale - 1.0))
    write_bvh(result.motion, d / "user.bvh")
    result.labels().write_csv(d / "user.labels.csv")
    return out_local


def fit_clip(path: str | Path, out_local: str | Path, config: FitConfig | None = None
             ) -> FitResult:
    """Read a clip (BVH; T-pose frame dropped), fit its scene and write the pair folder."""

    motion, _ = load_clip(path)
    if len(motion) < 2:
        raise BenchError(f"{path}: needs at least 2 frames to fit a scene")
    result = fit_scene(motion, config)
    write_pair(result, out_local, config)
    return result
