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
from typing import Any

import numpy as np

from adapter.targets import signed_distances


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
