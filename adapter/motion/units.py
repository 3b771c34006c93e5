"""Units and up axis of a motion file, detected from the skeleton itself.

A BVH states neither. We measure the body in file units and axes: the up axis is the one along
which the top of the trunk (head, else the top of the spine) stands above the feet (median over
the first frames); the standing hip height is the root's height above its lowest foot point
(90th percentile over those frames, at least the rest pose's and the leg's bone length, so a
clip that sits throughout still measures the legs). The unit is the named one that puts that
height in the human band :data:`PLAUSIBLE_HIP_HEIGHT`; a humanoid that fits no named unit but is
within :data:`RESCALE_BAND` of it (a giant or tiny rig) is rescaled to a typical hip height, with
a note. ``--unit``/``--up``/``--height`` override each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adapter.errors import BVHError
from adapter.motion.axes import UP_AXES, UP_INDEX
from adapter.motion.skeleton import Skeleton, end_site_positions, fk

#: Known unit systems, metres per file unit. CMU ASF units: (1 / 0.45) inch = 0.056444 m.
UNIT_SCALES: dict[str, float] = {
    "cm": 0.01,
    "cmu_asf": 0.0254 / 0.45,
    "m": 1.0,
    "inch": 0.0254,
    "mm": 0.001,
}
#: Names accepted by ``--unit`` besides the keys of UNIT_SCALES.
UNIT_ALIASES = {"cmu": "cmu_asf", "in": "inch", "meter": "m", "metre": "m"}
#: Standing hip (root) height above the lowest foot point that a human plausibly has (m).
PLAUSIBLE_HIP_HEIGHT = (0.45, 1.3)
#: Height the unit choice aims at when several would be plausible, and a rescaled rig gets (m).
TYPICAL_HIP_HEIGHT = 0.95
#: Hip heights (m, in the nearest named unit) of a giant or tiny rig that auto rescales.
RESCALE_BAND = (0.3, 3.0)
#: Frames measured (the first ones: the streaming reader sees the same).
DETECT_FRAMES = 120
#: Stature above the head joint when the head has no End Site (fraction of the hip height).
HEAD_TOP_RATIO = 0.2


def parse_unit(text: str) -> float | None:
    """``--unit`` value -> metres per unit (None for "auto"); ValueError naming the choices."""
    t = str(text).strip().lower()
    if t == "auto":
        return None
    t = UNIT_ALIASES.get(t, t)
    if t in UNIT_SCALES:
        return UNIT_SCALES[t]
    try:
        v = float(t)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"unit {text!r}: want auto, m, cm, mm, inch, cmu or metres per unit "
                         "(a number > 0)")
    return v


def parse_up(text: str | None) -> str | None:
    """``--up`` value -> "y" | "z" (None for "auto"); ValueError naming the choices."""
    t = "auto" if text is None else str(text).strip().lower()
    if t == "auto":
        return None
    if t not in UP_AXES:
        raise ValueError(f"up axis {text!r}: want auto, y or z")
    return t


@dataclass(frozen=True)
class BodyMeasure:
    """A skeleton measured in file units: up axis, standing hip height, stature."""

    up: str  # "y" | "z"
    hip_height: float  # file units
    stature: float  # file units: hip height + trunk, neck and head
    how: str  # what the measures came from


def measure_body(skel: Skeleton, root: np.ndarray, quats: np.ndarray, up: str | None,
                 roles=None) -> BodyMeasure:
    """Measure a skeleton given in file axes and units (no conversion applied).

    ``root`` (F, 3) and ``quats`` (F, J, 4) are file-frame root positions and local rotations of
    the first frames; ``roles`` (adapter.motion.roles.Roles or None) names feet and trunk.
    """
    J = skel.n_joints
    rest_q = np.tile([1.0, 0.0, 0.0, 0.0], (1, J, 1))
    pos, rot = fk(skel, np.vstack([np.zeros((1, 3)), root]), np.concatenate([rest_q, quats]))
    ends = end_site_positions(skel, rot, pos)
    if roles is not None:
        foot_j = [j for j in (*roles.foot, *(roles.toe or ())) if j is not None]
        feet = np.concatenate([pos[:, foot_j]] + [ends[j][:, None] for j in foot_j
                                                   if j in ends], axis=1)
        top = pos[:, roles.head if roles.head is not None else roles.spine[-1]]
        how = "feet and trunk roles"
    else:
        feet = np.concatenate([pos] + [e[:, None] for e in ends.values()], axis=1)
        top = pos[:, 0]
        how = "no roles: root above the lowest joint"
    if up is None and roles is None:
        up = "y"  # nothing says which end is up: the BVH convention
    elif up is None:
        v = np.median(top[1:] - feet[1:].mean(axis=1), axis=0)
        up = "y" if abs(v[1]) >= abs(v[2]) else "z"
    a = UP_INDEX[up]
    h = pos[:, 0, a] - feet[..., a].min(axis=1)  # root above the lowest foot point, per frame
    standing = max(float(h[0]), float(np.percentile(h[1:], 90)))
    lengths = skel.bone_lengths()
    if roles is not None:
        legs = [sum(lengths[j] for j in _between(skel, roles.hip[s], roles.foot[s]))
                for s in (0, 1)]
        standing = max(standing, max(legs))
        trunk_top = roles.head if roles.head is not None else roles.spine[-1]
        trunk = sum(lengths[j] for j in _between(skel, 0, trunk_top))
        head = (float(np.linalg.norm(skel.end_sites[trunk_top])) if trunk_top in skel.end_sites
                else HEAD_TOP_RATIO * standing)
        stature = standing + trunk + head
    else:
        stature = standing / 0.53  # hip height ~ 53 % of stature (anthropometric tables)
    return BodyMeasure(up, standing, stature, how)


def _between(skel: Skeleton, top: int, bottom: int) -> list[int]:
    chain = skel.chain(bottom)
    return chain[chain.index(top) + 1:] if top in chain else []


def choose_scale(hip_height_units: float, where: str = "", stature_units: float | None = None,
                 height_m: float | None = None) -> tuple[str, float, str]:
    """(unit name, metres per unit, note) for a standing hip height in file units.

    ``height_m`` (``--height``) scales the stature to it. Else: the named unit putting the hip
    height in :data:`PLAUSIBLE_HIP_HEIGHT` (several: closest in ratio to
    :data:`TYPICAL_HIP_HEIGHT`); none, but the nearest within :data:`RESCALE_BAND`: rescaled to
    the typical height ("fitted"); else BVHError naming the height, the units tried and the flags.
    """
    if height_m is not None:
        if not (math.isfinite(height_m) and 0.3 <= height_m <= 3.0):
            raise BVHError(f"{where}: --height must be a standing height in metres "
                           f"(0.3-3), got {height_m}")
        su = stature_units if stature_units else hip_height_units / 0.53
        if not su > 0:
            raise BVHError(f"{where}: standing height measures 0 file units; pass --unit")
        return "height", height_m / su, f"scaled to a standing height of {height_m:g} m (--height)"
    lo, hi = PLAUSIBLE_HIP_HEIGHT
    h = hip_height_units
    tried = ", ".join(f"{n} {h * s:.3g} m" for n, s in UNIT_SCALES.items())
    if not (math.isfinite(h) and h > 0):
        raise BVHError(f"{where}: standing hip height {h:g} file units fits no known unit "
                       f"({tried}) for {lo}-{hi} m; pass --unit UNIT or --height METRES "
                       "(Python: scale=)")
    ranked = sorted((abs(math.log(h * s / TYPICAL_HIP_HEIGHT)), n, s)
                    for n, s in UNIT_SCALES.items())
    fits = [r for r in ranked if lo <= h * r[2] <= hi]
    if fits:
        return fits[0][1], fits[0][2], ""
    _, name, s = ranked[0]
    if RESCALE_BAND[0] <= h * s <= RESCALE_BAND[1]:
        fitted = TYPICAL_HIP_HEIGHT / h
        return "fitted", fitted, (f"hip height {h * s:.2f} m in {name} is not human: rescaled "
                                  f"to a {TYPICAL_HIP_HEIGHT} m hip (1 unit = {fitted:.6g} m); "
                                  f"pass --unit {name} to keep the file's size or --height "
                                  "METRES")
    raise BVHError(f"{where}: standing hip height {h:g} file units fits no known unit "
                   f"({tried}) for {lo}-{hi} m; pass --unit UNIT or --height METRES "
                   "(Python: scale=)")
