"""MJCF edits that make a variant: absolute asset paths, room cuts, raised seats, scaled heights."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from bench.spaces.variants.layout import _subtree
from bench.spaces.variants.spec import VariantError, VariantSpec, _fmt


def _absolutize_assets(root: ET.Element, base: Path) -> None:
    """Make asset paths absolute so the variant text compiles from anywhere."""
    comp = root.find("compiler")
    dirs = ("meshdir", "texturedir", "assetdir")
    has_dir = comp is not None and any(comp.get(k) for k in dirs)
    if comp is not None:
        for k in dirs:
            v = comp.get(k)
            if v and not os.path.isabs(v):
                comp.set(k, str((base / v).resolve()))
    if not has_dir:
        for el in root.iter():
            f = el.get("file")
            if f and not os.path.isabs(f):
                el.set("file", str((base / f).resolve()))


def _xml_bodies(worldbody: ET.Element) -> list[ET.Element]:
    """Body elements in MuJoCo's id order (depth-first document order), worldbody first."""
    return [worldbody, *worldbody.iter("body")]


def _describe(spec: VariantSpec) -> str:
    parts = [f"size={spec.size:+.3g}", f"yaw={spec.yaw_deg:+.3g}deg"]
    if spec.object:
        parts.append(f"object={spec.object}")
    if tuple(spec.shift) != (0.0, 0.0):
        parts.append(f"shift=({spec.shift[0]:+.3g},{spec.shift[1]:+.3g})")
    if spec.height or spec.height_m:
        parts.append(f"height={spec.height:+.3g}/{spec.height_m:+.3g}m")
    if spec.cut_corner is not None:
        parts.append(f"cut_corner={spec.cut_corner}")
    if spec.cp_count is not None:
        parts.append(f"cp_count={spec.cp_count}")
    if spec.seat_raise_m:
        parts.append(f"seat_raise={spec.seat_raise_m:+.3g}m")
    return " ".join(parts)


def _cut(room: np.ndarray, cut: tuple[int, float], label: str) -> tuple[np.ndarray, np.ndarray]:
    i, length = int(cut[0]), float(cut[1])
    n = len(room)
    if not 0 <= i < n:
        raise VariantError(f"{label}: cut_corner index {i} outside the room's {n} vertices")
    v, a, b = room[i], room[(i - 1) % n], room[(i + 1) % n]
    if length <= 0 or length >= min(np.linalg.norm(a - v), np.linalg.norm(b - v)):
        raise VariantError(f"{label}: cut length {length} m must be in (0, shorter edge)")
    p1 = v + length * (a - v) / np.linalg.norm(a - v)
    p2 = v + length * (b - v) / np.linalg.norm(b - v)
    out = np.concatenate([room[:i], [p1, p2], room[i + 1:]])
    return out, np.array([v, (p1 + p2) / 2.0])


def _seat_zmap(z: float, fz: float, seat: float, raise_m: float) -> float:
    """World z after raising a seat at ``seat`` by ``raise_m``: stretched below, shifted above."""
    if z <= seat:
        return fz + (z - fz) * (seat + raise_m - fz) / (seat - fz)
    return z + raise_m


