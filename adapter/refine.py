"""Pose refinement (paper Sec. 8): rotate penetrating hand/foot tips out of floors and tops.

The penetration depth is the height of the tip below the surface: below the floor (z = 0), or
below an object's top when the tip is inside it. The end effector is rotated, as the root yaw of
Sec. 5.1 is, by the rotation aligning (tip - joint) with (tip + depth z - joint); the lifted tip
then sits at or above the surface whenever the limb segment is long enough to reach it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .targets import signed_distances


def tip_depths(tips: np.ndarray, objects: list[Any], tops: np.ndarray, floor_z: float = 0.0,
               aabbs: np.ndarray | None = None) -> np.ndarray:
    """Penetration depth (M,) of tips (M, 3), m: max of floor depth and depth below any top.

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
    below_top = tops[live][None, :] - tips[:, 2:3]
    return np.maximum(depth, np.max(np.where(sd < 0, below_top, -np.inf), axis=1))


def lift_rotation(a: np.ndarray, depth: float) -> np.ndarray:
    """World rotation (3, 3) turning segment a (joint -> tip) so its tip rises by ``depth``.

    Rotation from a to b = a + depth z about their common perpendicular (Rodrigues).
    """
    b = a + np.array([0.0, 0.0, depth])
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return np.eye(3)
    u, w = a / na, b / nb
    axis = np.cross(u, w)
    s, c = np.linalg.norm(axis), float(np.dot(u, w))
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)
