"""BVH motion files: read (whole or streamed), detect the unit scale, write back.

Glossary: "file" quantities are in the BVH's own y-up frame and units; "world" quantities are the
project's z-up metres. Conversion (as Blender's importer): a file point (x, y, z) becomes world
``s * (x, -z, y)``, i.e. ``s * C @ p`` with ``C = [[1,0,0],[0,0,-1],[0,1,0]]`` (+90 deg about x);
offsets ``o -> s C o``, root position ``p -> s C p``, local rotations ``R -> C R C^T``. No
re-centring: the file's floor (y = 0) is the world floor (z = 0).

Channel semantics (BVH convention): a joint's rotation channels, in the order listed, compose
intrinsically, ``CHANNELS 3 Zrotation Xrotation Yrotation`` means R = Rz @ Rx @ Ry. The root's
position channels add to its OFFSET (which is folded into ``Motion.root_pos``, so the Skeleton's
root offset is 0). A non-root joint may have position channels too: they replace its OFFSET; the
data model has fixed bone offsets, so the values of the first frame are used and the largest later
deviation is reported in :attr:`BVHInfo.translation_drift`.

Quaternions are wxyz with w >= 0. Frame 0 is kept (CMU clips: a T-pose); callers drop it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from adapter.errors import BVHError
from adapter.motion.rotations import mat_to_euler_deg, quat_mul, quat_to_mat
from adapter.motion.skeleton import Frame, Motion, Skeleton, end_site_positions, fk

# File (y-up) -> world (z-up) axes: (x, y, z) -> (x, -z, y).
C_FILE_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Known unit systems, metres per file unit. CMU ASF units: (1 / 0.45) inch = 0.056444 m.
UNIT_SCALES: dict[str, float] = {
    "cm": 0.01,
    "cmu_asf": 0.0254 / 0.45,
    "m": 1.0,
    "inch": 0.0254,
    "mm": 0.001,
}
#: Standing hip (root) height above the lowest joint/End Site that a human plausibly has (m).
#: The bands of the units above do not overlap (neighbouring scales differ by > 1.3 / 0.6).
PLAUSIBLE_HIP_HEIGHT = (0.6, 1.3)
#: Height the unit choice aims at when several would be plausible (m).
TYPICAL_HIP_HEIGHT = 0.95

_CHANNELS = {
    "xposition": ("pos", 0), "yposition": ("pos", 1), "zposition": ("pos", 2),
    "xrotation": ("rot", 0), "yrotation": ("rot", 1), "zrotation": ("rot", 2),
}
_CHANNEL_NAMES = "Xposition Yposition Zposition Xrotation Yrotation Zrotation"
_AXES = "XYZ"
_FRAMES_RE = re.compile(r"^Frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^Frame\s*Time\s*:\s*(\S*)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class BVHInfo:
    """What the reader found besides the motion: units, timing, channel layout."""

    path: str
    scale: float  # metres per file unit
    unit: str  # key of UNIT_SCALES, or "given" when the caller passed ``scale``
    hip_height: float  # standing root height above the lowest point, file units
    frame_time: float  # seconds, as written in the file
    n_frames: int  # the ``Frames:`` header (frame 0 included)
    channels: tuple[tuple[str, ...], ...]  # per joint, as written
    translation_drift: float = 0.0  # m, see module docstring
    nan_frames: tuple[int, ...] = ()  # file frames with NaN/inf values (only with allow_nan)


@dataclass(eq=False)
class BVHMotion(Motion):
    """A :class:`Motion` read from a BVH file, carrying its :class:`BVHInfo` (units for writing)."""

    info: BVHInfo | None = None


@dataclass
class _Joint:
    name: str
    parent: int
    line: int
    offset: np.ndarray | None = None
    channels: list[str] = field(default_factory=list)
    end_site: np.ndarray | None = None


class _Lines:
    """Line reader that counts lines (1-based) and yields whitespace tokens until MOTION."""

    def __init__(self, f: IO[str], path: str) -> None:
        self.f, self.path, self.lineno = f, path, 0
        self._pending: list[str] = []

    def err(self, msg: str, line: int | None = None) -> BVHError:
        return BVHError(f"{self.path}:{self.lineno if line is None else line}: {msg}")

    def readline(self) -> str | None:
        """Next raw line without its line end (CRLF or LF), None at end of file."""
        s = self.f.readline()
        if not s:
            return None
        self.lineno += 1
        return s.rstrip("\r\n")

    def token(self, what: str) -> str:
        """Next token of the hierarchy; BVHError naming ``what`` was expected at end of file."""
        while not self._pending:
            s = self.readline()
            if s is None:
                raise self.err(f"file ends where {what} was expected")
            self._pending = s.split()[::-1]
        return self._pending.pop()

    def number(self, what: str) -> float:
        tok = self.token(what)
        try:
            v = float(tok)
        except ValueError:
            raise self.err(f"non-numeric {what} {tok!r}") from None
        if not math.isfinite(v):
            raise self.err(f"{what} is {tok}")
        return v

    def rest_of_line(self) -> list[str]:
        out, self._pending = self._pending[::-1], []
        return out


def _parse_hierarchy(lines: _Lines) -> list[_Joint]:
    tok = lines.token("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise lines.err(f"expected HIERARCHY, got {tok!r}")
    tok = lines.token("ROOT")
    if tok.upper() != "ROOT":
        raise lines.err(f"expected ROOT after HIERARCHY, got {tok!r}")
    joints: list[_Joint] = []
    _parse_joint(lines, joints, lines.token("root name"), -1, lines.lineno)
    tok = lines.token("MOTION")
    if tok == "}":
        raise lines.err("'}' without matching '{'")
    if tok.upper() == "ROOT":
        raise lines.err("a second ROOT: only one skeleton per file is supported")
    if tok.upper() != "MOTION":
        raise lines.err(f"expected MOTION after the hierarchy, got {tok!r}")
    extra = lines.rest_of_line()
    if extra:
        raise lines.err(f"unexpected {' '.join(extra)!r} after MOTION")
    return joints


def _parse_joint(lines: _Lines, joints: list[_Joint], name: str, parent: int, line: int) -> None:
    """Parse ``{ OFFSET .. CHANNELS .. (JOINT ..)* (End Site ..)? }`` of one joint."""
    j = _Joint(name, parent, line)
    joints.append(j)
    me = len(joints) - 1
    tok = lines.token("'{'")
    if tok != "{":
        raise lines.err(f"expected '{{' after joint {name!r}, got {tok!r}")
    while True:
        tok = lines.token(f"'}}' closing joint {name!r} (opened at line {line})")
        key = tok.upper()
        if key == "}":
            break
        if key == "OFFSET":
            j.offset = np.array([lines.number(f"OFFSET of {name!r}") for _ in range(3)])
        elif key == "CHANNELS":
            n_tok = lines.token(f"channel count of {name!r}")
            if not n_tok.isdigit():
                raise lines.err(f"joint {name!r}: channel count {n_tok!r} is not an integer")
            j.channels = [lines.token(f"channel of {name!r}") for _ in range(int(n_tok))]
            _check_channels(lines, j)
        elif key == "JOINT":
            _parse_joint(lines, joints, lines.token("joint name"), me, lines.lineno)
        elif key == "END":
            site = lines.token("Site")
            if site.upper() != "SITE":
                raise lines.err(f"expected 'End Site' in joint {name!r}, got 'End {site}'")
            if j.end_site is not None:
                raise lines.err(f"joint {name!r} has a second End Site")
            if lines.token("'{'") != "{":
                raise lines.err(f"expected '{{' after End Site of {name!r}")
            if lines.token("OFFSET").upper() != "OFFSET":
                raise lines.err(f"End Site of {name!r} must start with OFFSET")
            j.end_site = np.array([lines.number(f"End Site OFFSET of {name!r}")
                                   for _ in range(3)])
            if lines.token("'}'") != "}":
                raise lines.err(f"expected '}}' closing the End Site of {name!r}")
        elif key == "MOTION":
            depth = sum(1 for _ in _ancestors(joints, me)) + 1
            raise lines.err(f"MOTION reached with {depth} unclosed '{{' (joint {name!r} opened "
                            f"at line {line})")
        else:
            raise lines.err(f"unexpected {tok!r} in joint {name!r}")
    if j.offset is None:
        raise lines.err(f"joint {name!r} (line {line}) has no OFFSET")


def _ancestors(joints: list[_Joint], j: int) -> Iterator[int]:
    j = joints[j].parent
    while j >= 0:
        yield j
        j = joints[j].parent


def _check_channels(lines: _Lines, j: _Joint) -> None:
    pos, rot = [], []
    for c in j.channels:
        kind = _CHANNELS.get(c.lower())
        if kind is None:
            raise lines.err(f"unknown channel {c!r} in joint {j.name!r} (known: {_CHANNEL_NAMES})")
        (pos if kind[0] == "pos" else rot).append(kind[1])
    for what, axes in (("position", pos), ("rotation", rot)):
        if axes and sorted(axes) != [0, 1, 2]:
            raise lines.err(f"joint {j.name!r}: {what} channels must be X, Y and Z once each, "
                            f"got {' '.join(j.channels)}")


class _Layout:
    """Precomputed column indices that turn a (F, n_channels) block into world root_pos/quats."""

    def __init__(self, joints: list[_Joint]) -> None:
        n_ch = sum(len(j.channels) for j in joints)
        self.n_channels = n_ch
        zero = n_ch  # index of an appended zero column, for channels a joint does not have
        J = len(joints)
        self.rot_cols = np.full((J, 3), zero, dtype=int)
        self.orders: list[str] = []
        self.pos_cols: dict[int, np.ndarray] = {}
        self.channel_names: list[str] = []
        onehot = np.zeros((3, J, 4))
        col = 0
        for i, j in enumerate(joints):
            rot_axes: list[int] = []
            pos = np.full(3, zero, dtype=int)
            for c in j.channels:
                kind, axis = _CHANNELS[c.lower()]
                if kind == "rot":
                    self.rot_cols[i, len(rot_axes)] = col
                    rot_axes.append(axis)
                else:
                    pos[axis] = col
                self.channel_names.append(f"{j.name} {c}")
                col += 1
            if not rot_axes:
                rot_axes = [2, 0, 1]  # no rotation channels: identity, written back as ZXY
            for k, a in enumerate(rot_axes):
                onehot[k, i, 1 + a] = 1.0
            self.orders.append("".join(_AXES[a] for a in rot_axes))
            if j.channels and (pos != zero).any():
                self.pos_cols[i] = pos
        self.onehot = onehot
        self.root_offset = joints[0].offset

    def decode(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World root positions (F, 3) in file units and local quaternions (F, J, 4), wxyz."""
        F = values.shape[0]
        ext = np.concatenate([values, np.zeros((F, 1))], axis=1)
        half = np.deg2rad(ext[:, self.rot_cols]) * 0.5  # (F, J, 3)
        c, s = np.cos(half), np.sin(half)
        e = [self.onehot[k] * s[..., k, None] for k in range(3)]
        for k in range(3):
            e[k][..., 0] = c[..., k]
        q_file = quat_mul(quat_mul(e[0], e[1]), e[2])
        # C R C^T as a quaternion: the rotation axis maps like a point, (x, y, z) -> (x, -z, y).
        q = np.stack([q_file[..., 0], q_file[..., 1], -q_file[..., 3], q_file[..., 2]], axis=-1)
        q *= np.where(q[..., :1] < 0, -1.0, 1.0)
        p = self.root_offset + (ext[:, self.pos_cols[0]] if 0 in self.pos_cols else 0.0)
        root = np.broadcast_to(p @ C_FILE_TO_WORLD.T, (F, 3)).copy()
        return root, q


