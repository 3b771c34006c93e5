"""Humanoid joint roles: which skeleton joint plays root, spine, neck, head and each limb joint.

The method (paper Sec. 5-8) never needs a fixed hierarchy, only these roles (NOTES.md, "Frames
and units"). Presets cover the naming schemes we meet; ``roles_for`` picks one from the names.

Role keys (used by presets and :func:`roles_from_mapping`): ``root``, ``spine`` (2 or 3 names,
bottom -> top), ``neck``, ``head``, and per side ``l``/``r`` + ``shoulder`` (upper-arm ball joint),
``elbow``, ``hand`` (wrist), ``hip`` (femur ball joint), ``knee``, ``foot`` (ankle), optional
``toe``. Names match after stripping a namespace prefix ("mixamorig:Hips" -> "Hips").

Choice for the MotionBuilder-style CMU files (75_*.bvh), whose ``LowerBack``, ``Neck``,
``LeftShoulder``/``RightShoulder`` and ``LHipJoint``/``RHipJoint`` have zero OFFSET: roles name
the joint whose rotation moves a bone of its own, as in the CMU ASF they come from. Spine =
(``LowerBack``, ``Spine``, ``Spine1``) = ASF (lowerback, upperback, thorax): ``LowerBack`` sits
on the hips but rotates the 2-unit lumbar bone to ``Spine`` (the lumbar bend, distinct from the
root because it leaves the legs alone). Neck = ``Neck`` (ASF lowerneck, the bend at the base
of the neck; it rotates ``Neck1`` and ``Head``). The clavicle joints ``LeftShoulder`` and the
``LHipJoint`` offsets are not roles: the shoulder role is the ball joint ``LeftArm``, the hip role
``LeftUpLeg``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from adapter.errors import RolesError
from adapter.motion.skeleton import Skeleton

KEY_JOINTS = ("root", "lhand", "rhand", "lfoot", "rfoot")
SIDED = ("shoulder", "elbow", "hand", "hip", "knee", "foot")
REQUIRED_ROLES = ("root", "spine", "neck", "head") + tuple(
    f"{s}{r}" for r in SIDED for s in "lr")
OPTIONAL_ROLES = ("ltoe", "rtoe")

Pair = tuple[int, int]


@dataclass(frozen=True)
class Roles:
    """Joint indices of the humanoid roles; (left, right) pairs; ``toe`` None if absent."""

    root: int
    spine: tuple[int, ...]
    neck: int
    head: int
    shoulder: Pair
    elbow: Pair
    hand: Pair
    hip: Pair
    knee: Pair
    foot: Pair
    toe: Pair | None
    preset: str

    def key_joints(self) -> np.ndarray:
        """Indices of :data:`KEY_JOINTS`, in that order: root, lhand, rhand, lfoot, rfoot."""
        return np.array([self.root, self.hand[0], self.hand[1], self.foot[0], self.foot[1]])

    def limbs(self) -> list[tuple[int, int, int]]:
        """(ball, middle, end) joints of larm, rarm, lleg, rleg, for the limb IK stage (Sec. 8)."""
        return [(self.shoulder[s], self.elbow[s], self.hand[s]) for s in (0, 1)] + [
            (self.hip[s], self.knee[s], self.foot[s]) for s in (0, 1)]

    def names(self, skeleton: Skeleton) -> dict[str, str | tuple[str, ...]]:
        """Role key -> joint name(s) in ``skeleton`` (for reports and error messages)."""
        n = skeleton.names
        out: dict[str, str | tuple[str, ...]] = {
            "root": n[self.root], "spine": tuple(n[j] for j in self.spine),
            "neck": n[self.neck], "head": n[self.head]}
        for r in SIDED + (("toe",) if self.toe is not None else ()):
            pair = getattr(self, r)
            out[f"l{r}"], out[f"r{r}"] = n[pair[0]], n[pair[1]]
        return out


def _sided(left: str, right: str, names: Sequence[str]) -> dict[str, str]:
    return {f"l{r}": left + n for r, n in zip(SIDED, names, strict=True)} | {
        f"r{r}": right + n for r, n in zip(SIDED, names, strict=True)}


#: Preset name -> role mapping. ``ltoe``/``rtoe`` are used when present.
PRESETS: dict[str, dict[str, str | tuple[str, ...]]] = {
    # CMU, cgspeed Daz/Poser-friendly BVH (the 15 walk/run clips): no toe joints, the ankle's
    # End Site is the toe tip. Some Daz figures have lToe/rToe: used when present.
    "cmu_daz": {"root": "hip", "spine": ("abdomen", "chest"), "neck": "neck", "head": "head",
                **_sided("l", "r", ("Shldr", "ForeArm", "Hand", "Thigh", "Shin", "Foot")),
                "ltoe": "lToe", "rtoe": "rToe"},
    # CMU, cgspeed MotionBuilder-friendly BVH (75_*.bvh); see the module docstring.
    "cmu_motionbuilder": {"root": "Hips", "spine": ("LowerBack", "Spine", "Spine1"),
                          "neck": "Neck", "head": "Head",
                          **_sided("Left", "Right",
                                   ("Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot")),
                          "ltoe": "LeftToeBase", "rtoe": "RightToeBase"},
    # CMU ASF/AMC bone names (one joint per bone, at the bone's start): lwrist is the wrist.
    "cmu_asf": {"root": "root", "spine": ("lowerback", "upperback", "thorax"),
                "neck": "lowerneck", "head": "head",
                **_sided("l", "r", ("humerus", "radius", "wrist", "femur", "tibia", "foot")),
                "ltoe": "ltoes", "rtoe": "rtoes"},
    # Mixamo (the paper's character, Sec. 9), with or without the "mixamorig:" prefix.
    "mixamo": {"root": "Hips", "spine": ("Spine", "Spine1", "Spine2"), "neck": "Neck",
               "head": "Head",
               **_sided("Left", "Right", ("Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot")),
               "ltoe": "LeftToeBase", "rtoe": "RightToeBase"},
}


def _bare(name: str) -> str:
    """Joint name without a namespace prefix ("mixamorig:Hips" -> "Hips")."""
    return name.rsplit(":", 1)[-1]


def _required_names(mapping: Mapping[str, str | Sequence[str]]) -> list[str]:
    out: list[str] = []
    for role in REQUIRED_ROLES:
        v = mapping[role]
        out.extend([v] if isinstance(v, str) else list(v))
    return out


def roles_for(skeleton: Skeleton) -> Roles:
    """Roles of ``skeleton`` from the first preset whose joint names it all has.

    RolesError when none fits, naming the closest preset and the joint names it misses.
    """
    present = {_bare(n) for n in skeleton.names}
    misses: list[tuple[int, str, list[str]]] = []
    for name, mapping in PRESETS.items():
        missing = [n for n in _required_names(mapping) if n not in present]
        if not missing:
            return roles_from_mapping(skeleton, mapping, preset=name, optional_missing_ok=True)
        misses.append((len(missing), name, missing))
    best = min(misses)  # fewest missing; ties by preset name
    raise RolesError(f"skeleton with {skeleton.n_joints} joints ({', '.join(skeleton.names[:4])}"
                     f", ...) fits no humanoid preset; closest {best[1]!r} lacks joints "
                     f"{', '.join(best[2])}")


def roles_from_mapping(skeleton: Skeleton, mapping: Mapping[str, str | Sequence[str]],
                       preset: str = "custom", optional_missing_ok: bool = False) -> Roles:
    """Roles from {role key: joint name} (``spine``: 2 or 3 names bottom -> top), checked.

    Checks: every required role given and naming an existing joint, spine length 2-3, and the
    chains root -> spine -> neck -> head, shoulder -> elbow -> hand, hip -> knee -> foot (-> toe)
    descend the hierarchy. ``optional_missing_ok`` lets absent toe joints give ``toe=None``.
    """
    unknown_roles = sorted(set(mapping) - set(REQUIRED_ROLES) - set(OPTIONAL_ROLES))
    if unknown_roles:
        raise RolesError(f"unknown roles {', '.join(unknown_roles)} (known: "
                         f"{', '.join(REQUIRED_ROLES + OPTIONAL_ROLES)})")
    absent = [r for r in REQUIRED_ROLES if r not in mapping]
    if absent:
        raise RolesError(f"mapping lacks roles {', '.join(absent)}")
    index = {_bare(n): i for i, n in enumerate(skeleton.names)}
    index.update({n: i for i, n in enumerate(skeleton.names)})
    missing: list[str] = []

    def idx(role: str, name: str) -> int:
        if name not in index:
            missing.append(f"{name} ({role})")
            return -1
        return index[name]

    spine_names = mapping["spine"]
    if isinstance(spine_names, str) or not 2 <= len(spine_names) <= 3:
        raise RolesError(f"spine must list 2 or 3 joints bottom -> top, got {spine_names!r}")
    ix = {r: idx(r, str(mapping[r])) for r in REQUIRED_ROLES if r != "spine"}
    spine = tuple(idx("spine", n) for n in spine_names)
    toe: Pair | None = None
    toe_names = (mapping.get("ltoe"), mapping.get("rtoe"))
    if all(t is not None for t in toe_names):
        if optional_missing_ok and not all(_bare(str(t)) in index for t in toe_names):
            toe = None
        else:
            toe = (idx("ltoe", str(toe_names[0])), idx("rtoe", str(toe_names[1])))
    elif any(t is not None for t in toe_names):
        raise RolesError("give both ltoe and rtoe, or neither")
    if missing:
        raise RolesError(f"skeleton has no joints {', '.join(missing)}")
    roles = Roles(root=ix["root"], spine=spine, neck=ix["neck"], head=ix["head"],
                  **{r: (ix[f"l{r}"], ix[f"r{r}"]) for r in SIDED}, toe=toe, preset=preset)
    _check_chains(skeleton, roles)
    return roles


def _check_chains(skeleton: Skeleton, roles: Roles) -> None:
    """RolesError unless each role chain goes strictly down the hierarchy."""
    chains = [("trunk", [roles.root, *roles.spine, roles.neck, roles.head])]
    for s, side in enumerate(("left", "right")):
        chains.append((f"{side} arm", [roles.spine[-1], roles.shoulder[s], roles.elbow[s],
                                       roles.hand[s]]))
        leg = [roles.root, roles.hip[s], roles.knee[s], roles.foot[s]]
        if roles.toe is not None:
            leg.append(roles.toe[s])
        chains.append((f"{side} leg", leg))
    names = skeleton.names
    for what, chain in chains:
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            if a == b or a not in skeleton.chain(b):
                raise RolesError(f"{what}: joint {names[b]!r} does not descend from "
                                 f"{names[a]!r}")
