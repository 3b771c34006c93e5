"""Find the humanoid roles of any skeleton: normalised names, synonyms, then topology.

Names are normalised before matching: a namespace (``mixamorig:``, ``mixamorig7:``, ``a|b``) is
dropped, camelCase and separators (``_ - . space``) split words, case is ignored, and a side
word (Left/Right/L/R/l/r, as a prefix or a suffix, or glued to a known part: ``lhand``) is taken
off: ``mixamorig7:LeftUpLeg`` -> (left, "upleg"), ``hand_R`` -> (right, "hand"), ``lShldr`` ->
(left, "shldr"). A joint plays a role when its part word is one of the role's synonyms.

Resolution, each step keeping the chains the method needs:
1. hands and feet by name (per side, the one nearest the root); where names fail, by topology:
   the root's two smaller limb branches are the legs, its largest branch the trunk; the trunk
   splits (the chest) into two arms and, when present, the neck/head branch; along a limb the two
   longest consecutive bones are the upper and lower limb.
2. elbow/knee and shoulder/hip: the nearest ancestor with a matching name, else the parent (so
   twist joints, collars and zero-length pelvis bones are skipped when named).
3. spine = the joints from the root up to the chest (the lowest common ancestor of the hands);
   head = a joint named "head" above the chest (else the end of the non-arm branch), neck = the
   first joint of that branch; both optional. Toes = the joint below the foot, when present.
4. sides: the side word; where there is none, geometry (left = up x forward, forward from the
   toes).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping

import numpy as np

from adapter.motion.skeleton import Skeleton, fk

SYNONYMS: dict[str, tuple[str, ...]] = {
    "hand": ("wrist", "hand"),
    "elbow": ("forearm", "elbow", "lowerarm", "radius", "ulna", "lowarm", "forearm"),
    "shoulder": ("arm", "upperarm", "shoulder", "humerus", "shldr", "uparm"),
    "collar": ("collar", "clavicle", "clav"),
    "foot": ("foot", "ankle"),
    "knee": ("leg", "shin", "knee", "calf", "lowerleg", "tibia", "lowleg", "crus"),
    "hip": ("upleg", "thigh", "hip", "femur", "upperleg", "uleg"),
    "toe": ("toe", "toes", "toebase", "ball", "toe0", "foottoe"),
    "head": ("head",),
    "neck": ("neck", "lowerneck", "neck0"),
}
_PART_WORDS = sorted({w for syn in SYNONYMS.values() for w in syn}, key=len, reverse=True)
_SIDE_WORDS = {"left": "l", "l": "l", "lft": "l", "right": "r", "r": "r", "rgt": "r", "rt": "r"}
_CAMEL1 = re.compile(r"([a-z0-9])([A-Z])")
_CAMEL2 = re.compile(r"([A-Z]+)([A-Z][a-z])")
_DIGITS = re.compile(r"\d+")


def split_name(name: str) -> tuple[str | None, str]:
    """(side "l" | "r" | None, part word) of a joint name, see the module docstring."""
    bare = re.split(r"[:|]", name)[-1]
    spaced = _CAMEL2.sub(r"\1 \2", _CAMEL1.sub(r"\1 \2", bare))
    words = [w for w in re.split(r"[^A-Za-z0-9]+", spaced) if w]
    words = [w.lower() for w in words]
    side = None
    at = [i for i, w in enumerate(words) if w in _SIDE_WORDS]
    if len(words) > 1 and at:
        i = at[0] if words[at[0]] in ("left", "right") or len(at) == 1 else at[-1]
        side = _SIDE_WORDS[words[i]]
        # words before a side word in the middle are a rig prefix ("Bip01 L Hand")
        words = words[i + 1:] if 0 < i < len(words) - 1 else words[:i] + words[i + 1:]
    elif any(w.startswith(("left", "right")) for w in words):
        # a side glued to the part ("LEFTHAND"), maybe after a rig prefix ("Character1_")
        i = next(k for k, w in enumerate(words) if w.startswith(("left", "right")))
        n = 4 if words[i].startswith("left") else 5
        side, words = _SIDE_WORDS[words[i][:n]], [words[i][n:], *words[i + 1:]]
    else:  # "lhand", "rShldr" glued, maybe after a rig prefix ("Character1_lhand")
        for i, w in enumerate(words):
            rest = w[1:]
            if w[:1] in "lr" and any(rest == p or (rest.startswith(p) and not
                                                   rest[len(p):].isalpha())
                                     for p in _PART_WORDS):
                side, words = w[0], [rest, *words[i + 1:]]
                break
    # a rig prefix without a side word ("Bip01 Head", "Character1_Hips"): the longest tail of
    # the words that is a part word names the joint
    for i in range(len(words)):
        tail = "".join(words[i:])
        if tail in _PART_WORDS or _DIGITS.sub("", tail) in _PART_WORDS:
            return side, tail
    return side, "".join(words)


def part(key: str) -> str:
    """Part word without digits ("spine1" -> "spine", "toe0" stays a toe via its synonym)."""
    return key if key in _PART_WORDS else _DIGITS.sub("", key)


class Matcher:
    """Normalised names of one skeleton, with chain helpers."""

    def __init__(self, skel: Skeleton) -> None:
        self.skel = skel
        self.split = [split_name(n) for n in skel.names]
        self.parts = [part(k) for _, k in self.split]
        self.depth = np.array([len(skel.chain(j)) - 1 for j in range(skel.n_joints)])
        self.children = [skel.children(j) for j in range(skel.n_joints)]
        size = np.ones(skel.n_joints, dtype=int)
        for j in range(skel.n_joints - 1, 0, -1):  # parents come before children
            size[skel.parents[j]] += size[j]
        self.size = size

    def named(self, role: str, side: str | None = None, within: int | None = None) -> list[int]:
        """Joints whose part word is a synonym of ``role`` (``side`` if given), nearest the
        root first; ``within``: only descendants of that joint."""
        syn = SYNONYMS[role]
        out = [j for j in range(self.skel.n_joints) if self.parts[j] in syn
               and (side is None or self.split[j][0] == side)
               and (within is None or within in self.skel.chain(j))]
        return sorted(out, key=lambda j: (int(self.depth[j]), syn.index(self.parts[j]), j))

    def nearest_ancestor(self, j: int, role: str, stop: int) -> int | None:
        """Nearest strict ancestor of ``j`` below ``stop`` named as ``role``."""
        chain = self.skel.chain(j)[:-1]
        if stop in chain:
            chain = chain[chain.index(stop) + 1:]
        for a in reversed(chain):
            if self.parts[a] in SYNONYMS[role]:
                return a
        return None

    def limb_path(self, start: int) -> list[int]:
        """From ``start`` down the child with the largest subtree to a leaf."""
        path = [start]
        while self.children[path[-1]]:
            path.append(max(self.children[path[-1]], key=lambda c: (self.size[c], -c)))
        return path

    def nearest_names(self, role: str, n: int = 3) -> list[str]:
        """Joint names closest to the role's synonyms (for error messages)."""
        keys = {self.split[j][1]: self.skel.names[j] for j in range(self.skel.n_joints)}
        hits: list[str] = []
        for w in SYNONYMS.get(role, (role,)):
            for k in difflib.get_close_matches(w, list(keys), n=n, cutoff=0.5):
                if keys[k] not in hits:
                    hits.append(keys[k])
        return hits[:n]