def _skeleton(joints: list[_Joint], layout: _Layout, first: np.ndarray, scale: float
              ) -> Skeleton:
    """World skeleton (metres); non-root position channels of ``first`` replace OFFSETs."""
    offsets = np.array([j.offset for j in joints], dtype=float)
    offsets[0] = 0.0
    for i, cols in layout.pos_cols.items():
        if i > 0:
            offsets[i] = np.append(first, 0.0)[cols]
    end_sites = {i: scale * C_FILE_TO_WORLD @ j.end_site
                 for i, j in enumerate(joints) if j.end_site is not None}
    return Skeleton(
        names=tuple(j.name for j in joints),
        parents=np.array([j.parent for j in joints], dtype=int),
        offsets=scale * offsets @ C_FILE_TO_WORLD.T,
        end_sites=end_sites,
        rotation_orders=tuple(layout.orders),
    )


def _hip_height(skel_units: Skeleton, root: np.ndarray, quats: np.ndarray) -> float:
    """Root height above the lowest joint or End Site (file units), max of rest and first frame."""
    J = skel_units.n_joints
    rest_q = np.zeros((J, 4))
    rest_q[:, 0] = 1.0
    heights = []
    for rp, q in ((np.zeros(3), rest_q), (root, quats)):
        pos, rot = fk(skel_units, rp, q)
        z = [pos[:, 2]] + [p[None, 2] for p in end_site_positions(skel_units, rot, pos).values()]
        heights.append(rp[2] - float(np.min(np.concatenate(z))))
    return max(heights)


