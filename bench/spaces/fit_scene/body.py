"""The clip's body as the fitter reads it: limb chains, stances, the floor level."""

from __future__ import annotations

from typing import Any

import numpy as np

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, end_site_positions, fk
from bench.clips.signals import runs, smoothed_speed
from bench.probe.avatar_model import BodyShape, _bone_radii, _foot_geoms, _hand_tip, pelvis_bones
from bench.spaces.fit_scene.model import FitConfig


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
            if np.linalg.norm(sk.offsets[j]) < shape.min_bone:
                continue  # the probe gives a zero-length bone no capsule (LowerBack, LHipJoint)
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
        # volume points of the probe's key bodies: the pelvis (exactly the probe's root key
        # geoms: root -> hip joints and the first spine bone, zero-length bones excluded) and
        # each hand with its forearm
        self.pelvis_idx = np.flatnonzero(np.isin(own, pelvis_bones(sk, r, shape)))
        # what sits: the pelvis and the thighs (they sink into a seat together)
        self.seated_idx = np.flatnonzero(np.isin(own, pelvis_bones(sk, r, shape)) | np.isin(
            own, [j for s in (0, 1) for j in _chain(sk, r.hip[s], r.knee[s])]))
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