def _raise_seat(model, bodies: list[ET.Element], b: int, zmap, label: str, name: str) -> None:
    """Apply the world-z map ``zmap`` to the geoms and sites of top-level body b (no children):
    each vertical box/cylinder/capsule keeps its bottom and top on the map, spheres their centre."""

    if _subtree(model, b) != [b]:
        raise VariantError(f"{label}: seat_raise_m needs object {name!r} without child bodies")
    q = model.body_quat[b]
    if abs(q[1]) > 1e-9 or abs(q[2]) > 1e-9:
        raise VariantError(f"{label}: object {name!r} is tilted; seat_raise_m needs yaw only")
    bz = float(model.body_pos[b][2])
    nbz = zmap(bz)
    el = bodies[b]
    gids = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
    for gel, g in zip(el.findall("geom"), gids, strict=True):
        typ = model.geom_type[g]
        Rg = np.zeros(9)
        mujoco.mju_quat2Mat(Rg, model.geom_quat[g])
        vertical = abs(Rg[8]) > 1 - 1e-9
        s = model.geom_size[g].copy()
        gp = model.geom_pos[g].copy()
        half = {int(mujoco.mjtGeom.mjGEOM_BOX): 2, int(mujoco.mjtGeom.mjGEOM_CYLINDER): 1,
                int(mujoco.mjtGeom.mjGEOM_CAPSULE): 1}.get(int(typ))
        if typ == mujoco.mjtGeom.mjGEOM_SPHERE:
            gp[2] = zmap(bz + gp[2]) - nbz
        elif half is not None and vertical:
            lo, hi = zmap(bz + gp[2] - s[half]) - nbz, zmap(bz + gp[2] + s[half]) - nbz
            gp[2], s[half] = (lo + hi) / 2.0, (hi - lo) / 2.0
        else:
            raise VariantError(f"{label}: object {name!r} has a geom seat_raise_m cannot map "
                               "(only vertical boxes, cylinders, capsules and spheres)")
        for a in ("fromto", "euler", "axisangle", "xyaxes", "zaxis"):
            gel.attrib.pop(a, None)
        gel.set("pos", _fmt(gp))
        gel.set("quat", _fmt(model.geom_quat[g]))
        gel.set("size", _fmt(s[: {2: 1, 3: 2, 5: 2, 6: 3}.get(int(typ), 3)]))
    sids = [k for k in range(model.nsite) if model.site_bodyid[k] == b]
    for sel, k in zip(el.findall("site"), sids, strict=True):
        p = model.site_pos[k].copy()
        p[2] = zmap(bz + p[2]) - nbz
        sel.set("pos", _fmt(p))


def _scale_subtree_z(model, bodies: list[ET.Element], b: int, sz: float, label: str,
                     name: str) -> None:
    """Scale local z of every frame, geom and site below top-level body b (world z about floor)."""

    top_q = model.body_quat[b]
    if abs(top_q[1]) > 1e-9 or abs(top_q[2]) > 1e-9:
        raise VariantError(f"{label}: object {name!r} is tilted; height needs yaw-only bodies")
    for bb in _subtree(model, b):
        el = bodies[bb]
        if bb != b:
            q = model.body_quat[bb]
            if abs(q[1]) > 1e-9 or abs(q[2]) > 1e-9:
                raise VariantError(f"{label}: object {name!r} has a tilted child body")
            p = model.body_pos[bb].copy()
            p[2] *= sz
            el.set("pos", _fmt(p))
        gids = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bb]
        for gel, g in zip(el.findall("geom"), gids, strict=True):
            typ = model.geom_type[g]
            if typ == mujoco.mjtGeom.mjGEOM_MESH:
                raise VariantError(f"{label}: object {name!r} has a mesh geom; height change "
                                   "supports primitive geoms only")
            Rg = np.zeros(9)
            mujoco.mju_quat2Mat(Rg, model.geom_quat[g])
            zz = abs(Rg[8])
            s = model.geom_size[g].copy()
            if typ == mujoco.mjtGeom.mjGEOM_BOX:
                if zz < 1 - 1e-9:
                    raise VariantError(f"{label}: object {name!r} has a tilted box geom")
                s[2] *= sz
            elif typ in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
                if zz > 1 - 1e-9:
                    s[1] *= sz
                elif zz > 1e-9:
                    raise VariantError(f"{label}: object {name!r} has a slanted cylinder/capsule")
            elif typ == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
                s[2] *= sz
            gp = model.geom_pos[g].copy()
            gp[2] *= sz
            for a in ("fromto", "euler", "axisangle", "xyaxes", "zaxis"):
                gel.attrib.pop(a, None)
            gel.set("pos", _fmt(gp))
            gel.set("quat", _fmt(model.geom_quat[g]))
            gel.set("size", _fmt(s[: {2: 1, 3: 2, 4: 3, 5: 2, 6: 3}.get(int(typ), 3)]))
        sids = [s_ for s_ in range(model.nsite) if model.site_bodyid[s_] == bb]
        for sel, s_ in zip(el.findall("site"), sids, strict=True):
            p = model.site_pos[s_].copy()
            p[2] *= sz
            sel.set("pos", _fmt(p))


def _scale_world_geom(model, el: ET.Element, g: int, k: float, room_map) -> None:
    """A world-level geom (wall) keeps its place relative to the scaled room; boxes stretch."""

    el.attrib.pop("fromto", None)
    el.set("pos", _fmt(room_map(model.geom_pos[g])))
    if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        s = model.geom_size[g].copy()
        s[:2] *= k
        el.set("size", _fmt(s))
        el.set("quat", _fmt(model.geom_quat[g]))
        for a in ("euler", "axisangle", "xyaxes", "zaxis"):
            el.attrib.pop(a, None)
