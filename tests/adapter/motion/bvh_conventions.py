"""Write a world motion as BVH text in a chosen exporter convention, independently of the reader.

Used to make the files in ``data/conventions/`` (``python tests/adapter/motion/bvh_conventions.py``
rewrites them) and by the property tests, which apply random conventions to a CMU clip. The
writer uses scipy's Euler angles and its own FK-free text layout: nothing of adapter.motion.bvh*.

Conventions: ``names`` (joint renaming), ``unit`` (metres per file unit), ``up`` ("y" | "z"),
``root_offset`` ("zero": OFFSET 0 + absolute channels, CMU; "rest": OFFSET = the rest position,
absolute channels, Mixamo/LAFAN), ``six`` (6 channels on every joint, position channels = the
bone offset), ``reference`` (a static floor joint above the root, the walk in the root's own
channels), ``drop`` (leaf joints left out), ``merge`` (a joint folded into its parent: its offset
added to its children's, its rotation must be identity).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

# world (z up) -> y-up file axes: (x, y, z) -> (x, z, -y); a z-up file uses world axes
TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
ORDER = "ZXY"


@dataclass
class Clip:
    """A world clip: names, parents, offsets (J, 3) m, end sites {j: (3,)}, root (F, 3) m,
    local rotation matrices (F, J, 3, 3), fps."""

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    end_sites: dict[int, np.ndarray]
    root: np.ndarray
    rot: np.ndarray
    fps: float

    def positions(self) -> np.ndarray:
        F, J = self.rot.shape[:2]
        pos = np.zeros((F, J, 3))
        R = np.zeros((F, J, 3, 3))
        for j in range(J):
            p = self.parents[j]
            if p < 0:
                pos[:, j], R[:, j] = self.root, self.rot[:, j]
            else:
                pos[:, j] = pos[:, p] + R[:, p] @ self.offsets[j]
                R[:, j] = R[:, p] @ self.rot[:, j]
        return pos


@dataclass
class Convention:
    names: dict[str, str] = field(default_factory=dict)
    unit: float = 0.01
    up: str = "y"
    root_offset: str = "zero"
    six: bool = False
    reference: bool = False
    drop: tuple[str, ...] = ()
    merge: tuple[str, ...] = ()


def write(clip: Clip, conv: Convention) -> str:
    """BVH text of ``clip`` in convention ``conv``."""
    A = TO_Y_UP if conv.up == "y" else np.eye(3)
    keep = [j for j in range(len(clip.names))
            if clip.names[j] not in conv.drop and clip.names[j] not in conv.merge]
    offsets = clip.offsets.copy()
    parents = list(clip.parents)
    for j, n in enumerate(clip.names):
        if n in conv.merge:
            for c in range(len(parents)):
                if parents[c] == j:
                    parents[c] = parents[j]
                    offsets[c] = offsets[c] + offsets[j]
    name = [conv.names.get(n, n) for n in clip.names]
    F = clip.root.shape[0]
    pos_file = clip.root @ A.T / conv.unit
    rest_root = pos_file[0] * np.array([0, 1, 0]) if conv.up == "y" else pos_file[0] * [0, 0, 1]
    out = ["HIERARCHY"]
    cols: list[np.ndarray] = []
    depth0 = 0
    if conv.reference:
        out += ["ROOT Reference", "{", "\tOFFSET 0 0 0",
                "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
        cols.append(np.zeros((F, 6)))
        depth0 = 1
    children = {j: [c for c in keep if parents[c] == j] for j in keep}

    def vec(v: np.ndarray) -> str:
        return " ".join(f"{x:.9g}" for x in v + 0.0)

    def euler(j: int) -> np.ndarray:
        R = A @ clip.rot[:, j] @ A.T
        e = Rotation.from_matrix(R).as_euler(ORDER, degrees=True)
        return e  # columns in ORDER: Z, X, Y

    stack: list[tuple[int, int, bool]] = [(keep[0], depth0, False)]
    while stack:
        j, d, closing = stack.pop()
        ind = "\t" * d
        if closing:
            if j in clip.end_sites and not children[j]:
                out += [f"{ind}\tEnd Site", f"{ind}\t{{",
                        f"{ind}\t\tOFFSET {vec(A @ clip.end_sites[j] / conv.unit)}", f"{ind}\t}}"]
            out.append(f"{ind}}}")
            continue
        is_root = parents[j] < 0
        off = A @ offsets[j] / conv.unit
        kw = "ROOT" if is_root and not conv.reference else "JOINT"
        out += [f"{ind}{kw} {name[j]}", f"{ind}{{"]
        rot = "Zrotation Xrotation Yrotation"
        if is_root:
            o = rest_root if conv.root_offset == "rest" else np.zeros(3)
            out += [f"{ind}\tOFFSET {vec(o)}",
                    f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}"]
            cols.append(np.concatenate([pos_file, euler(j)], axis=1))
        elif conv.six:
            out += [f"{ind}\tOFFSET {vec(off)}",
                    f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}"]
            cols.append(np.concatenate([np.tile(off, (F, 1)), euler(j)], axis=1))
        else:
            out += [f"{ind}\tOFFSET {vec(off)}", f"{ind}\tCHANNELS 3 {rot}"]
            cols.append(euler(j))
        stack.append((j, d, True))
        for c in reversed(children[j]):
            stack.append((c, d + 1, False))
    if conv.reference:
        out.append("}")
    block = np.concatenate(cols, axis=1)
    out += ["MOTION", f"Frames: {F}", f"Frame Time: {1.0 / clip.fps:.9g}"]
    out += [" ".join(f"{x:.9g}" for x in row + 0.0) for row in block]
    return "\n".join(out) + "\n"


# ---- the canonical synthetic walker (world z up, metres, facing -y, left = +x) ----------------

JOINTS = [  # name, parent, offset (m, world)
    ("Hips", None, (0, 0, 0)),
    ("Spine", "Hips", (0, 0, 0.10)), ("Spine1", "Spine", (0, 0, 0.15)),
    ("Neck", "Spine1", (0, 0, 0.22)), ("Head", "Neck", (0, 0, 0.10)),
    *[j for s, x in (("Left", 1), ("Right", -1)) for j in (
        (f"{s}Shoulder", "Spine1", (0.04 * x, 0, 0.18)), (f"{s}Arm", f"{s}Shoulder", (0.14 * x, 0, 0)),
        (f"{s}ForeArm", f"{s}Arm", (0.28 * x, 0, 0)), (f"{s}Hand", f"{s}ForeArm", (0.25 * x, 0, 0)),
        (f"{s}UpLeg", "Hips", (0.09 * x, 0, -0.05)), (f"{s}Leg", f"{s}UpLeg", (0, 0, -0.42)),
        (f"{s}Foot", f"{s}Leg", (0, 0, -0.42)), (f"{s}ToeBase", f"{s}Foot", (0, -0.12, -0.06)))],
]
END_SITES = {"Head": (0, 0, 0.18), "LeftHand": (0.08, 0, 0), "RightHand": (-0.08, 0, 0),
             "LeftToeBase": (0, -0.06, 0), "RightToeBase": (0, -0.06, 0)}


def walker(frames: int = 60, fps: float = 30.0, speed: float = 1.2) -> Clip:
    """A 2 s walk along -y: hip and knee swing, arms counter-swing, trunk twist, pelvis bob."""
    names = [n for n, _, _ in JOINTS]
    parents = [-1 if p is None else names.index(p) for _, p, _ in JOINTS]
    offsets = np.array([o for _, _, o in JOINTS], float)
    t = np.arange(frames) / fps
    ph = 2 * np.pi * 0.9 * t
    root = np.stack([0.02 * np.sin(ph / 2), -speed * t, 0.93 + 0.01 * np.cos(2 * ph)], axis=1)
    rot = np.tile(np.eye(3), (frames, len(names), 1, 1))

    def set_(n: str, axis: str, deg: np.ndarray) -> None:
        rot[:, names.index(n)] = Rotation.from_euler(axis, deg[:, None], degrees=True).as_matrix()

    set_("Hips", "z", 5 * np.sin(ph))
    set_("Spine", "z", -4 * np.sin(ph))
    for s, sign in (("Left", 1), ("Right", -1)):
        set_(f"{s}UpLeg", "x", 25 * sign * np.sin(ph))
        set_(f"{s}Leg", "x", -np.maximum(0, 35 * np.sin(ph + sign * np.pi / 2)))
        set_(f"{s}Foot", "x", 10 * sign * np.sin(ph))
        set_(f"{s}Arm", "y", sign * (70 + 15 * np.sin(ph)))
        set_(f"{s}ForeArm", "z", -sign * 20 * np.ones_like(ph))
    ends = {names.index(n): np.array(o, float) for n, o in END_SITES.items()}
    return Clip(names, parents, offsets, ends, root, rot, fps)


BIOVISION = {"Spine": "Chest", "Spine1": "Chest2", **{
    f"{s}{a}": f"{s}{b}" for s in ("Left", "Right") for a, b in (
        ("Shoulder", "Collar"), ("Arm", "Shoulder"), ("ForeArm", "Elbow"), ("Hand", "Wrist"),
        ("UpLeg", "Hip"), ("Leg", "Knee"), ("Foot", "Ankle"), ("ToeBase", "Toe"))}}
MAKEHUMAN = {"Hips": "hip", "Spine": "abdomen", "Spine1": "chest", "Neck": "neck", "Head": "head",
             **{f"{s}{a}": f"{s[0].lower()}{b}" for s in ("Left", "Right") for a, b in (
                 ("Shoulder", "collar"), ("Arm", "shoulder"), ("ForeArm", "elbow"),
                 ("Hand", "hand"), ("UpLeg", "thigh"), ("Leg", "shin"), ("Foot", "foot"),
                 ("ToeBase", "toe"))}}
MIXAMO7 = {n: f"mixamorig7:{n}" for n, _, _ in JOINTS}
BIPED = {"Hips": "Bip01 Pelvis", "Spine": "Bip01 Spine", "Spine1": "Bip01 Spine1",
         "Neck": "Bip01 Neck", "Head": "Bip01 Head", **{
             f"{s}{a}": f"Bip01 {s[0]} {b}" for s in ("Left", "Right") for a, b in (
                 ("Shoulder", "Clavicle"), ("Arm", "UpperArm"), ("ForeArm", "Forearm"),
                 ("Hand", "Hand"), ("UpLeg", "Thigh"), ("Leg", "Calf"), ("Foot", "Foot"),
                 ("ToeBase", "Toe0"))}}

#: file name -> convention (the synthetic files of tests/adapter/motion/data/conventions)
FILES: dict[str, Convention] = {
    "six_channels_walk_in_hips.bvh": Convention(six=True, reference=True),
    "biovision_names.bvh": Convention(names=BIOVISION),
    "makehuman_lowercase.bvh": Convention(names=MAKEHUMAN),
    "mixamorig7_prefix.bvh": Convention(names=MIXAMO7, root_offset="rest"),
    "lafan_lefttoe.bvh": Convention(names={"LeftToeBase": "LeftToe", "RightToeBase": "RightToe"},
                                    root_offset="rest"),
    "no_head.bvh": Convention(drop=("Head",)),
    "one_spine_no_neck.bvh": Convention(names={"Spine": "Chest"}, merge=("Spine1", "Neck")),
    "zup_millimetres.bvh": Convention(unit=0.001, up="z"),
    "inches.bvh": Convention(unit=0.0254),
    "giant_rig.bvh": Convention(unit=0.01 / 2.1, names=MIXAMO7),
    "rest_offset_absolute.bvh": Convention(root_offset="rest"),
    # 3ds Max Biped: names with spaces, z up, inches
    "biped_zup_inches.bvh": Convention(names=BIPED, unit=0.0254, up="z"),
}


def main() -> None:
    out = Path(__file__).parent / "data" / "conventions"
    out.mkdir(parents=True, exist_ok=True)
    clip = walker()
    for name, conv in FILES.items():
        (out / name).write_text(write(clip, conv))
        print(f"wrote {out / name}")


if __name__ == "__main__":
    main()
