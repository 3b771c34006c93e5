"""Remote-space variants of a local MJCF scene along the paper's user-study axes (Sec. 9.5).

A variant is the local scene with one or more differences applied:

- room size ``size`` (fraction, -0.5 .. +0.8): the room polygon, floor extent and object
  positions are scaled by ``1 + size`` about the room's area centroid in xy; objects keep
  their own size.
- object orientation ``yaw_deg`` (-90 .. +90): each chosen object (``object``, or all) turns about
  the vertical axis through its own footprint centre.
- object displacement ``shift`` (dx, dy) in metres, applied to the chosen object(s).
- object height ``height`` (fraction, e.g. -0.1 = 10 % lower; ``height_m`` adds metres to the
  object's top instead): world z of the object's geometry and control points is scaled about the
  floor, so a table top or chair seat moves and its control points follow by the same construction.
- non-rectangular room ``cut_corner=(k, length)``: room vertex ``k`` is replaced by two points
  ``length`` metres along its two edges.
- number of control points ``cp_count`` (paper Fig. 14): only ``cp_count`` of ``object``'s
  ``cp.OBJECT.K`` sites are kept, on BOTH sides (``write_pair`` applies the same subset to the
  local scene): a farthest-point sample of the local points (``cp_subset``), so the kept names are
  the same in both rooms. Fewer than 4 kept, or coplanar kept points, is a ``VariantError``.
- raised seat ``seat_raise_m`` (metres, a NON-affine change, so that the number of control points
  matters, Fig. 14): the chosen object's seat (top of its largest horizontal box) goes up by this;
  below the seat z is stretched about the floor (longer legs), above it shifted (the backrest
  keeps its size). Objects with child bodies or mesh geoms are unsupported.

Control points follow the objects: sites inside an object's body move with it; world-level
``cp.NAME.K`` sites move rigidly with object NAME; ``cp.floor.K`` sites on an object footprint
(within ``FLOOR_CP_ATTACH_M``) move with that object, the others (room corners) scale with the room;
a floor point on a cut corner moves to the middle of the cut edge. Objects and floors without cp
sites get automatic control points from mjcf_scenes.autocp, which uses the same construction on
both sides. A variant that leaves an object outside the room or makes two objects overlap raises
``VariantError`` with a one-line reason.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from adapter.motion.rotations import quat_mul
from bench.errors import BenchError
from mjcf_scenes.geometry import polygon_centroid, polygon_signed_distance

FLOOR_CP_ATTACH_M = 0.15  # a cp.floor site this close to an object footprint belongs to it
OVERLAP_TOL_M = 0.005  # penetration between two objects beyond this makes a variant invalid
OUTSIDE_TOL_M = 0.01  # a footprint vertex this far outside the room makes a variant invalid


class VariantError(BenchError):
    """A requested variant would make an invalid scene (overlap, outside the room, unsupported)."""


@dataclass(frozen=True)
class VariantSpec:
    """One remote-space variant; all zeros is the local scene itself."""

    size: float = 0.0  # room size difference, fraction of the local room's linear size (Sec. 9.5)
    yaw_deg: float = 0.0  # object orientation difference in degrees (Sec. 9.5)
    object: str | None = None  # object the yaw/shift/height apply to; None = every object
    shift: tuple[float, float] = (0.0, 0.0)  # object displacement in metres
    height: float = 0.0  # object height difference, fraction of its height above the floor
    height_m: float = 0.0  # or: metres added to the object's top (converted to a fraction)
    cut_corner: tuple[int, float] | None = None  # (room vertex index, cut length in metres)
    cp_count: int | None = None  # keep this many of ``object``'s control points (Fig. 14)
    seat_raise_m: float = 0.0  # raise the chosen object's seat, stretching only below it

    def is_identity(self) -> bool:
        """True when the variant changes nothing (a cp subset changes both sides, not the room)."""
        return (self.size == 0 and self.yaw_deg == 0 and tuple(self.shift) == (0.0, 0.0)
                and self.height == 0 and self.height_m == 0 and self.cut_corner is None
                and self.seat_raise_m == 0)


def _fmt(v: np.ndarray | list[float]) -> str:
    return " ".join(format(float(x), ".17g") for x in np.ravel(v))


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])



def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (H,2) of points (M,2) (monotone chain)."""
    p = np.unique(np.round(pts, 12), axis=0)
    if len(p) < 3:
        return p

    def half(points: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for q in points:
            while len(out) >= 2:
                o, a = out[-2], out[-1]
                if (a[0] - o[0]) * (q[1] - o[1]) - (a[1] - o[1]) * (q[0] - o[0]) > 1e-15:
                    break
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


@dataclass(frozen=True)
class SceneLayout:
    """What a variant needs from a compiled scene: room, floor z, objects' footprints and poses."""

    room: np.ndarray  # (K,2) room polygon
    room_from_sites: bool  # True when the polygon came from room.K sites
    floor_z: float
    objects: tuple[str, ...]  # top-level body names in file order
    footprints: dict[str, np.ndarray]  # object -> (H,2) convex xy footprint
    top_z: dict[str, float]  # object -> highest geometry point (world z)
    body_pos: dict[str, np.ndarray]  # object -> (3,) body position (world)
    body_quat: dict[str, np.ndarray]  # object -> (4,) body orientation wxyz (world)
    sites: dict[str, np.ndarray]  # site name -> (3,) world position


def _compile(xml_text: str, label: str):

    try:
        model = mujoco.MjModel.from_xml_string(xml_text)
    except ValueError as e:
        msg = " ".join(str(e).split())
        raise VariantError(f"{label}: MuJoCo rejects the variant: {msg}") from e
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return model, data


def _geom_corners(model, data, g: int) -> np.ndarray:
    """(8,3) world corners of geom g's bounding box (MuJoCo's geom_aabb, geom frame)."""
    c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    local = c + signs * h
    return data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T


def _top_bodies(model) -> list[int]:
    return [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]


def _subtree(model, root: int) -> list[int]:
    out = [root]
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.append(b)
    return out


def layout(model, data) -> SceneLayout:
    """Room polygon, floor height, object footprints and poses of a compiled scene."""

    names = {i: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) or "" for i in
             range(model.nsite)}
    sites = {n: data.site_xpos[i].copy() for i, n in names.items() if n}
    room_keys = sorted((int(n.split(".")[1]), n) for n in sites
                       if n.startswith("room.") and n.split(".")[1].isdigit())
    floor_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    floor_z = float(data.geom_xpos[floor_id][2]) if floor_id >= 0 else 0.0
    if room_keys:
        room = np.array([sites[n][:2] for _, n in room_keys])
    elif floor_id >= 0:
        c, h = data.geom_xpos[floor_id][:2], model.geom_size[floor_id][:2]
        room = np.array([[c[0] - h[0], c[1] - h[1]], [c[0] + h[0], c[1] - h[1]],
                         [c[0] + h[0], c[1] + h[1]], [c[0] - h[0], c[1] + h[1]]])
    else:
        raise VariantError("scene has neither room.K sites nor a floor geom named 'floor'")
    objects, fps, tops, bpos, bquat = [], {}, {}, {}, {}
    for b in _top_bodies(model):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        if not name:
            continue
        sub = _subtree(model, b)
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in sub
                 and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
        if not geoms:
            continue
        corners = np.concatenate([_geom_corners(model, data, g) for g in geoms])
        objects.append(name)
        fps[name] = _convex_hull(corners[:, :2])
        tops[name] = float(corners[:, 2].max())
        bpos[name] = model.body_pos[b].copy()
        bquat[name] = model.body_quat[b].copy()
    return SceneLayout(room, bool(room_keys), floor_z, tuple(objects), fps, tops, bpos, bquat,
                       sites)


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


