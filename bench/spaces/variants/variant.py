"""A remote-space variant of a local MJCF scene along the user-study axes (Sec. 9.5), written as a pair."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from adapter.motion.rotations import quat_mul
from bench.io import write_text
from bench.spaces.variants.control_points import _floor_cp, _keep_cps, cp_subset
from bench.spaces.variants.edits import (
    _absolutize_assets,
    _cut,
    _describe,
    _raise_seat,
    _scale_subtree_z,
    _scale_world_geom,
    _seat_zmap,
    _xml_bodies,
)
from bench.spaces.variants.layout import _compile, _seat_z, _top_bodies, check_variant, layout
from bench.spaces.variants.spec import VariantError, VariantSpec, _fmt, _rz
from mjcf_scenes.geometry import polygon_centroid


def make_variant(local_xml_path: str | Path, size: float = 0.0, yaw_deg: float = 0.0,
                 object: str | None = None, shift: tuple[float, float] = (0.0, 0.0),
                 height: float = 0.0, height_m: float = 0.0,
                 cut_corner: tuple[int, float] | None = None) -> str:
    """MJCF text of the local scene with the given differences (see the module docstring)."""
    spec = VariantSpec(size=float(size), yaw_deg=float(yaw_deg), object=object,
                       shift=(float(shift[0]), float(shift[1])), height=float(height),
                       height_m=float(height_m), cut_corner=cut_corner)
    return variant_xml(local_xml_path, spec)


def variant_xml(local_xml_path: str | Path, spec: VariantSpec) -> str:
    """MJCF text of ``spec`` applied to the local scene; raises VariantError if invalid."""
    path = Path(local_xml_path)
    label = f"{path}: variant {_describe(spec)}"
    try:
        text = path.read_text()
    except OSError as e:
        raise VariantError(f"{path}: cannot read local scene: {e.strerror}") from e
    if not -0.95 < spec.size < 10:
        raise VariantError(f"{label}: room size difference must be in (-0.95, 10)")
    root = ET.fromstring(text)
    if root.find(".//include") is not None or root.find(".//frame") is not None \
            or root.find(".//replicate") is not None:
        raise VariantError(f"{path}: <include>, <frame>, <replicate> are unsupported in variants")
    _absolutize_assets(root, path.parent.resolve())
    base_text = ET.tostring(root, encoding="unicode")
    model, data = _compile(base_text, str(path))
    lay = layout(model, data)
    if spec.object is not None and spec.object not in lay.objects:
        raise VariantError(f"{label}: no object named {spec.object!r} (objects: "
                           f"{', '.join(lay.objects)})")
    keep = cp_subset(lay, spec, label) if spec.cp_count is not None else None
    if spec.is_identity():
        return base_text if keep is None else _keep_cps(base_text, spec.object, keep)
    chosen = set(lay.objects if spec.object is None else (spec.object,))
    k = 1.0 + spec.size
    C = polygon_centroid(lay.room)
    fz = lay.floor_z

    def room_map(p: np.ndarray) -> np.ndarray:
        q = np.array(p, dtype=float)
        q[:2] = C + k * (q[:2] - C)
        return q

    # per-object rigid xy motion: x -> R (x - c) + C + k (c - C) + shift, plus z scale about floor
    motions: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
    seats: dict[str, float] = {}  # object -> world z of its seat, for seat_raise_m
    for name in lay.objects:
        fp = lay.footprints[name]
        c = np.r_[(fp.min(axis=0) + fp.max(axis=0)) / 2.0, 0.0]
        on = name in chosen
        R = _rz(math.radians(spec.yaw_deg)) if on else np.eye(3)
        t = np.r_[C + k * (c[:2] - C) + (np.array(spec.shift) if on else 0.0), 0.0]
        sz = 1.0
        if on and (spec.height or spec.height_m):
            h = lay.top_z[name] - fz
            sz = 1.0 + spec.height + (spec.height_m / h if h > 1e-9 else 0.0)
            if sz <= 0.05:
                raise VariantError(f"{label}: object {name!r} would be flattened (z x{sz:.3f})")
        motions[name] = (R, c, t, sz)
        if on and spec.seat_raise_m:
            if sz != 1.0:
                raise VariantError(f"{label}: seat_raise_m and height cannot be combined")
            seats[name] = _seat_z(model, data, name, label)

    def obj_map(name: str, p: np.ndarray) -> np.ndarray:
        R, c, t, sz = motions[name]
        q = R @ (np.asarray(p, float) - c) + t
        q[2] = fz + (p[2] - fz) * sz
        if name in seats:
            q[2] = _seat_zmap(p[2], fz, seats[name], spec.seat_raise_m)
        return q

    wb = root.find("worldbody")
    assert wb is not None
    bodies = _xml_bodies(wb)
    if len(bodies) != model.nbody:
        raise VariantError(f"{path}: body count mismatch between XML and model (unsupported MJCF)")

    top_ids = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b): b for b in _top_bodies(model)}
    yaw_q = np.array([math.cos(math.radians(spec.yaw_deg) / 2), 0, 0,
                      math.sin(math.radians(spec.yaw_deg) / 2)])
    for name in lay.objects:
        b = top_ids[name]
        el = bodies[b]
        R, c, t, sz = motions[name]
        p = model.body_pos[b].copy()
        newp = R @ (p - c) + t
        newp[2] = fz + (p[2] - fz) * sz
        q = model.body_quat[b].copy()
        if name in chosen and spec.yaw_deg:
            q = quat_mul(yaw_q, q)
        for a in ("euler", "axisangle", "xyaxes", "zaxis", "quat"):
            el.attrib.pop(a, None)
        el.set("pos", _fmt(newp))
        el.set("quat", _fmt(q))
        if sz != 1.0:
            _scale_subtree_z(model, bodies, b, sz, label, name)
        if name in seats:
            newp[2] = _seat_zmap(p[2], fz, seats[name], spec.seat_raise_m)
            el.set("pos", _fmt(newp))
            _raise_seat(model, bodies, b, lambda z, s=seats[name]: _seat_zmap(
                z, fz, s, spec.seat_raise_m), label, name)
    # world-level geoms other than the floor (walls, markers) scale with the room
    floor_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    wgeoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0]
    for el, g in zip(wb.findall("geom"), wgeoms, strict=True):
        if g == floor_id:
            el.attrib.pop("fromto", None)
            el.set("pos", _fmt(room_map(model.geom_pos[g])))
            s = model.geom_size[g].copy()
            s[:2] *= k
            el.set("size", _fmt(s))
        elif k != 1.0:
            _scale_world_geom(model, el, g, k, room_map)
    # world-level sites: room polygon, floor control points, cp.NAME.K of objects
    new_room = np.array([room_map(np.r_[v, 0.0])[:2] for v in lay.room])
    cut_mid = None
    if spec.cut_corner is not None:
        new_room, cut_mid = _cut(new_room, spec.cut_corner, label)
    wsites = [s for s in range(model.nsite) if model.site_bodyid[s] == 0]
    room_sites = []
    for el, s in zip(wb.findall("site"), wsites, strict=True):
        name = el.get("name") or ""
        p = model.site_pos[s].copy()
        parts = name.split(".")
        if name.startswith("room.") and len(parts) == 2 and parts[1].isdigit():
            room_sites.append(el)
            continue
        if len(parts) == 3 and parts[0] == "cp" and parts[1] in motions:
            newp = obj_map(parts[1], p)
        elif len(parts) == 3 and parts[0] == "cp" and parts[1] == "floor":
            newp = _floor_cp(p, lay, obj_map, room_map, spec, cut_mid)
        else:
            newp = room_map(p)
        el.set("pos", _fmt(newp))
    for el in room_sites:
        wb.remove(el)
    if lay.room_from_sites or spec.cut_corner is not None:
        z = fz
        for i, v in enumerate(new_room):
            ET.SubElement(wb, "site", {"name": f"room.{i}", "pos": _fmt([v[0], v[1], z]),
                                        "size": "0.02", "rgba": "0.2 0.2 0.8 0.3"})
    out = ET.tostring(root, encoding="unicode")
    check_variant(out, label, base=(model, data, lay))
    return out if keep is None else _keep_cps(out, spec.object, keep)


def local_xml(local_xml_path: str | Path, spec: VariantSpec) -> str:
    """MJCF text of a variant pair's local side: the local scene with absolute asset paths and,
    with ``spec.cp_count``, the same control-point subset as the remote (chosen on local
    points). It depends on the spec's ``object`` and ``cp_count`` only."""
    path = Path(local_xml_path)
    root = ET.fromstring(path.read_text())
    _absolutize_assets(root, path.parent.resolve())
    local = ET.tostring(root, encoding="unicode")
    if spec.cp_count is not None:  # the same subset on the local side (chosen on local points)
        lay = layout(*_compile(local, str(path)))
        local = _keep_cps(local, spec.object, cp_subset(lay, spec, str(path)))
    return local


def write_pair(local_xml_path: str | Path, out_dir: str | Path, spec: VariantSpec) -> Path:
    """Write a pair folder (local.xml with absolute asset paths + the variant as remote.xml)."""
    path = Path(local_xml_path)
    remote = variant_xml(path, spec)
    local = local_xml(path, spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for fname, txt in (("local.xml", local), ("remote.xml", remote)):
        write_text(out / fname, txt)
    return out
