"""BVH motion files: read (whole or streamed) into world motion; units and up axis detected.

Glossary: "file" quantities are in the BVH's own axes and units; "world" quantities are the
project's z-up metres. Axes convert once, at load (adapter.motion.axes, as Blender's importer):
a file point ``p`` becomes ``s * C @ p``, local rotations ``R -> C R C^T``. No re-centring: the
file's floor is the world floor.

Channel semantics, as Blender's importer (io_anim_bvh/import_bvh.py: a joint's pose location is
its position channels minus its rest head, i.e. the channels replace the OFFSET):
- rotation channels, in the order listed, compose intrinsically: ``Zrotation Xrotation
  Yrotation`` means R = Rz @ Rx @ Ry;
- the root's position channels ARE the root's position; its OFFSET is the rest position and is
  not added (Mixamo, LAFAN-style and most exporters write OFFSET = rest and absolute channels;
  CMU writes OFFSET 0, where both readings agree; pybvh reads it the same way);
- position channels on any other joint replace its OFFSET. The data model has fixed bone
  offsets, so a joint below the skeleton root keeps the values of the first frame and the
  largest later change is reported in :attr:`BVHInfo.translation_drift`;
- the joint that really carries the translation: a chain of single-child joints above the body
  (a static "Reference" or floor joint with the walk in the Hips' own channels) is folded into
  the root. The Skeleton starts at the first joint that branches (the pelvis); its root motion is
  the chain's composed transform, so the walk walks. :class:`BVHLayout` keeps the file's own
  hierarchy so adapter.motion.bvh_write writes an output that lines up with the input.

Units and up axis: adapter.motion.units measures the body (``unit``/``up``/``height`` override).
Quaternions are wxyz with w >= 0. Frame 0 is kept (CMU clips: a T-pose); callers drop it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from adapter.errors import BVHError, RolesError
from adapter.motion.axes import Y_UP_TO_Z_UP, file_to_world, rotate_quat_axes
from adapter.motion.bvh_parse import (
    BVHLayout,
    Channels,
    Joint,
    Lines,
    MotionLines,
    parse_hierarchy,
)
from adapter.motion.bvh_write import write_bvh
from adapter.motion.role_match import Matcher
from adapter.motion.roles import roles_for
from adapter.motion.rotations import quat_mul, quat_to_mat
from adapter.motion.skeleton import Frame, Motion, Skeleton
from adapter.motion.units import (
    DETECT_FRAMES,
    PLAUSIBLE_HIP_HEIGHT,
    TYPICAL_HIP_HEIGHT,
    UNIT_SCALES,
    choose_scale,
    measure_body,
)

#: rows decoded at a time (bounds the rotation temporaries of a long clip, ~0.5 KB/row/joint)
DECODE_BLOCK_ROWS = 4096
#: largest block of value rows allocated at once (the rest grows block by block)
VALUE_BLOCK_MAX_ROWS = 1 << 16

#: y-up file -> world axes (the matrix every y-up BVH uses; see adapter.motion.axes).
C_FILE_TO_WORLD = Y_UP_TO_Z_UP

__all__ = ["BVHInfo", "BVHLayout", "BVHMotion", "C_FILE_TO_WORLD", "PLAUSIBLE_HIP_HEIGHT",
           "TYPICAL_HIP_HEIGHT", "UNIT_SCALES", "choose_scale", "iter_bvh", "read_bvh",
           "write_bvh"]


@dataclass(frozen=True, eq=False)
class BVHInfo:
    """What the reader found besides the motion: units, axes, timing, channel layout."""

    path: str
    scale: float  # metres per file unit
    unit: str  # key of UNIT_SCALES, "given" (caller's scale), "height" or "fitted"
    hip_height: float  # standing root height above the lowest foot point, file units
    frame_time: float  # seconds, as written in the file
    n_frames: int  # the ``Frames:`` header (frame 0 included)
    channels: tuple[tuple[str, ...], ...]  # per joint, as written
    translation_drift: float = 0.0  # m, see module docstring
    nan_frames: tuple[int, ...] = ()  # file frames with NaN/inf values (only with allow_nan)
    up_axis: str = "y"  # the file's up axis, "y" | "z"
    standing_height_m: float = float("nan")  # stature estimate (adapter.motion.units)
    folded: tuple[str, ...] = ()  # file joints above the Skeleton root (see module docstring)
    notes: tuple[str, ...] = ()
    layout: BVHLayout | None = field(default=None, repr=False)


@dataclass(eq=False)
class BVHMotion(Motion):
    """A :class:`Motion` read from a BVH file, carrying its :class:`BVHInfo` (units for writing)."""

    info: BVHInfo | None = None


def body_root(joints: list[Joint] | tuple[Joint, ...]) -> int:
    """The file joint the Skeleton starts at: descend from ROOT while the joint has exactly one
    child with children of its own (other children are leaves: props, markers)."""
    children: list[list[int]] = [[] for _ in joints]
    for i, j in enumerate(joints):
        if j.parent >= 0:
            children[j.parent].append(i)
    k = 0
    while True:
        inner = [c for c in children[k] if children[c]]
        if len(inner) != 1 or _single_chain(children, inner[0]):
            return k
        k = inner[0]


def _feet_hub(joints: list[Joint]) -> int:
    """The lowest common ancestor of the joints named as left and right feet (0 if unnamed):
    the pelvis, also when a floor root above it has other branches (a camera, a prop)."""
    names = tuple(j.name for j in joints)
    skel = Skeleton(names, np.array([j.parent for j in joints]), np.zeros((len(joints), 3)))
    m = Matcher(skel)
    feet = [next(iter(m.named("foot", s)), None) for s in "lr"]
    if None in feet:
        return 0
    a, b = skel.chain(feet[0]), skel.chain(feet[1])
    k = 0
    while k < min(len(a), len(b)) and a[k] == b[k]:
        k += 1
    return a[k - 1]


def _single_chain(children: list[list[int]], j: int) -> bool:
    """Whether the subtree of ``j`` never branches (a plain chain, e.g. a one-leg rig)."""
    while children[j]:
        if len(children[j]) > 1:
            return False
        j = children[j][0]
    return True


def _subtree(joints: list[Joint] | tuple[Joint, ...], k: int) -> list[int]:
    inside = {k}
    out = [k]
    for i in range(k + 1, len(joints)):
        if joints[i].parent in inside:
            inside.add(i)
            out.append(i)
    return out


class _Reader:
    """Header, the first frames (for units and axes) and the conversion of value rows."""

    def __init__(self, f: IO[str], path: str, scale: float | None, up: str | None = None,
                 height: float | None = None, allow_nan: bool = False,
                 role_names: tuple = ()) -> None:
        self.path = path
        lines = Lines(f, path)
        self.joints = parse_hierarchy(lines)
        self.ch = Channels(self.joints)
        self.mot = MotionLines(lines, self.ch.n_channels, self.ch.channel_names)
        self.buffer: list[np.ndarray] = []
        first = self.mot.next_values()
        if first is None:
            raise self.mot.count_error()
        self.buffer.append(first)
        self.mot.allow_nan = allow_nan  # the first frame defines the skeleton: it is finite
        while len(self.buffer) < DETECT_FRAMES and (v := self.mot.next_values()) is not None:
            self.buffer.append(v)
        sample = np.vstack([b for b in self.buffer if np.isfinite(b).all()])
        t0 = self.ch.translations(first[None])[0]
        # fold the single-child chain above the body only when the body is a humanoid there
        roles = None
        for k in dict.fromkeys((_feet_hub(self.joints), body_root(self.joints), 0)):
            self._root_at(k)
            file_skel = self._skeleton(t0, 1.0, np.eye(3), role_names)
            try:
                roles = roles_for(file_skel)
                break
            except RolesError:
                continue
        if roles is None:  # no humanoid anywhere: the file's own ROOT, nothing folded
            self._root_at(0)
            file_skel = self._skeleton(t0, 1.0, np.eye(3), role_names)
        root_f, q_f = self._decode_file(sample)
        where = f"{path}:{lines.lineno}"
        body = measure_body(file_skel, root_f, q_f, up, roles)
        self.up, self.hip_height, self.stature = body.up, body.hip_height, body.stature
        self.note = ""
        if scale is None:
            self.unit, self.scale, self.note = choose_scale(self.hip_height, where,
                                                            self.stature, height)
        else:
            if not (math.isfinite(scale) and scale > 0):
                raise BVHError(f"{path}: scale must be > 0 metres per unit, got {scale}")
            self.unit, self.scale = "given", float(scale)
        self.C = file_to_world(self.up)
        self.skeleton = self._skeleton(t0, self.scale, self.C, role_names)
        self.fps = _fps(self.mot.frame_time)

    def _root_at(self, k: int) -> None:
        self.kept = _subtree(self.joints, k)
        self.chain = sorted(_ancestors(self.joints, k)) + [k]

    def _skeleton(self, t0: np.ndarray, scale: float, C: np.ndarray, role_names: tuple
                  ) -> Skeleton:
        kept = self.kept
        where = {f: r for r, f in enumerate(kept)}
        offsets = t0[kept].copy()
        offsets[0] = 0.0
        end_sites = {where[i]: scale * C @ self.joints[i].end_site for i in kept
                     if self.joints[i].end_site is not None}
        return Skeleton(
            names=tuple(self.joints[i].name for i in kept),
            parents=np.array([-1] + [where[self.joints[i].parent] for i in kept[1:]], dtype=int),
            offsets=scale * offsets @ C.T,
            end_sites=end_sites,
            rotation_orders=tuple(self.ch.orders[i] for i in kept),
            role_names=role_names,
        )

    def _decode_file(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """File-frame root positions (F, 3) and local rotations (F, J_kept, 4)."""
        qf = self.ch.local_quats(values)
        t = self.ch.translations(values)
        c0 = self.chain[0]
        p, R = t[:, c0].copy(), qf[:, c0]
        for i in self.chain[1:]:
            p = p + (quat_to_mat(R) @ t[:, i][..., None])[..., 0]
            R = quat_mul(R, qf[:, i])
        q = qf[:, self.kept].copy()
        q[:, 0] = R
        return p, q

    def decode(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World root positions (F, 3) in metres and local quaternions (F, J_kept, 4), wxyz."""
        p, q = self._decode_file(values)
        return self.scale * p @ self.C.T, rotate_quat_axes(q, self.C)

    def drift(self, values: np.ndarray) -> float:
        """Largest change (m) of a kept joint's position channels from the first frame."""
        out = 0.0
        for i in self.kept[1:]:
            if i in self.ch.pos_cols:
                v = values[:, self.ch.pos_cols[i]]
                out = max(out, float(np.nanmax(np.abs(v - v[0]))) * self.scale)
        return out

    def info(self, values: np.ndarray | None, drift: float = 0.0) -> BVHInfo:
        layout = None if values is None else BVHLayout(
            tuple(self.joints), tuple(self.kept), tuple(self.chain), values, self.up,
            self.scale, self.mot.frame_time)
        folded = tuple(self.joints[i].name for i in self.chain[:-1])
        notes = [self.note] if self.note else []
        if folded:
            notes.append(f"joints {', '.join(folded)} above {self.joints[self.chain[-1]].name} "
                         "folded into the root motion")
        return BVHInfo(self.path, self.scale, self.unit, self.hip_height, self.mot.frame_time,
                       self.mot.n_frames, tuple(tuple(j.channels) for j in self.joints), drift,
                       tuple(self.mot.nan_frames), self.up, self.stature * self.scale, folded,
                       tuple(notes), layout)

    def values(self) -> np.ndarray:
        """Every value row (F, n_channels), file units and axes, parsed into preallocated blocks
        (no list of per-row arrays): the header's frame count sizes them, capped at
        ``VALUE_BLOCK_MAX_ROWS`` rows a block so a lying header cannot reserve gigabytes."""
        n_ch = self.ch.n_channels
        blocks: list[np.ndarray] = []
        block, k, done = np.empty((0, n_ch)), 0, 0
        for v in self.rows():
            if k == len(block):
                if k:
                    blocks.append(block)
                    done += k
                block = np.empty((max(1, min(self.mot.n_frames - done, VALUE_BLOCK_MAX_ROWS)),
                                  n_ch))
                k = 0
            block[k] = v
            k += 1
        blocks.append(block[:k])
        return blocks[0] if len(blocks) == 1 else np.concatenate(blocks)

    def decode_all(self, values: np.ndarray, block: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`decode` of every row, ``block`` rows at a time (default ``DECODE_BLOCK_ROWS``)
        into the final (F, 3) and (F, J_kept, 4) arrays: the per-frame arithmetic of one call,
        so the same values, without the (F, J, 3, 3) temporaries of a whole long clip at once."""
        block = block or DECODE_BLOCK_ROWS
        F = values.shape[0]
        if F <= block:
            return self.decode(values)
        root = np.empty((F, 3))
        q = np.empty((F, len(self.kept), 4))
        for s in range(0, F, block):
            root[s:s + block], q[s:s + block] = self.decode(values[s:s + block])
        return root, q

    def rows(self) -> Iterator[np.ndarray]:
        """Every value row: the buffered first frames, then the rest of the file."""
        yield from self.buffer
        while (v := self.mot.next_values()) is not None:
            yield v
        if self.mot.n_read != self.mot.n_frames:
            raise self.mot.count_error()


def _ancestors(joints: list[Joint], j: int) -> set[int]:
    out = set()
    j = joints[j].parent
    while j >= 0:
        out.add(j)
        j = joints[j].parent
    return out


def _fps(frame_time: float) -> float:
    """Frame rate; 1/0.00833333 is snapped to 120 (files print 1/fps with ~6 digits)."""
    fps = 1.0 / frame_time
    return float(round(fps)) if abs(fps - round(fps)) < 1e-3 * fps else fps


def _open(path: str) -> IO[str]:
    try:
        return open(path, encoding="utf-8", errors="surrogateescape")  # bvh_parse: one line
    except IsADirectoryError:
        raise BVHError(f"{path}: is a folder, not a BVH file") from None
    except FileNotFoundError:
        raise BVHError(f"{path}: no such file") from None
    except OSError as e:
        raise BVHError(f"{path}: cannot read ({e.strerror})") from None


def read_bvh(path: str | Path, scale: float | None = None, allow_nan: bool = False,
             up: str | None = None, height: float | None = None,
             role_names: tuple = ()) -> BVHMotion:
    """Read a whole BVH file into world (z-up, metres) motion; ``.info`` holds units and layout.

    ``scale`` is metres per file unit; None detects it from the standing hip height (or scales
    the stature to ``height`` metres); ``up`` is "y" | "z" or None to detect
    (adapter.motion.units). ``role_names`` ride on the Skeleton (``--roles``). Raises BVHError
    "FILE:LINE: what is wrong" on malformed input. ``allow_nan`` keeps frames with NaN/inf
    values (listed in ``info.nan_frames``) instead of raising; frame 0 must still be finite.
    """
    path = str(path)
    with _open(path) as f:
        r = _Reader(f, path, scale, up, height, allow_nan, role_names)
        values = r.values()
    root, q = r.decode_all(values)
    return BVHMotion(r.skeleton, r.fps, root, q, path, info=r.info(values, r.drift(values)))


def iter_bvh(path: str | Path, scale: float | None = None, up: str | None = None,
             height: float | None = None) -> tuple[Skeleton, float, Iterator[Frame]]:
    """Stream a BVH file: (skeleton, fps, frames), reading one motion line per frame.

    The header and the first frames (units and axes: adapter.motion.units.DETECT_FRAMES) are
    read now; the rest lazily. The Frames count is checked when the iterator is exhausted. Same
    conventions as :func:`read_bvh`.
    """
    path = str(path)
    f = _open(path)  # closed by _frames
    try:
        r = _Reader(f, path, scale, up, height)
    except BaseException:
        f.close()
        raise
    return r.skeleton, r.fps, _frames(f, r)


def _frames(f: IO[str], r: _Reader) -> Iterator[Frame]:
    with f:
        for v in r.rows():
            root, q = r.decode(v[None])
            yield Frame(root[0], q[0])
