"""Acclaim ASF (skeleton) / AMC (motion) reader, converted to the project's data model.

ASF/AMC forward kinematics (Acclaim convention, file axes, y up): every bone ``b`` has a rest
``direction`` d_b (unit vector, *global* coordinates at the rest pose), a ``length`` L_b, and a
local frame C_b given by its ``axis`` angles (rotations applied in the order written, i.e.
"XYZ" -> C = Rz @ Ry @ Rx). An AMC frame gives the bone's dof angles; in dof order
("rx rz" -> M = Rz @ Rx) they form M_b, and

    W_b = W_parent @ C_b @ M_b @ C_b^-1,     end_b = end_parent + L_b * W_b @ d_b,

with the root's W = C_root @ M_root @ C_root^-1 and end_root = position + AMC translation.
At rest W = I for every bone, which is why directions are global.

Mapping to :class:`adapter.motion.skeleton.Skeleton` (p_j = p_parent + R_parent @ offset_j): one joint
per ASF bone, placed at the bone's *start* (= the parent bone's end), so offset_j = L_parent *
d_parent and the joint's local rotation is C_b @ M_b @ C_b^-1 (then R_j = W_b exactly). Leaf
bones get an End Site at L_b * d_b. Bones without dof (``lhipjoint``) are joints with identity
rotation. Axes: file (x, y, z) -> world (x, -z, y) (the matrix A below), applied by conjugation
(R -> A R A^T, v -> A v), and lengths are scaled to metres: ASF ``:units length f`` means the
numbers are inches times f, so 1 unit = (1 / f) * 0.0254 m (CMU: f = 0.45 -> 0.056444 m).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from adapter.errors import ASFError
from adapter.motion.axes import Y_UP_TO_Z_UP
from adapter.motion.rotations import mat_to_quat
from adapter.motion.skeleton import Motion, Skeleton

INCH_M = 0.0254
_ROT_DOFS = ("rx", "ry", "rz")
_ROOT_TOKENS = ("TX", "TY", "TZ", "RX", "RY", "RZ")


@dataclass(frozen=True)
class AsfBone:
    """One ``:bonedata`` block, in file units and file axes (angles in degrees)."""

    id: int
    name: str
    direction: np.ndarray  # (3,) unit, global rest coordinates
    length: float  # file units
    axis: np.ndarray  # (3,) degrees
    axis_order: str  # e.g. "XYZ"
    dof: tuple[str, ...]  # e.g. ("rx", "rz")
    limits: tuple[tuple[float, float], ...]  # one (min, max) per dof, degrees


@dataclass(frozen=True)
class AsfSkeleton:
    """A parsed ASF file. ``parents`` maps a bone name to its parent ("root" at the top)."""

    path: str
    name: str
    mass: float
    length_factor: float  # ``:units length``: file numbers = inches * length_factor
    angle_unit: str  # "deg" | "rad"
    root_order: tuple[str, ...]  # e.g. ("TX", "TY", "TZ", "RX", "RY", "RZ")
    root_axis: str  # e.g. "XYZ"
    root_position: np.ndarray  # (3,) file units
    root_orientation: np.ndarray  # (3,) in angle_unit
    bones: tuple[AsfBone, ...]  # in hierarchy order (parents before children)
    parents: dict[str, str]

    @property
    def metres_per_unit(self) -> float:
        """Metres per file length unit: (1 / length_factor) * 0.0254."""
        return INCH_M / self.length_factor

    def bone(self, name: str) -> AsfBone:
        for b in self.bones:
            if b.name == name:
                return b
        raise ASFError(f"{self.path}: no bone named {name!r}")

    @property
    def units(self) -> str:
        """Human-readable units, recorded on the Motion's ``source``."""
        return (f"length {self.length_factor:g} (1 unit = {self.metres_per_unit:.6f} m), "
                f"angle {self.angle_unit}")

    def to_skeleton(self) -> Skeleton:
        """The project's Skeleton: joint 0 = root, one joint per bone at its start, z-up metres."""
        s, A = self.metres_per_unit, Y_UP_TO_Z_UP
        names = ["root"] + [b.name for b in self.bones]
        index = {n: i for i, n in enumerate(names)}
        parents = np.full(len(names), -1, dtype=int)
        offsets = np.zeros((len(names), 3))
        by_name = {b.name: b for b in self.bones}
        for b in self.bones:
            p = self.parents[b.name]
            parents[index[b.name]] = index[p]
            if p != "root":
                pb = by_name[p]
                offsets[index[b.name]] = A @ (pb.direction * pb.length) * s
        has_child = set(self.parents.values())
        end_sites = {index[b.name]: A @ (b.direction * b.length) * s
                     for b in self.bones if b.name not in has_child}
        return Skeleton(tuple(names), parents, offsets, end_sites, ("ZYX",) * len(names))


