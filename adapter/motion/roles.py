"""Humanoid joint roles: which skeleton joint plays root, spine, neck, head and each limb joint.

The method (paper Sec. 5-8) never needs a fixed hierarchy, only these roles (NOTES.md, "Frames
and units"). :func:`roles_for` finds them on any humanoid (adapter.motion.role_match: normalised
names, synonyms, topology); an explicit mapping (``--roles FILE.toml``, or
``Skeleton.role_names``) overrides any role. The presets below are the naming schemes we know by
name; a skeleton whose roles carry exactly a preset's names gets that preset's label.

Role keys: ``root``, ``spine`` (1-5 names, bottom -> top), ``neck``, ``head`` (both optional: a
rig without them uses the top of the spine), and per side ``l``/``r`` + ``shoulder`` (upper-arm
ball joint), ``elbow``, ``hand`` (wrist), ``hip`` (femur ball joint), ``knee``, ``foot`` (ankle),
optional ``toe`` (used for grounding and contacts when present).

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

import difflib
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from adapter.errors import RolesError
from adapter.motion.role_match import (
    SYNONYMS,
    Matcher,
    given_names,
    limb_by_lengths,
    side_by_geometry,
    topology_limbs,
)
from adapter.motion.skeleton import Skeleton

KEY_JOINTS = ("root", "lhand", "rhand", "lfoot", "rfoot")
SIDED = ("shoulder", "elbow", "hand", "hip", "knee", "foot")
REQUIRED_ROLES = ("root", "spine", "neck", "head") + tuple(
    f"{s}{r}" for r in SIDED for s in "lr")
OPTIONAL_ROLES = ("ltoe", "rtoe")
#: Keys of ``inspect --json``'s "roles" (null when absent).
REPORT_ROLES = ("root", "spine", "head", "lhand", "rhand", "lfoot", "rfoot", "ltoe", "rtoe")
SPINE_LENGTH = (1, 5)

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
    has_head: bool = True  # False: ``head`` (and maybe ``neck``) is the top of the spine
    has_neck: bool = True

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
            "root": n[self.root], "spine": tuple(n[j] for j in self.spine)}
        if self.has_neck:
            out["neck"] = n[self.neck]
        if self.has_head:
            out["head"] = n[self.head]
        for r in SIDED + (("toe",) if self.toe is not None else ()):
            pair = getattr(self, r)
            out[f"l{r}"], out[f"r{r}"] = n[pair[0]], n[pair[1]]
        return out

    def report(self, skeleton: Skeleton) -> dict[str, str | list[str] | None]:
        """:data:`REPORT_ROLES` -> joint name(s), None when absent (``inspect --json``)."""
        n = self.names(skeleton)
        return {k: (list(n[k]) if k == "spine" else n.get(k)) for k in REPORT_ROLES}  # type: ignore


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


PRESETS |= {
    # Biovision-era names: LeftShoulder is the upper arm, LeftHip the femur ball joint.
    "biovision": {"root": "Hips", "spine": ("Chest", "Chest2"), "neck": "Neck", "head": "Head",
                  **_sided("Left", "Right",
                           ("Shoulder", "Elbow", "Wrist", "Hip", "Knee", "Ankle")),
                  "ltoe": "LeftToe", "rtoe": "RightToe"},
    # MakeHuman / lowercase names.
    "makehuman": {"root": "hip", "spine": ("abdomen", "chest"), "neck": "neck", "head": "head",
                  **_sided("l", "r", ("shoulder", "elbow", "hand", "thigh", "shin", "foot")),
                  "ltoe": "ltoe", "rtoe": "rtoe"},
}


def _label(skeleton: Skeleton, roles: Roles, how: str) -> str:
    """A preset's name when the roles carry exactly its joint names (namespaces aside)."""
    found = {k: (tuple(_bare(x) for x in v) if isinstance(v, tuple) else _bare(v))
             for k, v in roles.names(skeleton).items()}
    for name, mapping in PRESETS.items():
        if all(found.get(k) == (tuple(v) if not isinstance(v, str) else v)
               for k, v in mapping.items() if k in REQUIRED_ROLES):
            return name
    return how


def _bare(name: str) -> str:
    """Joint name without a namespace prefix ("mixamorig:Hips" -> "Hips")."""
    return re.split(r"[:|]", name)[-1]


def roles_for(skeleton: Skeleton, given: Mapping[str, str | Sequence[str]] | None = None
              ) -> Roles:
    """Roles of any humanoid ``skeleton`` (adapter.motion.role_match), checked.

    ``given`` (else ``skeleton.role_names``) maps role keys to joint names and wins over what
    the names and topology say. RolesError lists, per missing role, the nearest joint names.
    """
    if given is None and getattr(skeleton, "role_names", ()):
        given = dict(skeleton.role_names)
    return _resolve(skeleton, dict(given or {}))


