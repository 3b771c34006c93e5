"""BVH text -> joints, channel layout and motion lines (file units and axes, nothing converted).

The hierarchy is parsed with an explicit stack (a file nested 1,500 levels deep parses, it does
not hit Python's recursion limit). A UTF-8 byte-order mark is accepted. Every error is a
one-line :class:`BVHError` "FILE:LINE: what is wrong".
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import IO

import numpy as np

from adapter.errors import BVHError
from adapter.motion.rotations import quat_mul

CHANNEL_KINDS = {
    "xposition": ("pos", 0), "yposition": ("pos", 1), "zposition": ("pos", 2),
    "xrotation": ("rot", 0), "yrotation": ("rot", 1), "zrotation": ("rot", 2),
}
_CHANNEL_NAMES = "Xposition Yposition Zposition Xrotation Yrotation Zrotation"
_FRAMES_RE = re.compile(r"^Frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^Frame\s*Time\s*:\s*(\S*)\s*$", re.IGNORECASE)
_AXES = "XYZ"
#: Frame Time accepted (s): 10 kHz to 1 Hz.
FRAME_TIME_RANGE = (1e-4, 1.0)
#: a rotation channel beyond this (deg) is garbage, not an unwrapped turn (a spin of a turn a
#: second for 7 hours stays below it); such a value is treated like NaN: held and flagged
#: in a later frame (``allow_nan``), refused in frame 0 or without ``allow_nan``
ROTATION_MAX_DEG = 1e7
_NOT_UTF8 = re.compile("[\udc80-\udcff]")  # bytes that are not UTF-8, as surrogateescape reads
MSG_NOT_UTF8 = "not UTF-8 text (byte 0x{byte:02x}); expected a BVH motion file"
#: a bone OFFSET beyond this many file units is garbage (10 km in millimetres)
OFFSET_MAX_UNITS = 1e7
MSG_HUGE_OFFSET = "{what} is {value}: beyond {limit:g} file units (garbage, not a bone)"
MSG_HUGE_ROTATION = ("frame {frame}: rotation {value} deg for channel {channel!r} is beyond "
                     "{limit:g} deg (garbage, not a joint angle)")


@dataclass
class Joint:
    """One ROOT/JOINT block as written: file units and axes."""

    name: str
    parent: int
    line: int
    offset: np.ndarray | None = None
    channels: list[str] = field(default_factory=list)
    end_site: np.ndarray | None = None


class Lines:
    """Line reader that counts lines (1-based) and yields whitespace tokens until MOTION."""

    def __init__(self, f: IO[str], path: str) -> None:
        self.f, self.path, self.lineno = f, path, 0
        self._pending: list[str] = []

    def err(self, msg: str, line: int | None = None) -> BVHError:
        return BVHError(f"{self.path}:{self.lineno if line is None else line}: {msg}")

    def readline(self) -> str | None:
        """Next raw line without its line end (CRLF or LF) or a leading BOM, None at the end."""
        s = self.f.readline()
        if not s:
            return None
        self.lineno += 1
        if self.lineno == 1:
            s = s.lstrip("\ufeff")
        if not s.isascii() and (bad := _NOT_UTF8.search(s)):  # read with surrogateescape
            raise self.err(MSG_NOT_UTF8.format(byte=ord(bad.group()) - 0xDC00))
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
        if abs(v) > OFFSET_MAX_UNITS:
            raise self.err(MSG_HUGE_OFFSET.format(what=what, value=tok, limit=OFFSET_MAX_UNITS))
        return v

    def name_rest(self) -> list[str]:
        """Tokens left on the current line before a '{' (a joint name with spaces, as 3ds Max
        writes "JOINT Bip01 L Thigh"), consumed."""
        out = []
        while self._pending and self._pending[-1] != "{":
            out.append(self._pending.pop())
        return out

    def rest_of_line(self) -> list[str]:
        out, self._pending = self._pending[::-1], []
        return out


def parse_hierarchy(lines: Lines) -> list[Joint]:
    """Joints of ``HIERARCHY ROOT ... MOTION`` in file order (parents before children)."""
    tok = lines.token("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise lines.err(f"expected HIERARCHY, got {tok!r}")
    tok = lines.token("ROOT")
    if tok.upper() != "ROOT":
        raise lines.err(f"expected ROOT after HIERARCHY, got {tok!r}")
    joints: list[Joint] = []
    _open_joint(lines, joints, lines.token("root name"), -1)
    stack = [0]
    while stack:
        me = stack[-1]
        j = joints[me]
        tok = lines.token(f"'}}' closing joint {j.name!r} (opened at line {j.line})")
        key = tok.upper()
        if key == "}":
            if j.offset is None:
                raise lines.err(f"joint {j.name!r} (line {j.line}) has no OFFSET")
            stack.pop()
        elif key == "OFFSET":
            j.offset = np.array([lines.number(f"OFFSET of {j.name!r}") for _ in range(3)])
        elif key == "CHANNELS":
            n_tok = lines.token(f"channel count of {j.name!r}")
            if not n_tok.isdigit():
                raise lines.err(f"joint {j.name!r}: channel count {n_tok!r} is not an integer")
            j.channels = [lines.token(f"channel of {j.name!r}") for _ in range(int(n_tok))]
            _check_channels(lines, j)
        elif key == "JOINT":
            _open_joint(lines, joints, lines.token("joint name"), me)
            stack.append(len(joints) - 1)
        elif key == "END":
            _end_site(lines, j)
        elif key == "MOTION":
            raise lines.err(f"MOTION reached with {len(stack)} unclosed '{{' (joint "
                            f"{joints[stack[0]].name!r} opened at line {joints[stack[0]].line})")
        else:
            raise lines.err(f"unexpected {tok!r} in joint {j.name!r}")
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


def _open_joint(lines: Lines, joints: list[Joint], name: str, parent: int) -> None:
    line = lines.lineno
    name = " ".join([name, *lines.name_rest()])
    if any(j.name == name for j in joints):
        raise lines.err(f"joint name {name!r} is used twice (first at line "
                        f"{next(j.line for j in joints if j.name == name)}); names must be "
                        "unique")
    joints.append(Joint(name, parent, line))
    tok = lines.token("'{'")
    if tok != "{":
        raise lines.err(f"expected '{{' after joint {name!r}, got {tok!r}")


def _end_site(lines: Lines, j: Joint) -> None:
    site = lines.token("Site")
    if site.upper() != "SITE":
        raise lines.err(f"expected 'End Site' in joint {j.name!r}, got 'End {site}'")
    if j.end_site is not None:
        raise lines.err(f"joint {j.name!r} has a second End Site")
    if lines.token("'{'") != "{":
        raise lines.err(f"expected '{{' after End Site of {j.name!r}")
    if lines.token("OFFSET").upper() != "OFFSET":
        raise lines.err(f"End Site of {j.name!r} must start with OFFSET")
    j.end_site = np.array([lines.number(f"End Site OFFSET of {j.name!r}") for _ in range(3)])
    if lines.token("'}'") != "}":
        raise lines.err(f"expected '}}' closing the End Site of {j.name!r}")


def _check_channels(lines: Lines, j: Joint) -> None:
    pos, rot = [], []
    for c in j.channels:
        kind = CHANNEL_KINDS.get(c.lower())
        if kind is None:
            raise lines.err(f"unknown channel {c!r} in joint {j.name!r} (known: {_CHANNEL_NAMES})")
        (pos if kind[0] == "pos" else rot).append(kind[1])
    for what, axes in (("position", pos), ("rotation", rot)):
        if axes and sorted(axes) != [0, 1, 2]:
            raise lines.err(f"joint {j.name!r}: {what} channels must be X, Y and Z once each, "
                            f"got {' '.join(j.channels)}")


class MotionLines:
    """The MOTION section: ``Frames:``/``Frame Time:`` and one checked value row per call."""

    def __init__(self, lines: Lines, n_channels: int, channel_names: list[str]) -> None:
        self.lines, self.n_channels, self.channel_names = lines, n_channels, channel_names
        self.rot_idx = np.array([k for k, c in enumerate(channel_names)
                                 if c.lower().endswith("rotation")], dtype=int)
        self.allow_nan = False
        self.nan_frames: list[int] = []
        self.n_frames, self.frames_line = self._header_value(_FRAMES_RE, "Frames:", int)
        if self.n_frames < 1:
            raise lines.err(f"Frames: {self.n_frames}, need at least one frame")
        self.frame_time, _ = self._header_value(_FRAME_TIME_RE, "Frame Time:", float)
        lo, hi = FRAME_TIME_RANGE
        if not (math.isfinite(self.frame_time) and self.frame_time > 0):
            raise lines.err(f"Frame Time must be > 0 s, got {self.frame_time}")
        if not lo <= self.frame_time <= hi:
            raise lines.err(f"Frame Time {self.frame_time:g} s is outside {lo:g}-{hi:g} s "
                            f"({1 / hi:g}-{1 / lo:g} fps)")
        self.n_read = 0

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
        n = self.n_channels
        if len(toks) != n:
            raise lines.err(f"frame {frame} has {len(toks)} values, expected {n}")
        try:
            v = np.array(toks, dtype=float)
        except ValueError:
            bad = next(k for k, t in enumerate(toks) if not _is_float(t))
            raise lines.err(f"frame {frame}: non-numeric value {toks[bad]!r} for channel "
                            f"{self.channel_names[bad]!r}") from None
        finite = bool(np.isfinite(v).all())
        huge = finite and self.rot_idx.size > 0 and (
            float(np.abs(v[self.rot_idx]).max()) > ROTATION_MAX_DEG)
        if (not finite or huge) and self.allow_nan:
            self.nan_frames.append(frame)  # kept: a stream consumer holds/flags such frames
            if huge:
                r = self.rot_idx
                v[r[np.abs(v[r]) > ROTATION_MAX_DEG]] = np.nan
        elif not finite:
            bad = int(np.nonzero(~np.isfinite(v))[0][0])
            raise lines.err(f"frame {frame}: non-finite value {toks[bad]} for channel "
                            f"{self.channel_names[bad]!r}")
        elif huge:
            r = self.rot_idx
            bad = int(r[np.argmax(np.abs(v[r]))])
            raise lines.err(MSG_HUGE_ROTATION.format(frame=frame, value=toks[bad],
                                                     channel=self.channel_names[bad],
                                                     limit=ROTATION_MAX_DEG))
        self.n_read += 1
        return v


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


@dataclass(frozen=True, eq=False)
class BVHLayout:
    """The input file's own hierarchy and values, to write an output that lines up with it."""

    joints: tuple[Joint, ...]  # as parsed: names, parents, OFFSETs, channels, End Sites
    kept: tuple[int, ...]  # file joint index of each Skeleton joint
    chain: tuple[int, ...]  # file joints from the file's ROOT down to the Skeleton root
    values: np.ndarray  # (F, n_channels) as read, file units and axes
    up: str  # "y" | "z"
    scale: float  # metres per file unit
    frame_time: float  # s, as written