def _axis_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """C for an ``axis`` line: rotations applied in the written order (extrinsic)."""
    return Rotation.from_euler(order.lower(), angles_deg, degrees=True).as_matrix()


# ---------------------------------------------------------------------------------------------
# ASF parsing


def _floats(tokens: list[str], path: str, line: int, what: str) -> np.ndarray:
    try:
        return np.array([float(t) for t in tokens], dtype=float)
    except ValueError:
        bad = " ".join(tokens)
        raise ASFError(f"{path}:{line}: {what}: non-numeric value in {bad!r}") from None


def _parse_limits(text: str, path: str, line: int) -> list[tuple[float, float]]:
    """``(-160.0 20.0) (-70 70)`` -> [(-160, 20), (-70, 70)]; ``inf`` allowed."""
    out = []
    for chunk in text.replace(")", " ").split("(")[1:]:
        v = _floats(chunk.split(), path, line, "limits")
        if v.size != 2:
            raise ASFError(f"{path}:{line}: limits: expected (min max), got ({chunk.strip()})")
        out.append((float(v[0]), float(v[1])))
    return out


MSG_BONE_ROOT = ("{path}:{line}: a bone named 'root' in :bonedata (the ASF root is implicit; "
                 "rename the bone)")


def read_asf(path: str | Path) -> AsfSkeleton:
    """Parse an ASF file; ASFError "FILE:LINE: what" on anything malformed."""
    path = str(path)
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as e:
        raise ASFError(f"{path}: cannot read ASF file ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ASFError(f"{path}: not a text ASF file (byte {e.start} is not UTF-8)") from None
    units = {"mass": 1.0, "length": 1.0, "angle": "deg"}
    root = {"order": None, "axis": "XYZ", "position": np.zeros(3), "orientation": np.zeros(3)}
    name = ""
    bones: dict[str, tuple[AsfBone, int]] = {}
    children: list[tuple[str, list[str], int]] = []
    section = None
    cur: dict | None = None
    limits_open = False  # continuation lines of a ``limits`` entry
    for ln, raw in enumerate(lines, start=1):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        tok = text.split()
        key = tok[0]
        if key.startswith(":"):
            section = key
            limits_open = False
            if key == ":name":
                name = " ".join(tok[1:])
            elif key not in (":version", ":units", ":documentation", ":root", ":bonedata",
                             ":hierarchy", ":skin"):
                raise ASFError(f"{path}:{ln}: unknown keyword {key!r}")
            continue
        if section == ":documentation" or section == ":version" or section == ":skin":
            continue
        if (len(tok) == 1 and section in (":units", ":root", ":bonedata")
                and key not in ("begin", "end", "limits")):
            raise ASFError(f"{path}:{ln}: keyword {key!r} has no value")
        if section == ":units":
            if len(tok) != 2 or key not in units:
                raise ASFError(f"{path}:{ln}: bad units line {text!r} (want mass|length|angle V)")
            if key == "angle":
                if tok[1].lower() not in ("deg", "rad"):
                    raise ASFError(f"{path}:{ln}: bad units: angle must be deg or rad, "
                                   f"got {tok[1]!r}")
                units["angle"] = tok[1].lower()
            else:
                v = float(_floats(tok[1:], path, ln, f"units {key}")[0])
                if not (np.isfinite(v) and v > 0):
                    raise ASFError(f"{path}:{ln}: bad units: {key} must be > 0, got {tok[1]}")
                units[key] = v
        elif section == ":root":
            if key == "order":
                order = tuple(t.upper() for t in tok[1:])
                bad = [t for t in order if t not in _ROOT_TOKENS]
                if bad or len(set(order)) != len(order):
                    raise ASFError(f"{path}:{ln}: root order: bad channels {' '.join(tok[1:])!r}")
                root["order"] = order
            elif key == "axis":
                if len(tok) != 2 or sorted(tok[1].upper()) != ["X", "Y", "Z"]:
                    raise ASFError(f"{path}:{ln}: root axis must be a permutation of XYZ")
                root["axis"] = tok[1].upper()
            elif key in ("position", "orientation"):
                v = _floats(tok[1:], path, ln, f"root {key}")
                if v.size != 3:
                    raise ASFError(f"{path}:{ln}: root {key}: expected 3 numbers, got {v.size}")
                root[key] = v
            else:
                raise ASFError(f"{path}:{ln}: unknown keyword {key!r} in :root")
        elif section == ":bonedata":
            if key == "begin":
                cur = {"line": ln, "dof": (), "limits": []}
                limits_open = False
            elif key == "end":
                if cur is None:
                    raise ASFError(f"{path}:{ln}: 'end' without 'begin' in :bonedata")
                bone = _finish_bone(cur, path, units["angle"])
                if bone.name in bones:
                    raise ASFError(f"{path}:{cur['line']}: bone {bone.name!r} defined twice")
                bones[bone.name] = (bone, cur["line"])
                cur = None
                limits_open = False
            elif cur is None:
                raise ASFError(f"{path}:{ln}: {key!r} outside a begin/end bone block")
            elif key == "limits":
                cur["limits"] += _parse_limits(text[len("limits"):], path, ln)
                limits_open = True
            elif limits_open and key.startswith("("):
                cur["limits"] += _parse_limits(text, path, ln)
            else:
                limits_open = False
                _bone_field(cur, key, tok, path, ln)
        elif section == ":hierarchy":
            if key in ("begin", "end"):
                continue
            children.append((key, tok[1:], ln))
        else:
            raise ASFError(f"{path}:{ln}: unexpected line {text!r} outside any section")
    if root["order"] is None:
        raise ASFError(f"{path}: no ':root order' line")
    return _assemble(path, name, units, root, bones, children)


def _bone_field(cur: dict, key: str, tok: list[str], path: str, ln: int) -> None:
    if key == "id":
        cur["id"] = int(_floats(tok[1:2], path, ln, "bone id")[0])
    elif key == "name":
        if len(tok) != 2:
            raise ASFError(f"{path}:{ln}: bone name must be one word")
        cur["name"] = tok[1]
    elif key == "direction":
        v = _floats(tok[1:], path, ln, "bone direction")
        if v.size != 3 or not np.linalg.norm(v) > 0:
            raise ASFError(f"{path}:{ln}: bone direction: expected 3 numbers, not all zero")
        cur["direction"] = v / np.linalg.norm(v)
    elif key == "length":
        v = _floats(tok[1:], path, ln, "bone length")
        if v.size != 1 or v[0] < 0:
            raise ASFError(f"{path}:{ln}: bone length: expected one number >= 0")
        cur["length"] = float(v[0])
    elif key == "axis":
        v = _floats(tok[1:4], path, ln, "bone axis")
        order = tok[4].upper() if len(tok) == 5 else ""
        if v.size != 3 or sorted(order) != ["X", "Y", "Z"]:
            raise ASFError(f"{path}:{ln}: bone axis: expected 'axis A B C XYZ-permutation'")
        cur["axis"], cur["axis_order"] = v, order
    elif key == "dof":
        dof = tuple(t.lower() for t in tok[1:])
        bad = [d for d in dof if d not in _ROT_DOFS]
        if bad:
            raise ASFError(f"{path}:{ln}: dof {bad[0]!r} not supported (only rx ry rz on bones)")
        if len(set(dof)) != len(dof):
            raise ASFError(f"{path}:{ln}: dof lists an axis twice")
        cur["dof"] = dof
    elif key == "bodymass" or key == "cofmass":
        pass
    else:
        raise ASFError(f"{path}:{ln}: unknown keyword {key!r} in bone block")


def _finish_bone(cur: dict, path: str, angle_unit: str) -> AsfBone:
    ln = cur["line"]
    for k in ("name", "direction", "length"):
        if k not in cur:
            raise ASFError(f"{path}:{ln}: bone block has no {k!r}")
    axis = cur.get("axis", np.zeros(3))
    if angle_unit == "rad":
        axis = np.degrees(axis)
    limits = tuple(cur["limits"])
    if limits and len(limits) != len(cur["dof"]):
        raise ASFError(f"{path}:{ln}: bone {cur['name']}: {len(limits)} limits for "
                       f"{len(cur['dof'])} dof")
    if angle_unit == "rad":
        limits = tuple((float(np.degrees(a)), float(np.degrees(b))) for a, b in limits)
    return AsfBone(cur.get("id", 0), cur["name"], cur["direction"], cur["length"], axis,
                   cur.get("axis_order", "XYZ"), cur["dof"], limits)


def _assemble(path: str, name: str, units: dict, root: dict,
              bones: dict[str, tuple[AsfBone, int]], children: list) -> AsfSkeleton:
    parents: dict[str, str] = {}
    if "root" in bones:  # "root root" in :hierarchy would make the root its own child
        raise ASFError(MSG_BONE_ROOT.format(path=path, line=bones["root"][1]))
    for parent, kids, ln in children:
        if parent != "root" and parent not in bones:
            raise ASFError(f"{path}:{ln}: hierarchy names bone {parent!r} that has no bonedata")
        for k in kids:
            if k not in bones:
                raise ASFError(f"{path}:{ln}: hierarchy names bone {k!r} that has no bonedata")
            if k in parents:
                raise ASFError(f"{path}:{ln}: bone {k!r} has two parents")
            parents[k] = parent
    kids_of: dict[str, list[str]] = {}
    for parent, kids, _ in children:
        kids_of.setdefault(parent, []).extend(kids)
    order: list[str] = []
    stack = list(reversed(kids_of.get("root", [])))
    seen: set[str] = set()
    while stack:  # depth-first from the root, in file order: parents before children
        b = stack.pop()
        if b in seen:  # every bone has one parent (checked above): a cycle cannot revisit
            continue
        seen.add(b)
        order.append(b)
        stack += reversed(kids_of.get(b, []))
    orphans = [b for b in bones if b not in set(order)]
    if orphans:
        b = orphans[0]
        raise ASFError(f"{path}:{bones[b][1]}: bone {b!r} is not reachable from root in :hierarchy")
    orient = root["orientation"]
    if units["angle"] == "rad":
        orient = np.degrees(orient)
    return AsfSkeleton(path, name, units["mass"], units["length"], units["angle"], root["order"],
                       root["axis"], root["position"], orient,
                       tuple(bones[b][0] for b in order), parents)


# ---------------------------------------------------------------------------------------------
# AMC parsing


def read_amc(path: str | Path, asf: AsfSkeleton, fps: float = 120.0) -> Motion:
    """Read an AMC motion for ``asf``; ``fps`` is the capture rate (AMC has no rate field; CMU
    captured at 120 Hz). ASFError "FILE:LINE: what" on a missing/unknown bone, a wrong dof count,
    non-numeric values or non-consecutive frame numbers."""
    path = str(path)
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ASFError(f"{path}: cannot read AMC file ({e.strerror})") from None
    ndof = {"root": len(asf.root_order)} | {b.name: len(b.dof) for b in asf.bones}
    animated = [n for n, k in ndof.items() if k > 0]
    col = {}
    c = 0
    for n in animated:
        col[n] = c
        c += ndof[n]
    width = c
    rows: list[np.ndarray] = []
    frame_numbers: list[int] = []
    seen: set[str] = set()
    frame_line = 0
    degrees = asf.angle_unit == "deg"
    cur: np.ndarray | None = None

    def close_frame() -> None:
        missing = [n for n in animated if n not in seen]
        if missing:
            raise ASFError(f"{path}:{frame_line}: frame {frame_numbers[-1]} has no line for bone "
                           f"{missing[0]!r}")

    for ln, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith(":"):
            kw = s.split()[0].upper()
            if kw == ":DEGREES":
                degrees = True
            elif kw == ":RADIANS":
                degrees = False
            elif kw != ":FULLY-SPECIFIED":
                raise ASFError(f"{path}:{ln}: unknown keyword {s.split()[0]!r}")
            continue
        tok = s.split()
        if len(tok) == 1 and tok[0].isdigit():
            if cur is not None:
                close_frame()
            num = int(tok[0])
            if frame_numbers and num != frame_numbers[-1] + 1:
                raise ASFError(f"{path}:{ln}: frame {num} follows frame {frame_numbers[-1]} "
                               "(frames must be consecutive)")
            frame_numbers.append(num)
            frame_line = ln
            cur = np.zeros(width)
            rows.append(cur)
            seen = set()
            continue
        if cur is None:
            raise ASFError(f"{path}:{ln}: bone line before the first frame number")
        bone = tok[0]
        if bone not in ndof:
            raise ASFError(f"{path}:{ln}: bone {bone!r} is not in {asf.path}")
        vals = _floats(tok[1:], path, ln, f"bone {bone}")
        if vals.size != ndof[bone]:
            raise ASFError(f"{path}:{ln}: bone {bone!r} has {vals.size} values, ASF gives "
                           f"{ndof[bone]} dof")
        if bone in seen:
            raise ASFError(f"{path}:{ln}: bone {bone!r} listed twice in frame {frame_numbers[-1]}")
        if not np.all(np.isfinite(vals)):
            raise ASFError(f"{path}:{ln}: bone {bone!r}: non-finite value")
        seen.add(bone)
        if ndof[bone]:
            cur[col[bone]:col[bone] + ndof[bone]] = vals
    if cur is None:
        raise ASFError(f"{path}: no frames")
    close_frame()
    data = np.stack(rows)  # (F, width) file units / angle unit
    return _amc_to_motion(asf, data, col, degrees, fps, path, frame_numbers[0])


def _amc_to_motion(asf: AsfSkeleton, data: np.ndarray, col: dict[str, int], degrees: bool,
                   fps: float, path: str, first: int) -> Motion:
    """Vectorised over frames: local rotations A (C M C^-1) A^T and the root position."""
    skel = asf.to_skeleton()
    F, J = data.shape[0], skel.n_joints
    A, s = Y_UP_TO_Z_UP, asf.metres_per_unit
    R = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    # root
    c0 = col.get("root", 0)
    root_vals = data[:, c0:c0 + len(asf.root_order)] if "root" in col else np.zeros((F, 0))
    trans = np.tile(asf.root_position, (F, 1))
    rot_axes, rot_cols = "", []
    for k, tokn in enumerate(asf.root_order):
        if tokn[0] == "T":
            trans[:, "XYZ".index(tokn[1])] += root_vals[:, k]
        else:
            rot_axes += tokn[1].lower()
            rot_cols.append(k)
    C = _axis_matrix(asf.root_orientation, asf.root_axis)
    if rot_axes:
        M = Rotation.from_euler(rot_axes, root_vals[:, rot_cols], degrees=degrees).as_matrix()
        R[:, 0] = A @ C @ M @ C.T @ A.T
    root_pos = trans @ A.T * s
    for j, b in enumerate(asf.bones, start=1):
        if not b.dof:
            continue
        C = _axis_matrix(b.axis, b.axis_order)
        ang = data[:, col[b.name]:col[b.name] + len(b.dof)]
        M = Rotation.from_euler("".join(d[1] for d in b.dof), ang, degrees=degrees).as_matrix()
        R[:, j] = A @ C @ M @ C.T @ A.T
    quats = mat_to_quat(R)
    src = (f"{path} (ASF {asf.path}, {asf.units}; AMC frame {first} = index 0, "
           f"{fps:g} fps assumed)")
    return Motion(skel, float(fps), root_pos, quats, src)


def read_asf_amc(asf_path: str | Path, amc_path: str | Path, fps: float = 120.0) -> Motion:
    """``read_amc(amc_path, read_asf(asf_path), fps)``."""
    return read_amc(amc_path, read_asf(asf_path), fps)


def asf_forward_kinematics(asf: AsfSkeleton, amc_frame: dict[str, np.ndarray]
                           ) -> dict[str, np.ndarray]:
    """Reference ASF/AMC FK in *file* axes and units for one frame: bone name -> bone end
    position (the root -> root position). Straight from the convention in the module docstring,
    used to check the Skeleton conversion."""
    deg = asf.angle_unit == "deg"
    vals = amc_frame.get("root", np.zeros(len(asf.root_order)))
    pos = np.array(asf.root_position, dtype=float)
    axes, ang = "", []
    for k, tokn in enumerate(asf.root_order):
        if tokn[0] == "T":
            pos["XYZ".index(tokn[1])] += vals[k]
        else:
            axes += tokn[1].lower()
            ang.append(vals[k])
    C = _axis_matrix(asf.root_orientation, asf.root_axis)
    M = Rotation.from_euler(axes, ang, degrees=deg).as_matrix() if axes else np.eye(3)
    world = {"root": C @ M @ C.T}
    end = {"root": pos}
    for b in asf.bones:
        p = asf.parents[b.name]
        C = _axis_matrix(b.axis, b.axis_order)
        if b.dof:
            M = Rotation.from_euler("".join(d[1] for d in b.dof), amc_frame[b.name],
                                    degrees=deg).as_matrix()
        else:
            M = np.eye(3)
        world[b.name] = world[p] @ C @ M @ C.T
        end[b.name] = end[p] + b.length * world[b.name] @ b.direction
    return end