def _resolve(skel: Skeleton, given: dict) -> Roles:
    unknown = sorted(set(given) - set(REQUIRED_ROLES) - set(OPTIONAL_ROLES))
    if unknown:
        raise RolesError(f"unknown roles {', '.join(unknown)} (known: "
                         f"{', '.join(REQUIRED_ROLES + OPTIONAL_ROLES)})")
    try:
        g = given_names(skel, given)
    except KeyError as e:
        role, name = e.args[0]
        m = Matcher(skel)
        near = difflib.get_close_matches(name, list(skel.names), n=3, cutoff=0.4)
        raise RolesError(f"role {role}: no joint named {name!r} (nearest: "
                         f"{', '.join(near) or 'none'})") from None
    m = Matcher(skel)
    how = "given" if given else "names"
    hands = [g.get(f"{s}hand") for s in "lr"]
    feet = [g.get(f"{s}foot") for s in "lr"]
    for k, s in enumerate("lr"):
        hands[k] = hands[k] if hands[k] is not None else next(iter(m.named("hand", s)), None)
        feet[k] = feet[k] if feet[k] is not None else next(iter(m.named("foot", s)), None)
    if None in hands or None in feet:
        hands, feet, how = _by_topology(m, hands, feet)
    root = int(g.get("root", 0))
    chest = int(g["spine"][-1]) if "spine" in g else _lca(skel, hands[0], hands[1])
    spine = tuple(int(j) for j in g["spine"]) if "spine" in g else tuple(
        _between(skel, root, chest))
    if not spine:
        raise RolesError(f"the hands {skel.names[hands[0]]!r} and {skel.names[hands[1]]!r} "
                         f"branch at the root {skel.names[root]!r}: no spine between; pass "
                         "--roles FILE.toml")
    limb: dict[str, list[int]] = {r: [0, 0] for r in SIDED}
    toes: list[int | None] = [None, None]
    for k, s in enumerate("lr"):
        limb["hand"][k], limb["foot"][k] = hands[k], feet[k]
        for mid, end, stop in (("elbow", "hand", chest), ("shoulder", "elbow", chest),
                               ("knee", "foot", root), ("hip", "knee", root)):
            j = g.get(f"{s}{mid}")
            if j is None:
                j = m.nearest_ancestor(limb[end][k], mid, stop)
            if j is None:
                j = int(skel.parents[limb[end][k]])
            limb[mid][k] = int(j)
        t = g.get(f"{s}toe")
        if t is None:
            named = m.named("toe", within=feet[k])
            kids = skel.children(feet[k])
            t = named[0] if named else (kids[0] if len(kids) == 1 else None)
        toes[k] = t
    arms = {j for k in (0, 1) for j in skel.chain(hands[k])}
    head, neck, has_head, has_neck = _head_neck(m, chest, arms, g)
    toe = (int(toes[0]), int(toes[1])) if None not in toes else None
    if ("ltoe" in given) != ("rtoe" in given):
        raise RolesError("give both ltoe and rtoe, or neither")
    roles = Roles(root=root, spine=spine, neck=neck, head=head,
                  **{r: (int(limb[r][0]), int(limb[r][1])) for r in SIDED}, toe=toe,
                  preset=how, has_head=has_head, has_neck=has_neck)
    _check_chains(skel, roles)
    return replace(roles, preset=_label(skel, roles, how))


def _by_topology(m: Matcher, hands: list, feet: list) -> tuple[list[int], list[int], str]:
    """Hands and feet the names did not give, from the branch structure (see role_match)."""
    skel = m.skel
    try:
        legs, arms, _ = topology_limbs(m)
        ends: dict[str, list[int]] = {}
        for what, starts in (("hand", arms), ("foot", legs)):
            found = []
            for b in starts:
                named = m.named(what, within=b)
                found.append(named[0] if named else limb_by_lengths(skel, m.limb_path(b))[2])
            sides = [m.split[j][0] for j in found]
            if sides == ["r", "l"]:
                found = found[::-1]
            elif sides != ["l", "r"]:
                feet_pair = (feet[0], feet[1]) if None not in feet else None
                if not side_by_geometry(skel, found[0], found[1], feet_pair):
                    found = found[::-1]
            ends[what] = found
    except ValueError as e:
        missing = [f"{s}{r}" for r, v in (("hand", hands), ("foot", feet))
                   for s, j in zip("lr", v, strict=True) if j is None]
        near = "; ".join(f"{r}: nearest {', '.join(m.nearest_names(r[1:])) or 'none'}"
                         for r in missing)
        raise RolesError(f"skeleton with {skel.n_joints} joints ({', '.join(skel.names[:4])}, "
                         f"...): no joints for {', '.join(missing)} by name, and by topology "
                         f"{e} ({near}); pass --roles FILE.toml") from None
    hands = [h if h is not None else ends["hand"][k] for k, h in enumerate(hands)]
    feet = [f if f is not None else ends["foot"][k] for k, f in enumerate(feet)]
    return hands, feet, "topology"


