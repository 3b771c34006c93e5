"""Pose refinement (paper Sec. 8): rotate penetrating hand/foot tips out of floors and tops.

The penetration depth is the height of the tip below the surface: below the floor (z = 0), or
below an object's top when the tip is inside it. The end effector is rotated in the vertical
plane of its (joint -> tip) segment by the angle that raises the tip by exactly the depth (the
paper's "in the same way as the root orientation" leaves the angle implicit; aligning with
tip + depth z raises the tip by less than the depth); the tip then sits on the surface whenever
the segment is long enough to reach it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from adapter.config import AdapterConfig
from adapter.distances import tip_depths_into
from adapter.kinematics import KinematicModel, mat_to_quat_into
from adapter.stages import LIMB_NAMES, Workspace
from adapter.targets import SceneDistances, signed_distances


def tip_depths(tips: np.ndarray, objects: list[Any], tops: np.ndarray, floor_z: float = 0.0,
               aabbs: np.ndarray | None = None) -> np.ndarray:
    """Penetration depth (M,) of tips (M, 3), m: max of floor depth and depth below any top.

    Inside an object the depth is min(top - z, -sd): the height below the top where the top is
    the nearest face, and only the distance to the nearest (side) face otherwise, so the depth
    is continuous when a tip enters through a side (no 10 cm lift out of a table's edge).

    ``aabbs`` (n, 2, 3) object bounds, if given, skip the signed distance of objects whose box
    holds no tip (a tip inside an object is inside its bounds): most frames need none.
    """
    depth = floor_z - tips[:, 2]
    if not objects:
        return depth
    if aabbs is None:
        live = list(range(len(objects)))
    else:
        t = tips[:, None, :]
        inside = np.all((t >= aabbs[None, :, 0]) & (t <= aabbs[None, :, 1]), axis=2)
        live = [int(k) for k in np.nonzero(inside.any(axis=0))[0]]
        if not live:
            return depth
    sd = signed_distances([objects[k] for k in live], tips)
    below_top = np.minimum(tops[live][None, :] - tips[:, 2:3], -sd)
    return np.maximum(depth, np.max(np.where(sd < 0, below_top, -np.inf), axis=1))


def scene_tip_depths(scene: SceneDistances, tips: np.ndarray) -> np.ndarray:
    """``tip_depths`` of tips (M, 3) in a scene's objects, m: in one compiled call when the scene's
    geoms compile (objects whose box holds no tip are skipped per tip, so far clutter costs one
    box test), else by ``tip_depths`` with the same box culling."""
    if scene.geoms is None:
        return tip_depths(tips, scene.objects, scene.tops, scene.floor_z, scene.aabbs)
    out = np.empty(tips.shape[0])
    tip_depths_into(np.ascontiguousarray(tips, dtype=float), scene.geoms, scene.aabbs, scene.tops,
                    scene.floor_z, out)
    return out


def soft_lift(depth: np.ndarray, width: float) -> np.ndarray:
    """C1 ramp of the depth: 0 below 0, d^2/w up to w/2, d - w/4 beyond (w = ``width``, m).

    Lifting by the ramp rather than the raw depth keeps the refined rotation C1 in time as a
    tip starts to touch, at the price of a residual penetration of at most w/4.
    """
    d = np.asarray(depth, dtype=float)
    if width <= 0:
        return np.maximum(d, 0.0)
    return np.where(d <= 0, 0.0, np.where(d < width / 2, d * d / width, d - width / 4))


def lift_rotation(a: np.ndarray, depth: float) -> np.ndarray:
    """World rotation (3, 3) turning segment a (joint -> tip) up so its tip rises by ``depth``.

    The rotation is in the vertical plane of a (axis a x z), by the angle that raises the tip
    exactly: elevation asin(a_z/|a|) -> asin((a_z + depth)/|a|); when that is out of reach the
    segment is turned straight up (best effort). Identity for a vertical or zero segment.
    """
    na = float(np.linalg.norm(a))
    axis = np.array([a[1], -a[0], 0.0])  # a x z
    s = float(np.linalg.norm(axis))
    if na < 1e-9 or s < 1e-9 or depth <= 0:
        return np.eye(3)
    k = axis / s
    el0 = math.asin(max(-1.0, min(1.0, a[2] / na)))
    el1 = math.asin(min(1.0, (a[2] + depth) / na))
    phi = el1 - el0
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(phi) * K + (1.0 - math.cos(phi)) * (K @ K)


@dataclass(frozen=True)
class Tips:
    """The contact tips of the four end effectors (LIMB_NAMES order), from the rest pose.

    ``has_tip`` (4,) bool; the tip of effector k rides on joint ``owner[k]`` at local offset
    ``offset[k]`` (3,) m, so its world position is pos[owner] + Rw[owner] @ offset.
    """

    has_tip: np.ndarray
    owner: np.ndarray
    offset: np.ndarray

    @classmethod
    def of(cls, km: KinematicModel, effectors: np.ndarray) -> Tips:
        found = [km.tip_of(int(e)) for e in effectors]
        return cls(np.array([t is not None for t in found]),
                   np.array([t[0] if t is not None else int(e)
                             for t, e in zip(found, effectors, strict=True)]),
                   np.array([t[1] if t is not None else np.zeros(3) for t in found]))

    def world(self, pos: np.ndarray, Rw: np.ndarray) -> np.ndarray:
        """World tip positions (4, 3) of a pose (pos (J, 3), Rw (J, 3, 3))."""
        own = self.owner
        return pos[own] + np.einsum("kab,kb->ka", Rw[own], self.offset)


def refine_tips(cfg: AdapterConfig, parents: np.ndarray, effectors: np.ndarray, tips: Tips,
                ws: Workspace, remote: SceneDistances, local: SceneDistances,
                flags: list[str] | None) -> bool:
    """Sec. 8: rotate each hand/foot whose tip is below the floor or an object top.

    Works on ws.Rl with ws.pos/Rw holding its FK (not updated here). In "excess" mode only the
    depth beyond the user's own (ws.pos_user/Rw_user in the local room) is lifted. Appends
    "refined_<effector>" to ``flags`` (if given); True if a rotation was changed.
    """
    pos, Rw = ws.pos, ws.Rw
    if remote.geoms is not None:  # tips and depths in one compiled call (most frames end here)
        tip_pos, depth = np.empty((len(tips.owner), 3)), np.empty(len(tips.owner))
        deepest = _world_tip_depths(pos, Rw, tips.owner, tips.offset, remote.geoms, remote.aabbs,
                                    remote.tops, remote.floor_z, tip_pos, depth)
        if not deepest > cfg.refine_eps:
            return False
    else:
        tip_pos = tips.world(pos, Rw)
        depth = scene_tip_depths(remote, tip_pos)
        if not np.any(depth > cfg.refine_eps):
            return False
    if cfg.refine_mode == "excess":
        tips_u = tips.world(ws.pos_user, ws.Rw_user)
        du = scene_tip_depths(local, tips_u)
        depth = depth - np.maximum(du, 0.0)
    depth = soft_lift(depth, cfg.refine_soft)
    changed = False
    for k, e in enumerate(effectors):
        if not tips.has_tip[k] or depth[k] <= cfg.refine_eps:
            continue
        a = tip_pos[k] - pos[e]
        R = lift_rotation(a, float(depth[k]))
        p = int(parents[e])
        ws.Rl[e] = Rw[p].T @ (R @ Rw[e])
        changed = True
        if flags is not None:
            flags.append(f"refined_{LIMB_NAMES[k]}")
    return changed


@njit(cache=True)
def _world_tip_depths(pos, Rw, owner, offset, G, aabbs, tops, floor_z, tip_pos, depth):
    """``Tips.world`` into tip_pos (K, 3) and ``scene_tip_depths`` into depth (K,); returns the
    largest depth (m)."""
    for k in range(owner.shape[0]):
        j = owner[k]
        for a in range(3):
            tip_pos[k, a] = pos[j, a] + (Rw[j, a, 0] * offset[k, 0] + Rw[j, a, 1] * offset[k, 1]
                                         + Rw[j, a, 2] * offset[k, 2])
    tip_depths_into(tip_pos, G, aabbs, tops, floor_z, depth)
    deepest = -np.inf
    for k in range(owner.shape[0]):
        deepest = max(deepest, depth[k])
    return deepest


class TemporalBlend:
    """Sec. 8 temporal blending of the corrections relative to M_init, per second.

    The previous frame's weight is alpha = blend_prev ** (blend_ref_fps * dt)
    (``AdapterConfig.blend_weight``), 0 on the first frame of a stream. The root offset
    u = root - root_init and the per-joint corrections C_j = Rl_init_j^T Rl_j are blended
    (NOTES.md: blending displacements, not poses), so identical rooms stay exact.
    """

    def __init__(self, n_joints: int) -> None:
        self.prev_corr_q = np.zeros((n_joints, 4))
        self.prev_u = np.zeros(3)
        self.has_prev = False
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame (a new stream, or a teleport accepted)."""
        self.prev_corr_q[:] = 0.0
        self.prev_corr_q[:, 0] = 1.0
        self.prev_u[:] = 0.0
        self.has_prev = False

    def __call__(self, cfg: AdapterConfig, dt: float, Rl_init: np.ndarray, Rl: np.ndarray,
                 root_init: np.ndarray, root: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Blend this frame's solution (Rl in place) into the state.

        Returns alpha, the blended root position (3,) and the local quaternions (J, 4) wxyz.
        """
        alpha = cfg.blend_weight(dt) if self.has_prev else 0.0
        u = root - root_init
        if alpha > 0:
            u = alpha * self.prev_u + (1.0 - alpha) * u
        out_q = np.empty((Rl.shape[0], 4))
        blend_corrections(Rl_init, Rl, self.prev_corr_q, alpha, out_q)
        self.prev_u[:] = u
        self.has_prev = True
        return alpha, root_init + u, out_q


@njit(cache=True)
def blend_corrections(Rl_init: np.ndarray, Rl: np.ndarray, prev_q: np.ndarray, alpha: float,
                      out_q: np.ndarray) -> None:
    """Sec. 8 temporal blend of the per-joint corrections C_j = Rl_init_j^T Rl_j (in place).

    C_j <- nlerp(C_j, prev_j; weight alpha on prev) with the sign of prev, so identical rooms
    (C = I) stay exact; Rl becomes Rl_init @ C, prev_q the blended corrections, and out_q the
    resulting local quaternions (w >= 0).
    """
    C = np.empty((3, 3))
    c = np.empty(4)
    for j in range(Rl.shape[0]):
        for a in range(3):
            for b in range(3):
                C[a, b] = (Rl_init[j, 0, a] * Rl[j, 0, b] + Rl_init[j, 1, a] * Rl[j, 1, b]
                           + Rl_init[j, 2, a] * Rl[j, 2, b])
        mat_to_quat_into(C, c)
        if alpha > 0:
            dot = (c[0] * prev_q[j, 0] + c[1] * prev_q[j, 1] + c[2] * prev_q[j, 2]
                   + c[3] * prev_q[j, 3])
            s = (1.0 - alpha) * (-1.0 if dot < 0 else 1.0)
            n = 0.0
            for a in range(4):
                c[a] = s * c[a] + alpha * prev_q[j, a]
                n += c[a] * c[a]
            n = np.sqrt(n)
            for a in range(4):
                c[a] /= n
            w, x, y, z = c[0], c[1], c[2], c[3]
            C[0, 0] = 1 - 2 * (y * y + z * z)
            C[0, 1] = 2 * (x * y - z * w)
            C[0, 2] = 2 * (x * z + y * w)
            C[1, 0] = 2 * (x * y + z * w)
            C[1, 1] = 1 - 2 * (x * x + z * z)
            C[1, 2] = 2 * (y * z - x * w)
            C[2, 0] = 2 * (x * z - y * w)
            C[2, 1] = 2 * (y * z + x * w)
            C[2, 2] = 1 - 2 * (x * x + y * y)
            for a in range(3):
                for b in range(3):
                    Rl[j, a, b] = (Rl_init[j, a, 0] * C[0, b] + Rl_init[j, a, 1] * C[1, b]
                                   + Rl_init[j, a, 2] * C[2, b])
        for a in range(4):
            prev_q[j, a] = c[a]
        mat_to_quat_into(Rl[j], out_q[j])
