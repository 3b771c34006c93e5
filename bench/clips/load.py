"""Read a clip file (BVH, or AMC with its ASF) with the user's reading options: the one load_clip.

Every command that reads motion takes the same flags (:func:`add_read_arguments`):
``--unit auto|m|cm|mm|inch|cmu|<metres per unit>``, ``--up auto|y|z``, ``--height METRES``
(scale the skeleton to this standing height) and ``--roles FILE.toml`` (role -> joint name),
collected in :class:`ReadOptions`. With the defaults the reader detects units and axes from the
skeleton (adapter.motion.units) and the roles from names and topology (adapter.motion.roles).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from adapter.errors import MotionError, RolesError
from adapter.motion.asf import read_amc, read_asf
from adapter.motion.bvh import read_bvh
from adapter.motion.roles import load_roles_toml, roles_for
from adapter.motion.skeleton import Motion, Skeleton
from adapter.motion.units import measure_body, parse_unit, parse_up
from bench.errors import BenchError


@dataclass(frozen=True)
class ClipInfo:
    """Where a Motion came from: path, format, units and the file frame of motion index 0."""

    path: str = ""
    fmt: str = "memory"  # "amc" | "bvh" | "memory"
    units: str = "m"
    scale: float = 1.0  # metres per file length unit
    first_frame: int = 0
    notes: tuple[str, ...] = ()
    translation_drift_m: float = 0.0  # BVH joints' translation channels: max change (m)
    up_axis: str = "y"  # the file's up axis
    hip_height_m: float | None = None  # standing hip height the reader measured (m)
    bvh: object = field(default=None, repr=False, compare=False)  # BVHInfo of a BVH clip


#: metres per file unit a ``--unit`` number may be: 0.01 mm to 100 m
UNIT_RANGE_M = (1e-5, 100.0)
#: standing heights (m) ``--height`` may scale a skeleton to
HEIGHT_RANGE_M = (0.3, 3.0)
MSG_UNIT_RANGE = ("--unit {value:g}: {value:g} m per file unit is no length unit (want "
                  "{lo:g} to {hi:g} m per unit, or auto, m, cm, mm, inch, cmu)")
MSG_HEIGHT = "{flag} {value}: want a standing height in metres ({lo:g}-{hi:g})"
MSG_ROLES_EMPTY = ("--roles {path}: no roles in it (want lines like lhand = \"LeftHand\"; "
                   "without --roles they are found from names and topology)")
MSG_ROLES_FIT = "{path}: --roles {roles}: {error}"


@dataclass(frozen=True)
class ReadOptions:
    """How to read a clip: None = detect. ``unit`` metres per file unit, ``up`` "y" | "z",
    ``height`` standing height (m) to scale to, ``roles`` (role, joint name(s)) pairs."""

    unit: float | None = None
    up: str | None = None
    height: float | None = None
    roles: tuple[tuple[str, str | tuple[str, ...]], ...] = ()
    roles_file: str = field(default="", compare=False)  # where ``roles`` came from (messages)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ReadOptions:
        """From the flags of :func:`add_read_arguments`; BenchError naming a bad flag."""
        try:
            unit = parse_unit(getattr(args, "unit", "auto") or "auto")
            up = parse_up(getattr(args, "up", "auto"))
        except ValueError as e:
            raise BenchError(f"--{'unit' if 'unit' in str(e) else 'up'}: {e}") from None
        lo, hi = UNIT_RANGE_M
        if unit is not None and not lo <= unit <= hi:
            raise BenchError(MSG_UNIT_RANGE.format(value=unit, lo=lo, hi=hi))
        flag = "--body-height" if hasattr(args, "body_height") else "--height"  # render: pixels
        height = getattr(args, "body_height", getattr(args, "height", None))
        lo, hi = HEIGHT_RANGE_M
        if height is not None and not (np.isfinite(height) and lo <= height <= hi):
            raise BenchError(MSG_HEIGHT.format(flag=flag, value=height, lo=lo, hi=hi))
        roles: tuple = ()
        roles_file = getattr(args, "roles", None) or ""
        if roles_file:
            try:
                roles = tuple(load_roles_toml(roles_file).items())
            except RolesError as e:
                raise BenchError(f"--roles {e}") from None
            if not roles:
                raise BenchError(MSG_ROLES_EMPTY.format(path=roles_file))
        return cls(unit, up, height, roles, roles_file)

    def key(self) -> tuple[tuple[str, Any], ...]:
        """The options that differ from detection, as sorted (name, JSON value) pairs: part of
        a sweep cell's id and a corpus clip's resume key (another unit is another result);
        empty with the defaults, so ids of runs without reading flags do not change."""
        out: list[tuple[str, Any]] = []
        for name in ("height", "roles", "unit", "up"):
            v = getattr(self, name)
            if v is None or v == ():
                continue
            out.append((name, v))  # tuples (hashable: cells are); JSON writes them as lists
        return tuple(out)

    @classmethod
    def from_key(cls, key: tuple | list) -> ReadOptions:
        """The options of a :meth:`key` (also after a JSON round trip)."""
        d = dict((str(k), v) for k, v in key)
        roles = tuple((str(r), tuple(n) if isinstance(n, list | tuple) else str(n))
                      for r, n in d.get("roles", ()))
        unit = d.get("unit")
        height = d.get("height")
        return cls(None if unit is None else float(unit), d.get("up"),
                   None if height is None else float(height), roles)


def read_columns(key: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """A :meth:`ReadOptions.key` as table columns ``read_<name>`` (roles as JSON text)."""
    return {f"read_{k}": v if isinstance(v, int | float | str) else json.dumps(v) for k, v in key}


def add_read_arguments(p: argparse.ArgumentParser, height_flag: str = "--height") -> None:
    """The reading flags every motion-reading command takes (see the module docstring);
    ``height_flag`` renames ``--height`` where a command already uses it (render: pixels)."""
    g = p.add_argument_group("reading the motion (default: detected from the skeleton)")
    g.add_argument("--unit", default="auto", metavar="UNIT",
                   help="file length unit: auto, m, cm, mm, inch, cmu (CMU ASF, 1/0.45 inch) or "
                   "metres per unit (default: auto, from the standing hip height)")
    g.add_argument("--up", default="auto", choices=["auto", "y", "z"],
                   help="the file's up axis (default: auto, from where the head is)")
    g.add_argument(height_flag, dest="height" if height_flag == "--height" else "body_height",
                   type=float, metavar="METRES",
                   help="scale the skeleton to this standing height (giant or tiny rigs)")
    g.add_argument("--roles", metavar="FILE.toml",
                   help="role -> joint name, e.g. lhand = \"mixamorig:LeftHand\", spine = "
                   "[\"Spine\", \"Chest\"] (default: found from names and topology)")


def _looks_like_rest_pose(motion: Motion, deg: float = 10.0, ratio: float = 4.0) -> bool:
    """Frame 0 is a rest/T-pose (CMU BVH) if the largest joint turn from frame 0 to 1 exceeds
    ``deg`` and ``ratio`` times the 90th percentile of that largest turn between later frames
    (CMU: 24-89 deg against 3-14 deg)."""
    if len(motion) < 4:
        return False
    q = motion.rotations
    dot = np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=-1)), 0.0, 1.0)
    turn = np.degrees(2.0 * np.arccos(dot)).max(axis=1)
    return bool(turn[0] > deg and turn[0] > ratio * np.nanpercentile(turn[1:], 90))


def _with_roles(skel: Skeleton, roles: tuple) -> Skeleton:
    return replace(skel, role_names=roles) if roles else skel


def _scaled(motion: Motion, factor: float) -> Motion:
    s = motion.skeleton
    skel = replace(s, offsets=s.offsets * factor,
                   end_sites={j: e * factor for j, e in s.end_sites.items()})
    return Motion(skel, motion.fps, motion.root_pos * factor, motion.rotations, motion.source)


def load_clip(path: str | Path, asf: str | Path | None = None, fps: float = 120.0,
              keep_rest: bool = False, allow_nan: bool = False,
              options: ReadOptions = ReadOptions()) -> tuple[Motion, ClipInfo]:
    """Read an AMC (needs ``asf``; ``fps`` = capture rate) or BVH clip and describe it.

    A BVH whose frame 0 looks like a rest pose (CMU T-pose) has it dropped unless ``keep_rest``;
    ``ClipInfo.first_frame`` keeps the file's frame numbering. ``allow_nan`` keeps BVH frames
    with NaN/inf values (the stream consumer holds them) instead of raising. ``--roles`` naming
    joints the clip does not have is refused here (one line naming the clip and the roles
    file), not in the first command that needs the roles."""
    motion, info = _load_clip(path, asf, fps, keep_rest, allow_nan, options)
    if options.roles:
        try:
            roles_for(motion.skeleton)
        except RolesError as e:
            raise BenchError(MSG_ROLES_FIT.format(path=path, roles=options.roles_file or "given",
                                                  error=e)) from None
    return motion, info


def _load_clip(path: str | Path, asf: str | Path | None, fps: float, keep_rest: bool,
               allow_nan: bool, options: ReadOptions) -> tuple[Motion, ClipInfo]:
    p = Path(path)
    suffix = p.suffix.lower()
    if p.is_dir():
        raise BenchError(f"{p}: is a folder, not a motion file")
    if suffix == ".amc":
        if asf is None:
            raise MotionError(f"{p}: an AMC clip needs its skeleton: pass --asf FILE.asf")
        sk = read_asf(asf)
        m = read_amc(p, sk, fps)
        m = Motion(_with_roles(m.skeleton, options.roles), m.fps, m.root_pos, m.rotations,
                   m.source)
        notes = [f"AMC has no frame rate: {fps:g} fps assumed"]
        scale = sk.metres_per_unit
        if options.height is not None:
            body = measure_body(m.skeleton, m.root_pos[:120], m.rotations[:120], "z",
                                roles_for(m.skeleton))
            factor = options.height / body.stature
            m, scale = _scaled(m, factor), scale * factor
            notes.append(f"scaled to a standing height of {options.height:g} m (--height)")
        return m, ClipInfo(str(p), "amc", sk.units, scale, 1, tuple(notes), up_axis="y")
    if suffix == ".bvh":
        m = read_bvh(p, scale=options.unit, allow_nan=allow_nan, up=options.up,
                     height=options.height, role_names=options.roles)
        binfo = m.info
        notes = list(binfo.notes)
        drift = float(binfo.translation_drift)
        if drift > 0:
            notes.append(f"bone translation channels vary by up to {drift:.4f} m "
                         "(the first frame's are the bone offsets)")
        first = 0
        if not keep_rest and _looks_like_rest_pose(m):
            m, first = m.drop_first(), 1
            notes.append("frame 0 is a rest pose: dropped")
        return m, ClipInfo(str(p), "bvh", f"BVH {binfo.unit}, 1 unit = {binfo.scale:.6g} m",
                           binfo.scale, first, tuple(notes), drift, binfo.up_axis,
                           binfo.hip_height * binfo.scale, binfo)
    raise MotionError(f"{p}: unknown clip format {suffix!r} (want .amc or .bvh)")
