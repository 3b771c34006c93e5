"""Reading a compiled scene: furniture bodies, footprints, seat heights, overlaps, validity."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bench.spaces.variants.spec import OUTSIDE_TOL_M, OVERLAP_TOL_M, VariantError
from mjcf_scenes.geometry import polygon_signed_distance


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
