"""Built-in skeletons: the CMU cgspeed (Daz) hierarchy and a 24-joint Mixamo one.

Both are defined here in world units (z up, metres), rest pose a T-pose facing -y with the
subject's left at +x: exactly what ``read_bvh`` makes of a CMU file, so a generated clip written
as BVH looks like a CMU one. Names and topology of ``cmu_skeleton`` are those of the cgspeed files
(e.g. ``02_01.bvh``); the offsets are clean human proportions (hip 0.95 m, femur head 0.90 m,
knee 0.48 m, ankle 0.08 m, shoulder 1.43 m, head top ~1.75 m) rather than the Daz figure's, so the
default works with nothing downloaded.

Foot sole convention (used by the generator, its labels and tests): with the foot flat, the
ankle joint is ``ANKLE_HEIGHT`` above the floor and the heel and toe-tip points are
``SOLE_RADIUS`` above it (a foot modelled as a capsule of that radius).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from adapter.motion.skeleton import Skeleton
from bench.errors import BenchError

ANKLE_HEIGHT = 0.08  # m, ankle joint above the floor with the foot flat
SOLE_RADIUS = 0.02  # m, heel / toe-tip points above the floor with the foot flat
HEEL_OFFSET = np.array([0.0, 0.04, -(ANKLE_HEIGHT - SOLE_RADIUS)])  # from the ankle, rest frame
TOE_TIP_OFFSET = np.array([0.0, -0.16, -(ANKLE_HEIGHT - SOLE_RADIUS)])  # from the ankle
# Edges a rigid foot rolls over (forward of the ankle, height relative to the ankle), m: the
# front and back bottom edges of the probe's foot boxes (bench.probe.avatar_model BodyShape: toe box
# 0.04 beyond the toe tip, heel 0.05 behind the ankle, sole ANKLE_HEIGHT below it), so a foot
# rolled about them never dips into the floor.
TOE_PIVOT = np.array([-TOE_TIP_OFFSET[1] + 0.04, -ANKLE_HEIGHT])
HEEL_PIVOT = np.array([0.05, -ANKLE_HEIGHT])  # (behind the ankle, height)


def _build(rows: list[tuple[str, str | None, tuple[float, float, float]]],
           ends: dict[str, tuple[float, float, float]], order: str) -> Skeleton:
    names = tuple(r[0] for r in rows)
    parents = np.array([-1 if r[1] is None else names.index(r[1]) for r in rows])
    offsets = np.array([r[2] for r in rows], dtype=float)
    end_sites = {names.index(k): np.array(v, dtype=float) for k, v in ends.items()}
    return Skeleton(names, parents, offsets, end_sites, (order,) * len(names))


def _sided(side: str, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Offset for the left (+x) or right (-x) side."""
    return (x if side in ("l", "Left") else -x, y, z)