def choose_scale(hip_height_units: float, where: str = "") -> tuple[str, float]:
    """Unit system (name, metres per unit) putting a standing hip height in the plausible band.

    Several plausible: the one closest (in ratio) to :data:`TYPICAL_HIP_HEIGHT`. None: BVHError.
    """
    lo, hi = PLAUSIBLE_HIP_HEIGHT
    fits = [(abs(math.log(hip_height_units * s / TYPICAL_HIP_HEIGHT)), name, s)
            for name, s in UNIT_SCALES.items()
            if hip_height_units > 0 and lo <= hip_height_units * s <= hi]
    if not fits:
        raise BVHError(f"{where}: standing hip height {hip_height_units:g} file units fits no "
                       f"known unit ({', '.join(UNIT_SCALES)}) for {lo}-{hi} m; pass scale=")
    _, name, s = min(fits)
    return name, s


def _fps(frame_time: float) -> float:
    """Frame rate; 1/0.00833333 is snapped to 120 (files print 1/fps with ~6 digits)."""
    fps = 1.0 / frame_time
    return float(round(fps)) if abs(fps - round(fps)) < 1e-3 * fps else fps


class _Header:
    """Everything before the first motion line, plus the first motion line's values."""

    def __init__(self, f: IO[str], path: str, scale: float | None,
                 allow_nan: bool = False) -> None:
        self.lines = lines = _Lines(f, path)
        self.path = path
        self.allow_nan = False  # the first frame defines the skeleton: it must be finite
        self.nan_frames: list[int] = []
        self.joints = _parse_hierarchy(lines)
        self.layout = _Layout(self.joints)
        self.n_frames, self.frames_line = self._header_value(_FRAMES_RE, "Frames:", int)
        if self.n_frames < 1:
            raise lines.err(f"Frames: {self.n_frames}, need at least one frame")
        self.frame_time, _ = self._header_value(_FRAME_TIME_RE, "Frame Time:", float)
        if not (math.isfinite(self.frame_time) and self.frame_time > 0):
            raise lines.err(f"Frame Time must be > 0 s, got {self.frame_time}")
        self.n_read = 0
        first = self.next_values()
        if first is None:
            raise self.count_error()
        self.first = first
        self.allow_nan = allow_nan
        root_u, q0 = self.layout.decode(first[None])
        unit_skel = _skeleton(self.joints, self.layout, first, 1.0)
        self.hip_height = _hip_height(unit_skel, root_u[0], q0[0])
        if scale is None:
            self.unit, self.scale = choose_scale(self.hip_height, f"{path}:{lines.lineno}")
        else:
            if not (math.isfinite(scale) and scale > 0):
                raise BVHError(f"{path}: scale must be > 0 metres per unit, got {scale}")
            self.unit, self.scale = "given", float(scale)
        self.skeleton = _skeleton(self.joints, self.layout, first, self.scale)
        self.fps = _fps(self.frame_time)

    def _header_value(self, rx: re.Pattern, label: str, typ: type) -> tuple:
        s = self.lines.readline()
        while s is not None and not s.strip():
            s = self.lines.readline()
        m = rx.match(s.strip()) if s is not None else None
        if m is None:
            got = "end of file" if s is None else repr(s.strip())
            raise self.lines.err(f"expected '{label} N' after MOTION, got {got}")
        try:
            return typ(m.group(1)), self.lines.lineno
        except ValueError:
            raise self.lines.err(f"{label} value {m.group(1)!r} is not a number") from None

    def count_error(self) -> BVHError:
        return self.lines.err(f"Frames: {self.n_frames} (line {self.frames_line}) but the file "
                              f"has {self.n_read} motion lines")

    def next_values(self) -> np.ndarray | None:
        """Values of the next non-empty motion line, checked; None at end of file."""
        lines = self.lines
        s = lines.readline()
        while s is not None and not s.strip():
            s = lines.readline()
        if s is None:
            return None
        frame = self.n_read
        if frame >= self.n_frames:
            raise lines.err(f"motion line for frame {frame} but the header says Frames: "
                            f"{self.n_frames} (line {self.frames_line})")
        toks = s.split()
        n = self.layout.n_channels
        if len(toks) != n:
            raise lines.err(f"frame {frame} has {len(toks)} values, expected {n}")
        try:
            v = np.array(toks, dtype=float)
        except ValueError:
            bad = next(k for k, t in enumerate(toks) if not _is_float(t))
            raise lines.err(f"frame {frame}: non-numeric value {toks[bad]!r} for channel "
                            f"{self.layout.channel_names[bad]!r}") from None
        if not np.isfinite(v).all() and self.allow_nan:
            self.nan_frames.append(frame)  # kept: a stream consumer holds/flags such frames
        elif not np.isfinite(v).all():
            bad = int(np.nonzero(~np.isfinite(v))[0][0])
            raise lines.err(f"frame {frame}: non-finite value {toks[bad]} for channel "
                            f"{self.layout.channel_names[bad]!r}")
        self.n_read += 1
        return v

    def info(self, drift: float = 0.0) -> BVHInfo:
        return BVHInfo(self.path, self.scale, self.unit, self.hip_height, self.frame_time,
                       self.n_frames, tuple(tuple(j.channels) for j in self.joints), drift,
                       tuple(self.nan_frames))


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


