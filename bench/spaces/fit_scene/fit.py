"""Fit furniture under the contacts a real clip shows (sit, lean, step up), and write the pair."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from adapter.motion.roles import KEY_JOINTS
from adapter.motion.skeleton import Motion, fk
from bench.clips.load import ReadOptions, load_clip
from bench.clips.signals import glitches, runs, smoothed_speed
from bench.errors import BenchError
from bench.io import OutputDir, check_input
from bench.spaces.fit_scene.body import _Body, _floor_level, _stances
from bench.spaces.fit_scene.model import BoxGeom, Contact, FitConfig, FitResult, FittedObject
from bench.spaces.fit_scene.shapes import (
    _box_cps,
    _cluster,
    _cushion,
    _frame_of,
    _obstacles,
    _rect,
    _resolve,
    _table_legs,
)
from bench.spaces.fit_scene.writer import write_pair
from metrics import CONTACT_DIST_M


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
            # a foot that carries weight has its ankle well below its knee; one at knee height
            # is a mis-solved leg (75_20's flipped feet while seated) or a kneel, not a stance
            drop = np.median(body.pos[a:b + 1, r.knee[s], 2] - body.pos[a:b + 1, r.foot[s], 2])
            shin = float(np.linalg.norm(motion.skeleton.offsets[r.foot[s]]))
            if drop < 0.5 * shin:
                notes.append(f"{('left', 'right')[s]} foot still {h - level:.2f} m up, frames "
                             f"{a}-{b}, ankle {drop:+.2f} m below the knee: not a stance, "
                             "no surface fitted")
                continue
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
            rest = sinking = None
            if okind == "chair":
                # the pelvis rests on the seat over the steady frames; it is on it as long as it
                # stays within the contact distance (landing and rising, tilting lower than
                # while seated): those frames are the sit too, and the pelvis and thighs may sink
                # into their own seat there (not a collision; the user's penetration metric
                # counts it)
                rest = (contact_frames(group), body.pelvis_idx)
                group = [_on_seat(c, obj, body) for c in group]
                sinking = np.zeros(body.points.shape[:2], bool)
                sinking[np.ix_(contact_frames(group), body.seated_idx)] = True
            if okind in ("chair", "box") and _cushion(obj, body, pts, cfg, rest=rest):
                low = min(float(g.pos[2] + g.half[2]) for g in obj.geoms[:9])
                notes.append(f"{name}: top cells lowered under the body coming down onto "
                             f"them (lowest {low:.2f} m)")
            ok = _resolve(obj, body, pts, cfg, contact_frames(group))
            if not ok:
                notes.append(f"{name}: could not clear the body from it, skipped")
                counters[okind] -= 1
                continue
            # contact frames too (limbs beside the contact)
            if not _resolve(obj, body, pts, cfg, points_ok=sinking):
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


def _on_seat(c: Contact, obj: FittedObject, body: _Body) -> Contact:
    """The seat contact ``c`` grown over the adjacent frames in which the pelvis volume is still
    within CONTACT_DIST_M of the seat ``obj`` (the evaluation's contact: it sits on it)."""
    idx = body.pelvis_idx
    F = len(body.pos)

    def on(t: int) -> bool:
        if body.skip[t]:
            return False
        d = obj.signed_distance(body.points[t, idx]) - body.radius[idx]
        return bool(d.min() < CONTACT_DIST_M)

    a, b = c.start, c.end
    while a > 0 and on(a - 1):
        a -= 1
    while b < F - 1 and on(b + 1):
        b += 1
    return replace(c, start=a, end=b)


def fit_clip(path: str | Path, out_local: str | Path, config: FitConfig | None = None,
             options: ReadOptions | None = None, force: bool = False) -> FitResult:
    """Read a clip (BVH; T-pose frame dropped; ``options``: units, axes, roles), fit its scene
    and write the pair folder (refused before the work if it is not fit-scene's to write)."""
    check_input(path, "motion file")
    OutputDir.claim(Path(out_local).parent, "fit-scene", force)
    motion, _ = load_clip(path, options=options or ReadOptions())
    if len(motion) < 2:
        raise BenchError(f"{path}: needs at least 2 frames to fit a scene")
    result = fit_scene(motion, config)
    write_pair(result, out_local, config, force)
    return result