@lru_cache(maxsize=1)
def cmu_skeleton() -> Skeleton:
    """The CMU cgspeed Daz hierarchy (43 joints, ``hip`` root), human proportions, metres z-up.

    Hip at 0.95 m in the rest pose. The root offset is zero (as in the files); place the clip with
    ``root_pos``. Feet have an End Site at the toe tip (no toe joint, as in the files).
    """
    rows: list[tuple[str, str | None, tuple[float, float, float]]] = [
        ("hip", None, (0.0, 0.0, 0.0)),
        ("abdomen", "hip", (0.0, 0.005, 0.12)),
        ("chest", "abdomen", (0.0, 0.005, 0.14)),
        ("neck", "chest", (0.0, 0.01, 0.24)),
        ("head", "neck", (0.0, -0.01, 0.08)),
        ("leftEye", "head", (0.032, -0.085, 0.08)),
        ("rightEye", "head", (-0.032, -0.085, 0.08)),
    ]
    fingers = [("Thumb", (0.012, -0.03, -0.005), (0.03, -0.025, -0.005), (0.02, -0.012, -0.01)),
               ("Index", (0.08, -0.03, 0.0), (0.03, 0.0, -0.005), (0.02, 0.0, -0.004)),
               ("Mid", (0.085, -0.01, 0.0), (0.033, 0.0, -0.005), (0.022, 0.0, -0.004)),
               ("Ring", (0.082, 0.008, 0.0), (0.03, 0.0, -0.005), (0.02, 0.0, -0.004)),
               ("Pinky", (0.075, 0.025, 0.0), (0.022, 0.0, -0.005), (0.016, 0.0, -0.004))]
    ends: dict[str, tuple[float, float, float]] = {
        "leftEye": (0.01, 0.0, 0.0), "rightEye": (0.01, 0.0, 0.0)}
    for s in ("r", "l"):
        rows += [
            (f"{s}Collar", "chest", _sided(s, 0.03, 0.01, 0.2)),
            (f"{s}Shldr", f"{s}Collar", _sided(s, 0.14, 0.0, 0.0)),
            (f"{s}ForeArm", f"{s}Shldr", _sided(s, 0.31, 0.0, 0.0)),
            (f"{s}Hand", f"{s}ForeArm", _sided(s, 0.26, 0.0, 0.0)),
        ]
        for fname, o1, o2, oe in fingers:
            rows += [(f"{s}{fname}1", f"{s}Hand", _sided(s, *o1)),
                     (f"{s}{fname}2", f"{s}{fname}1", _sided(s, *o2))]
            ends[f"{s}{fname}2"] = _sided(s, *oe)
    for s in ("r", "l"):
        rows += [
            (f"{s}Buttock", "hip", _sided(s, 0.09, 0.0, -0.025)),
            (f"{s}Thigh", f"{s}Buttock", (0.0, 0.0, -0.025)),
            (f"{s}Shin", f"{s}Thigh", (0.0, 0.0, -0.42)),
            (f"{s}Foot", f"{s}Shin", (0.0, 0.0, -0.40)),
        ]
        ends[f"{s}Foot"] = tuple(TOE_TIP_OFFSET)
    # file order of the cgspeed hierarchy: spine/head, right arm, left arm, right leg, left leg
    return _build(rows, ends, "ZXY")


@lru_cache(maxsize=1)
def mixamo_skeleton() -> Skeleton:
    """A 24-joint Mixamo skeleton (``Hips`` root, toe base and toe end joints), metres z-up.

    Same proportions and rest pose as ``cmu_skeleton``; ``LeftToe_End`` sits at the toe tip.
    """
    rows: list[tuple[str, str | None, tuple[float, float, float]]] = [
        ("Hips", None, (0.0, 0.0, 0.0)),
        ("Spine", "Hips", (0.0, 0.005, 0.10)),
        ("Spine1", "Spine", (0.0, 0.005, 0.12)),
        ("Spine2", "Spine1", (0.0, 0.005, 0.14)),
        ("Neck", "Spine2", (0.0, 0.005, 0.14)),
        ("Head", "Neck", (0.0, -0.01, 0.08)),
    ]
    for side in ("Left", "Right"):
        rows += [
            (f"{side}Shoulder", "Spine2", _sided(side, 0.03, 0.005, 0.1)),
            (f"{side}Arm", f"{side}Shoulder", _sided(side, 0.14, 0.0, 0.0)),
            (f"{side}ForeArm", f"{side}Arm", _sided(side, 0.31, 0.0, 0.0)),
            (f"{side}Hand", f"{side}ForeArm", _sided(side, 0.26, 0.0, 0.0)),
        ]
    toe_base = (0.0, -0.11, -(ANKLE_HEIGHT - SOLE_RADIUS))
    for side in ("Left", "Right"):
        rows += [
            (f"{side}UpLeg", "Hips", _sided(side, 0.09, 0.0, -0.05)),
            (f"{side}Leg", f"{side}UpLeg", (0.0, 0.0, -0.42)),
            (f"{side}Foot", f"{side}Leg", (0.0, 0.0, -0.40)),
            (f"{side}ToeBase", f"{side}Foot", toe_base),
            (f"{side}Toe_End", f"{side}ToeBase", (0.0, TOE_TIP_OFFSET[1] - toe_base[1], 0.0)),
        ]
    ends = {"Head": (0.0, 0.0, 0.18), "LeftHand": (0.18, 0.0, 0.0), "RightHand": (-0.18, 0.0, 0.0)}
    return _build(rows, ends, "ZXY")


SKELETONS = {"cmu": cmu_skeleton, "mixamo": mixamo_skeleton}


def skeleton_by_name(name: str) -> Skeleton:
    """``cmu`` or ``mixamo``; BenchError naming the choices otherwise."""

    try:
        return SKELETONS[name]()
    except KeyError:
        raise BenchError(f"unknown skeleton {name!r} (choices: {', '.join(SKELETONS)})") from None