def read_bvh(path: str | Path, scale: float | None = None, allow_nan: bool = False
             ) -> BVHMotion:
    """Read a whole BVH file into world (z-up, metres) motion; ``.info`` holds units and layout.

    ``scale`` is metres per file unit; None detects it from the standing hip height
    (:func:`choose_scale`). Raises BVHError "FILE:LINE: what is wrong" on malformed input.
    ``allow_nan`` keeps frames with NaN/inf values (listed in ``info.nan_frames``) instead of
    raising, for streaming consumers that hold such frames; frame 0 must still be finite.
    """
    path = str(path)
    with open(path, encoding="utf-8", errors="replace") as f:
        h = _Header(f, path, scale, allow_nan)
        rows = [h.first]
        while (v := h.next_values()) is not None:
            rows.append(v)
        if h.n_read != h.n_frames:
            raise h.count_error()
    values = np.vstack(rows)
    root, q = h.layout.decode(values)
    drift = 0.0
    for i, cols in h.layout.pos_cols.items():
        if i > 0:
            t = values[:, cols]
            drift = max(drift, float(np.abs(t - t[0]).max()) * h.scale)
    return BVHMotion(h.skeleton, h.fps, root * h.scale, q, path, info=h.info(drift))


def iter_bvh(path: str | Path, scale: float | None = None
             ) -> tuple[Skeleton, float, Iterator[Frame]]:
    """Stream a BVH file: (skeleton, fps, frames), reading one motion line per frame.

    The header and the first frame (for the unit scale) are read now; the rest lazily. The
    Frames count is checked when the iterator is exhausted. Same conventions as :func:`read_bvh`.
    """
    path = str(path)
    f = open(path, encoding="utf-8", errors="replace")  # closed by _frames
    try:
        h = _Header(f, path, scale)
    except BaseException:
        f.close()
        raise
    return h.skeleton, h.fps, _frames(f, h)