class Channels:
    """Column indices that turn a (F, n_channels) block into file-frame local transforms."""

    def __init__(self, joints: list[Joint] | tuple[Joint, ...]) -> None:
        n_ch = sum(len(j.channels) for j in joints)
        self.n_channels = n_ch
        zero = n_ch  # index of an appended zero column, for channels a joint does not have
        J = len(joints)
        self.rot_cols = np.full((J, 3), zero, dtype=int)
        self.has_rot = np.zeros(J, dtype=bool)
        self.orders: list[str] = []
        self.pos_cols: dict[int, np.ndarray] = {}
        self.channel_names: list[str] = []
        self.offsets = np.array([j.offset for j in joints], dtype=float)
        onehot = np.zeros((3, J, 4))
        col = 0
        for i, j in enumerate(joints):
            rot_axes: list[int] = []
            pos = np.full(3, zero, dtype=int)
            for c in j.channels:
                kind, axis = CHANNEL_KINDS[c.lower()]
                if kind == "rot":
                    self.rot_cols[i, len(rot_axes)] = col
                    rot_axes.append(axis)
                else:
                    pos[axis] = col
                self.channel_names.append(f"{j.name} {c}")
                col += 1
            self.has_rot[i] = bool(rot_axes)
            if not rot_axes:
                rot_axes = [2, 0, 1]  # no rotation channels: identity, written back as ZXY
            for k, a in enumerate(rot_axes):
                onehot[k, i, 1 + a] = 1.0
            self.orders.append("".join(_AXES[a] for a in rot_axes))
            if (pos != zero).any():
                self.pos_cols[i] = pos
        self.onehot = onehot

    def local_quats(self, values: np.ndarray) -> np.ndarray:
        """File-frame local rotations (F, J, 4) wxyz of a (F, n_channels) block."""
        F = values.shape[0]
        ext = np.concatenate([values, np.zeros((F, 1))], axis=1)
        half = np.deg2rad(ext[:, self.rot_cols]) * 0.5  # (F, J, 3)
        c, s = np.cos(half), np.sin(half)
        e = [self.onehot[k] * s[..., k, None] for k in range(3)]
        for k in range(3):
            e[k][..., 0] = c[..., k]
        return quat_mul(quat_mul(e[0], e[1]), e[2])

    def translations(self, values: np.ndarray) -> np.ndarray:
        """File-unit local translations (F, J, 3): position channels where present, else OFFSET."""
        F = values.shape[0]
        t = np.broadcast_to(self.offsets, (F,) + self.offsets.shape).copy()
        ext = np.concatenate([values, np.zeros((F, 1))], axis=1)
        for i, cols in self.pos_cols.items():
            t[:, i] = ext[:, cols]
        return t
