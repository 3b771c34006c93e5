"""Contact checks of a generated clip: the intended contacts the geometry confirms.

With an MJCF scene the MuJoCo probe (the bench's judge) measures the key joints' bodies; without
one, joint-centre distances per bench.motion_gen.labels.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, Skeleton
from bench.motion_gen.labels import CONTACT_TOL, PELVIS_SEAT_CLEARANCE
from bench.motion_gen.pose import rig_for
from bench.motion_gen.skeletons import HEEL_OFFSET, SOLE_RADIUS, TOE_TIP_OFFSET
from bench.probe.cache import probe_for


def foot_sole_points(skeleton: Skeleton, rig_foot: tuple[int, int], pos: np.ndarray,
                     rot: np.ndarray) -> np.ndarray:
    """World heel and toe-tip points (F, 2 feet, 2 points, 3) from FK output."""
    pts = np.stack([HEEL_OFFSET, TOE_TIP_OFFSET])
    out = []
    for j in rig_foot:
        out.append(pos[:, j, None, :] + np.einsum("fab,pb->fpa", rot[:, j], pts))
    return np.stack(out, axis=1)


def contact_measures(scene: Any, skeleton: Skeleton, motion_pos: np.ndarray,
                     motion_rot: np.ndarray, names: list[list[str]]) -> np.ndarray:
    """Distance (F, 5) of each key joint to its named object per bench.motion_gen.labels (NaN if none)."""

    rig = rig_for(skeleton)
    F = motion_pos.shape[0]
    out = np.full((F, 5), np.nan)
    names_a = np.array(names, dtype=object)
    sole = foot_sole_points(skeleton, rig.foot, motion_pos, motion_rot)
    for obj_name in set(names_a.ravel()) - {""}:
        obj = scene.objects[obj_name]
        m = names_a == obj_name
        if m[:, 0].any():
            fr = np.nonzero(m[:, 0])[0]
            p = motion_pos[fr, rig.root]
            seat = getattr(obj, "seat_center", None)
            if seat is None:
                out[fr, 0] = np.abs(obj.signed_distance(p))
            else:
                dz = np.abs(p[:, 2] - seat[2] - PELVIS_SEAT_CLEARANCE)
                dxy = np.linalg.norm(p[:, :2] - seat[:2], axis=1)
                out[fr, 0] = np.where(dxy < 0.25, dz, np.inf)
        for s in (0, 1):
            fr = np.nonzero(m[:, 1 + s])[0]
            if len(fr):
                out[fr, 1 + s] = np.abs(obj.signed_distance(motion_pos[fr, rig.hand[s]]))
            fr = np.nonzero(m[:, 3 + s])[0]
            if len(fr):
                d = obj.signed_distance(sole[fr, s].reshape(-1, 3)).reshape(-1, 2) - SOLE_RADIUS
                out[fr, 3 + s] = np.abs(d.min(axis=1))
    return out


def probe_agrees(scene: Any, motion: Motion, intended: list[list[str]]) -> np.ndarray | None:
    """(F, 5) True where the MuJoCo probe (the bench's judge, bench.probe.probe) finds the key joint's
    body within CONTACT_TOL of its intended object; None when the scene has no MJCF model."""
    if getattr(scene, "xml", None) is None:
        return None

    res = probe_for(scene, motion.skeleton, roles_for(motion.skeleton)).measure_motion(motion)
    names = np.array(intended, dtype=object)
    ok = np.zeros(names.shape, bool)
    for i, obj in enumerate(res.object_names):
        m = names == obj
        ok[m] = res.key_dist[:, :, i][m] < CONTACT_TOL
    return ok