def limb_by_lengths(skel: Skeleton, path: list[int]) -> tuple[int, int, int, int | None]:
    """(ball, middle, end, after-end or None) on a limb path: the two longest consecutive bones
    are upper and lower limb (their lengths are offsets of ``middle`` and ``end``)."""
    L = skel.bone_lengths()
    if len(path) < 3:
        raise ValueError("limb too short")
    best = max(range(1, len(path) - 1), key=lambda i: (L[path[i]] + L[path[i + 1]], -i))
    after = path[best + 2] if best + 2 < len(path) else None
    return path[best - 1], path[best], path[best + 1], after


def topology_limbs(m: Matcher) -> tuple[list[int], list[int], list[int]]:
    """(leg branch starts, arm branch starts, head branch starts) by topology alone."""
    kids = sorted(m.children[0], key=lambda c: -m.size[c])
    if len(kids) < 3:
        raise ValueError("the root has fewer than 3 branches (trunk and two legs)")
    trunk, legs = kids[0], kids[1:3]
    hub = trunk
    while len([c for c in m.children[hub] if m.children[c]]) < 2:
        if not m.children[hub]:
            raise ValueError("the trunk does not split into arms")
        hub = max(m.children[hub], key=lambda c: m.size[c])
    branches = sorted([c for c in m.children[hub] if m.children[c]], key=lambda c: -m.size[c])
    if len(branches) >= 3:
        # the arms are the two branches most alike in size; the rest hold the head
        pairs = [(abs(m.size[a] - m.size[b]), i, k) for i, a in enumerate(branches)
                 for k, b in enumerate(branches) if i < k]
        _, i, k = min(pairs)
        arms = [branches[i], branches[k]]
        heads = [b for b in branches if b not in arms]
    else:
        arms, heads = branches[:2], []
    heads += [c for c in m.children[hub] if not m.children[c] and c not in arms]
    return legs, arms, heads


def side_by_geometry(skel: Skeleton, a: int, b: int, feet: tuple[int, int] | None) -> bool:
    """Whether joint ``a`` is on the left of ``b`` in the rest pose (z up), facing from the feet:
    forward = mean foot -> toe direction (else -y, the BVH y-up facing +z read as world -y)."""
    rest = np.tile([1.0, 0.0, 0.0, 0.0], (skel.n_joints, 1))
    pos, rot = fk(skel, np.zeros(3), rest)
    fwd = np.array([0.0, -1.0, 0.0])
    if feet is not None:
        tips = [skel.end_sites[f] if f in skel.end_sites else None for f in feet]
        tips += [pos[c] - pos[f] for f in feet for c in skel.children(f)]
        tips = [t for t in tips if t is not None and np.linalg.norm(t[:2]) > 1e-9]
        if tips:
            d = np.mean([t / np.linalg.norm(t) for t in tips], axis=0)
            if np.linalg.norm(d[:2]) > 1e-6:
                fwd = np.array([d[0], d[1], 0.0]) / np.linalg.norm(d[:2])
    left = np.cross([0.0, 0.0, 1.0], fwd)
    return float((pos[a] - pos[b]) @ left) >= 0.0


def given_names(skel: Skeleton, mapping: Mapping[str, object]) -> dict[str, int | list[int]]:
    """Role key -> joint index for an explicit mapping (names matched exactly, then without a
    namespace prefix); KeyError(role, name) when a name is not in the skeleton."""
    index = {n: i for i, n in enumerate(skel.names)}
    bare = {re.split(r"[:|]", n)[-1]: i for i, n in enumerate(skel.names)}
    out: dict[str, int | list[int]] = {}
    for role, v in mapping.items():
        names = [v] if isinstance(v, str) else list(v)  # type: ignore[arg-type]
        idx = []
        for n in names:
            n = str(n)
            if n in index:
                idx.append(index[n])
            elif re.split(r"[:|]", n)[-1] in bare:
                idx.append(bare[re.split(r"[:|]", n)[-1]])
            else:
                raise KeyError((role, n))
        out[role] = idx[0] if isinstance(v, str) else idx
    return out