def _cp_sites(lay: SceneLayout, obj: str) -> tuple[tuple[str, ...], np.ndarray]:
    """Names (sorted by K) and world positions (N, 3) of the ``cp.OBJ.K`` sites of a scene."""
    found = sorted((int(n.split(".")[2]), n) for n in lay.sites
                   if n.startswith(f"cp.{obj}.") and n.split(".")[2].isdigit()
                   and len(n.split(".")) == 3)
    names = tuple(n for _, n in found)
    return names, np.array([lay.sites[n] for n in names]).reshape(-1, 3)


def _span_distance(P: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """Distances (N,) of points P (N, 3) from the affine span of the ``chosen`` points (K, 3)."""
    base = chosen[0]
    A = (chosen[1:] - base).T
    rel = P - base
    if A.shape[1] == 0:
        return np.linalg.norm(rel, axis=1)
    coef = np.linalg.lstsq(A, rel.T, rcond=None)[0]
    return np.linalg.norm(rel - (A @ coef).T, axis=1)


def farthest_point_order(points: np.ndarray) -> list[int]:
    """Indices of ``points`` (N, 3) in farthest-point order: first the point farthest from the
    centroid, then repeatedly the one farthest from those chosen. Until four are chosen, only
    points off the span of the chosen ones compete (pure farthest-point picks the four corners of
    a box's diagonal plane), so the first four are not coplanar when the set is not. Ties (within
    1 um) go to the lowest index. Deterministic."""
    P = np.asarray(points, float)
    if len(P) == 0:
        return []
    tol = 1e-6 * max(float(np.ptp(P, axis=0).max()), 1e-12)

    def pick(score: np.ndarray, chosen: list[int]) -> int:
        score = score.copy()
        if 0 < len(chosen) < 4:
            off = _span_distance(P, P[chosen]) > tol
            if off.any():
                score[~off] = -1.0
        return int(np.flatnonzero(score >= score.max() - 1e-6)[0])

    order = [pick(np.linalg.norm(P - P.mean(axis=0), axis=1), [])]
    dmin = np.linalg.norm(P - P[order[0]], axis=1)
    for _ in range(len(P) - 1):
        dmin[order] = -1.0
        nxt = pick(dmin, order)
        order.append(nxt)
        dmin = np.minimum(dmin, np.linalg.norm(P - P[nxt], axis=1))
    return order


def cp_subset(lay: SceneLayout, spec: VariantSpec, label: str = "variant") -> tuple[str, ...]:
    """Site names of the ``spec.cp_count`` control points of ``spec.object`` that a Fig. 14 variant
    keeps: a farthest-point sample of the scene's points (deterministic, well spread).

    Raises VariantError when the object has no cp sites, fewer than ``cp_count``, ``cp_count`` < 4
    or the kept points are coplanar (a 3-D TPS needs 4 non-coplanar points, paper Sec. 4).
    """
    n, obj = spec.cp_count, spec.object
    if obj is None:
        raise VariantError(f"{label}: cp_count needs an object (--object NAME)")
    names, pts = _cp_sites(lay, obj)
    if not names:
        raise VariantError(f"{label}: object {obj!r} has no cp.{obj}.K sites to subsample")
    if n is None or n < 4:
        raise VariantError(f"{label}: cp_count={n} for {obj!r}: an object map needs at least 4 "
                           "non-coplanar control points")
    if n > len(names):
        raise VariantError(f"{label}: cp_count={n} but {obj!r} has only {len(names)} cp sites")
    idx = sorted(farthest_point_order(pts)[:n])
    kept = pts[idx]
    sv = np.linalg.svd(kept - kept.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-6 * max(sv[0], 1e-12):
        raise VariantError(f"{label}: the {n} kept control points of {obj!r} are coplanar")
    return tuple(names[i] for i in idx)


def _keep_cps(xml_text: str, obj: str | None, keep: tuple[str, ...]) -> str:
    """The MJCF text without the ``cp.OBJ.K`` sites whose names are not in ``keep``."""
    root = ET.fromstring(xml_text)
    prefix = f"cp.{obj}."
    for parent in root.iter():
        for el in list(parent.findall("site")):
            name = el.get("name") or ""
            if name.startswith(prefix) and name not in keep:
                parent.remove(el)
    return ET.tostring(root, encoding="unicode")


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


def _floor_cp(p, lay: SceneLayout, obj_map, room_map, spec: VariantSpec, cut_mid) -> np.ndarray:
    best, bd = None, FLOOR_CP_ATTACH_M
    for name in lay.objects:
        d = float(polygon_signed_distance(p[None, :2], lay.footprints[name])[0])
        if d <= bd:
            best, bd = name, d
    if best is not None:
        q = obj_map(best, p)
        q[2] = p[2]
        return q
    q = room_map(p)
    if cut_mid is not None and np.linalg.norm(q[:2] - cut_mid[0]) < 1e-6:
        q[:2] = cut_mid[1]  # the cut-off corner's point goes to the middle of the cut edge
    return q


def _seat_zmap(z: float, fz: float, seat: float, raise_m: float) -> float:
    """World z after raising a seat at ``seat`` by ``raise_m``: stretched below, shifted above."""
    if z <= seat:
        return fz + (z - fz) * (seat + raise_m - fz) / (seat - fz)
    return z + raise_m


def _seat_z(model, data, name: str, label: str) -> float:
    """World z of the top of the object's largest horizontal box (a chair seat, a table top)."""

    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    best, top = -1.0, None
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != b or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        R = data.geom_xmat[g].reshape(3, 3)
        if abs(R[2, 2]) < 1 - 1e-9:
            continue
        area = 4.0 * model.geom_size[g][0] * model.geom_size[g][1]
        if area > best:
            best, top = area, float(data.geom_xpos[g][2] + model.geom_size[g][2])
    floor = float(data.xpos[b][2])
    if top is None or top - floor < 0.05:
        raise VariantError(f"{label}: object {name!r} has no horizontal box to act as a seat")
    return top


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


def check_variant(xml_text: str, label: str = "variant", base=None) -> SceneLayout:
    """Compile a variant and check it: objects inside the room, no two objects overlapping.

    Overlaps already present in the local scene (``base``) are tolerated.
    """
    model, data = _compile(xml_text, label)
    lay = layout(model, data)
    for name in lay.objects:
        d = polygon_signed_distance(lay.footprints[name], lay.room)
        if d.max() > OUTSIDE_TOL_M:
            raise VariantError(f"{label}: object {name!r} is {d.max():.3f} m outside the room")
    known = _overlaps(*base[:2]) if base is not None else set()
    for (a, b), depth in sorted(_overlaps(model, data).items()):
        if (a, b) not in known:
            raise VariantError(f"{label}: objects {a!r} and {b!r} overlap by {depth:.3f} m")
    return lay


def _overlaps(model, data) -> dict[tuple[str, str], float]:
    """Pairs of top-level bodies whose geoms penetrate deeper than OVERLAP_TOL_M."""

    owner = {}
    tops = _top_bodies(model)
    for b in tops:
        for bb in _subtree(model, b):
            owner[bb] = b
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in owner
             and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
    out: dict[tuple[str, str], float] = {}
    fromto = np.zeros(6)
    for i, g1 in enumerate(geoms):
        for g2 in geoms[i + 1:]:
            b1, b2 = owner[model.geom_bodyid[g1]], owner[model.geom_bodyid[g2]]
            if b1 == b2:
                continue
            c1, c2 = _geom_corners(model, data, g1), _geom_corners(model, data, g2)
            if (c1.min(0) > c2.max(0) + 1e-6).any() or (c2.min(0) > c1.max(0) + 1e-6).any():
                continue
            d = mujoco.mj_geomDistance(model, data, g1, g2, 0.1, fromto)
            if d < -OVERLAP_TOL_M:
                n1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b1)
                n2 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b2)
                key = tuple(sorted((n1, n2)))
                out[key] = max(out.get(key, 0.0), -d)
    return out


def write_pair(local_xml_path: str | Path, out_dir: str | Path, spec: VariantSpec) -> Path:
    """Write a pair folder (local.xml with absolute asset paths + the variant as remote.xml)."""
    path = Path(local_xml_path)
    remote = variant_xml(path, spec)
    root = ET.fromstring(path.read_text())
    _absolutize_assets(root, path.parent.resolve())
    local = ET.tostring(root, encoding="unicode")
    if spec.cp_count is not None:  # the same subset on the local side (chosen on local points)
        lay = layout(*_compile(local, str(path)))
        local = _keep_cps(local, spec.object, cp_subset(lay, spec, str(path)))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for fname, txt in (("local.xml", local), ("remote.xml", remote)):
        tmp = out / f".{fname}.{os.getpid()}.tmp"
        tmp.write_text(txt)
        os.replace(tmp, out / fname)
    return out