def _head_neck(m: Matcher, chest: int, arms: set[int], g: dict) -> tuple[int, int, bool, bool]:
    """(head, neck, has_head, has_neck): named, else the chest's non-arm branch, else the
    spine top (absent)."""
    skel = m.skel
    head, neck = g.get("head"), g.get("neck")
    if head is None:
        named = [j for j in m.named("head", within=chest) if j not in arms]
        head = named[0] if named else None
    if head is None and neck is None:
        branch = [c for c in m.children[chest] if c not in arms]
        if branch:
            path = [max(branch, key=lambda c: m.size[c])]
            while len(m.children[path[-1]]) == 1:
                path.append(m.children[path[-1]][0])
            if len(path) >= 2:
                head = path[-1]
            elif m.parts[path[0]] in SYNONYMS["neck"]:
                neck = path[0]
            else:
                head = path[0]
    if neck is None and head is not None:
        path = _between(skel, chest, int(head))
        neck = path[0]
    if neck is None:
        named = [j for j in m.named("neck", within=chest) if j not in arms]
        neck = named[0] if named else None
    has_head, has_neck = head is not None, neck is not None and neck != head
    neck = int(neck) if neck is not None else chest
    head = int(head) if head is not None else neck
    return head, neck, has_head, has_neck


def _lca(skel: Skeleton, a: int, b: int) -> int:
    ca, cb = skel.chain(a), skel.chain(b)
    k = 0
    while k < min(len(ca), len(cb)) and ca[k] == cb[k]:
        k += 1
    return ca[k - 1]


def _between(skel: Skeleton, top: int, bottom: int) -> list[int]:
    chain = skel.chain(bottom)
    return chain[chain.index(top) + 1:] if top in chain else []


def roles_from_mapping(skeleton: Skeleton, mapping: Mapping[str, str | Sequence[str]],
                       preset: str = "custom", optional_missing_ok: bool = False) -> Roles:
    """Roles from a complete {role key: joint name} mapping, checked (no name matching).

    Checks: every required role given and naming an existing joint (exact name or without a
    namespace), spine length :data:`SPINE_LENGTH`, and the chains root -> spine -> neck -> head,
    shoulder -> elbow -> hand, hip -> knee -> foot (-> toe) descend the hierarchy.
    ``optional_missing_ok`` lets absent toe joints give ``toe=None``.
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
    lo, hi = SPINE_LENGTH
    if isinstance(spine_names, str) or not lo <= len(spine_names) <= hi:
        raise RolesError(f"spine must list {lo} to {hi} joints bottom -> top, got "
                         f"{spine_names!r}")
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
    """RolesError unless each role chain goes strictly down the hierarchy (an absent neck or
    head may repeat the joint above it)."""
    trunk = [roles.root, *roles.spine]
    trunk += [roles.neck] if roles.has_neck else []
    trunk += [roles.head] if roles.has_head else []
    chains = [("trunk", trunk)]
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
                                 f"{names[a]!r}; pass --roles FILE.toml")
    if roles.hand[0] == roles.hand[1] or roles.foot[0] == roles.foot[1]:
        raise RolesError("left and right hands (or feet) are the same joint")


def load_roles_toml(path: str) -> dict[str, str | tuple[str, ...]]:
    """Role -> joint name(s) from a TOML file (``lhand = "mixamorig:LeftHand"``,
    ``spine = ["Spine", "Chest"]``); RolesError naming the file and the bad key."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise RolesError(f"{path}: cannot read roles file ({e.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise RolesError(f"{path}: not a TOML file ({e})") from None
    data = data.get("roles", data) if isinstance(data.get("roles"), dict) else data
    out: dict[str, str | tuple[str, ...]] = {}
    for k, v in data.items():
        if k not in REQUIRED_ROLES + OPTIONAL_ROLES:
            raise RolesError(f"{path}: unknown role {k!r} (known: "
                             f"{', '.join(REQUIRED_ROLES + OPTIONAL_ROLES)})")
        if k == "spine" and isinstance(v, list) and v and all(isinstance(x, str) for x in v):
            out[k] = tuple(v)
        elif k != "spine" and isinstance(v, str):
            out[k] = v
        else:
            raise RolesError(f"{path}: role {k!r} must be a joint name"
                             f"{' list' if k == 'spine' else ''}, got {v!r}")
    return out