def _frames(f: IO[str], h: _Header) -> Iterator[Frame]:
    with f:
        v: np.ndarray | None = h.first
        while v is not None:
            root, q = h.layout.decode(v[None])
            yield Frame(root[0] * h.scale, q[0])
            v = h.next_values()
        if h.n_read != h.n_frames:
            raise h.count_error()


def _dfs_order(skel: Skeleton) -> list[int]:
    order, stack = [], [0]
    children = [skel.children(j) for j in range(skel.n_joints)]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def _check_order(order: str, name: str) -> str:
    o = order.upper()
    if sorted(o) != ["X", "Y", "Z"]:
        raise BVHError(f"joint {name!r}: rotation order {order!r} is not a permutation of XYZ")
    return o


def write_bvh(motion: Motion, path: str | Path, scale: float | None = None) -> None:
    """Write ``motion`` as a y-up BVH in file units (inverse of :func:`read_bvh`'s conversion).

    ``scale`` is metres per file unit: None takes the one the motion was read with (``BVHMotion``)
    or else centimetres. Channels: root ``Xposition Yposition Zposition`` + rotations, other joints
    3 rotations, each in its ``Skeleton.rotation_orders``; numbers with 9 significant digits.
    """
    path = str(path)
    if scale is None:
        info = getattr(motion, "info", None)
        scale = info.scale if isinstance(info, BVHInfo) else UNIT_SCALES["cm"]
    if not (math.isfinite(scale) and scale > 0):
        raise BVHError(f"{path}: scale must be > 0 metres per unit, got {scale}")
    skel = motion.skeleton
    if not (np.isfinite(motion.root_pos).all() and np.isfinite(motion.rotations).all()):
        raise BVHError(f"{path}: motion {motion.source!r} has non-finite values, not written")
    orders = [_check_order(o, n) for o, n in zip(skel.rotation_orders, skel.names, strict=True)]
    to_file = C_FILE_TO_WORLD.T / scale  # world metres -> file units
    order = _dfs_order(skel)
    children = [skel.children(j) for j in range(skel.n_joints)]

    out: list[str] = ["HIERARCHY"]

    def vec(v: np.ndarray) -> str:
        return " ".join(f"{x:.9g}" for x in (to_file @ v) + 0.0)

    def joint(j: int, depth: int) -> None:
        ind = "\t" * depth
        kw = "ROOT" if j == 0 else "JOINT"
        out.append(f"{ind}{kw} {skel.names[j]}")
        out.append(f"{ind}{{")
        rot = " ".join(f"{a}rotation" for a in orders[j])
        if j == 0:
            out.append(f"{ind}\tOFFSET 0 0 0")
            out.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}")
        else:
            out.append(f"{ind}\tOFFSET {vec(skel.offsets[j])}")
            out.append(f"{ind}\tCHANNELS 3 {rot}")
        for c in children[j]:
            joint(c, depth + 1)
        if j in skel.end_sites:
            out.extend([f"{ind}\tEnd Site", f"{ind}\t{{",
                        f"{ind}\t\tOFFSET {vec(np.asarray(skel.end_sites[j], float))}",
                        f"{ind}\t}}"])
        out.append(f"{ind}}}")

    joint(0, 0)
    F = len(motion)
    # World -> file local rotation: C^T R C, i.e. quaternion axis (x, y, z) -> (x, z, -y).
    qw = motion.rotations
    q_file = np.stack([qw[..., 0], qw[..., 1], qw[..., 3], -qw[..., 2]], axis=-1)
    R = quat_to_mat(q_file / np.linalg.norm(q_file, axis=-1, keepdims=True))
    angles = np.empty((F, skel.n_joints, 3))
    for o in set(orders):
        idx = [j for j in range(skel.n_joints) if orders[j] == o]
        angles[:, idx] = mat_to_euler_deg(R[:, idx], o)
    cols = [motion.root_pos @ to_file.T] + [angles[:, j] for j in order]
    block = np.concatenate(cols, axis=1) + 0.0
    out += ["MOTION", f"Frames: {F}", f"Frame Time: {1.0 / motion.fps:.9g}"]
    fmt = " ".join(["%.9g"] * block.shape[1])
    out += [fmt % tuple(row) for row in block]
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")
