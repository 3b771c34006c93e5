"""Load MJCF rooms into ``Scene`` and pair folders into ``SpacePair`` (conventions: README.md).

MuJoCo compiles the file (so includes, meshes and defaults behave exactly as in the bench) and
world poses are read from MjData after ``mj_kinematics``. MuJoCo is imported inside the functions.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import mujoco
import numpy as np

from mjcf_scenes.autocp import DUPLICATE_TOL, floor_control_points, object_control_points
from mjcf_scenes.errors import SceneError
from mjcf_scenes.geometry import points_in_polygon, polygon_area
from mjcf_scenes.scene import OBJECT_KINDS, ControlPoints, Geom, Scene, SceneObject, SpacePair

PAIRS_DIR = Path(__file__).resolve().parent / "pairs"
_GEOM_KIND = {2: "sphere", 3: "capsule", 5: "cylinder", 6: "box", 7: "mesh"}  # mjtGeom ids
_MJ_TYPE_NAME = {0: "plane", 1: "hfield", 4: "ellipsoid", 8: "sdf"}
ROOM_TOL = 1e-6  # m: a site on the room boundary counts as inside


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings as Python warnings: by default MuJoCo appends them to MUJOCO_LOG.TXT in
    the current folder, a file in the user's folder that this program did not mean to write."""
    warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


mujoco.set_mju_user_warning(_mujoco_warning)


def _one_line(msg: str) -> str:
    return " ".join(part.strip() for part in str(msg).splitlines() if part.strip())


def _kind_from_name(name: str, hint: str | None) -> str:
    """Kind from a ``kind.NAME`` custom text, else the first '_'-token (digits stripped) that is
    a known kind: chair_2 -> chair, coffee_table -> table, box_a -> box."""
    if hint:
        return hint.strip().lower()
    for tok in name.lower().split("_"):
        tok = tok.rstrip("0123456789")
        if tok in OBJECT_KINDS:
            return tok
    return ""


def _rank(points: np.ndarray, tol: float = 1e-3) -> int:
    """Affine rank of a point set: singular values of the centred points above ``tol`` m."""
    if len(points) < 2:
        return 0
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return int(np.count_nonzero(sv / np.sqrt(len(points)) > tol))


def check_control_points(where: str, key: str, names: tuple[str, ...], pts: np.ndarray) -> None:
    """Raise SceneError unless ``pts`` are enough, distinct and spanning for ``key``."""
    for i in range(len(pts)):
        d = np.linalg.norm(pts[i + 1:] - pts[i], axis=1)
        j = np.flatnonzero(d < DUPLICATE_TOL)
        if len(j):
            raise SceneError(f"{where}: control points '{names[i]}' and '{names[i + 1 + j[0]]}' "
                             f"coincide at {np.round(pts[i], 4).tolist()}")
    if key == "floor":
        if len(pts) < 3 or _rank(pts[:, :2]) < 2:
            raise SceneError(f"{where}: floor needs at least 3 non-collinear control points "
                             f"(cp.floor.K), got {len(pts)}")
    elif len(pts) < 4 or _rank(pts) < 3:
        raise SceneError(f"{where}: object '{key}' needs at least 4 non-coplanar control points "
                         f"(cp.{key}.K), got {len(pts)}")


def _site_index(path: Path, site: str, prefix: str) -> tuple[str, int]:
    """Split 'cp.NAME.K' (prefix 'cp') or 'room.K' into (NAME, K)."""
    parts = site.split(".")
    want = 3 if prefix == "cp" else 2
    if len(parts) != want or not parts[-1].isdigit() or (want == 3 and not parts[1]):
        form = "cp.NAME.K" if prefix == "cp" else "room.K"
        raise SceneError(f"{path}: site '{site}' does not match '{form}' with an integer K")
    return (parts[1] if want == 3 else "room"), int(parts[-1])


MSG_NOT_UTF8 = "{path}: line {line}: not UTF-8 text; expected an MJCF scene file"
MSG_NOT_FINITE = "{path}: {kind} '{name}': {field} is not finite ({value}); expected metres"
MSG_NOT_NUMBER = ("{path}: line {line}: <{element}> {attr}=\"{value}\": NaN/inf is not a "
                  "coordinate; expected finite numbers")
_NAN_ATTR = re.compile(r"\s(\w+)\s*=\s*\"([^\"]*\b(?:nan|inf|infinity)\b[^\"]*)\"",
                       re.IGNORECASE)
_ELEMENT = re.compile(r"<(\w+)")


_STRING_ATTRS = {"name", "class", "childclass", "file", "mesh", "material", "texture", "type",
                 "data", "model", "joint", "body", "site", "geom", "target", "content_type",
                 "hfield", "prefix", "meshdir", "texturedir", "assetdir", "angle", "coordinate"}


def _check_numbers(path: Path, text: str) -> None:
    """No NaN/inf in an attribute (MuJoCo compiles them, prints a warning and every distance
    becomes NaN): one SceneError naming the line, element and attribute."""
    for m in _NAN_ATTR.finditer(text):
        if m.group(1).lower() in _STRING_ATTRS:
            continue
        line = text.count("\n", 0, m.start(1)) + 1
        elements = _ELEMENT.findall(text, 0, m.start(1))
        raise SceneError(MSG_NOT_NUMBER.format(path=path, line=line,
                                               element=elements[-1] if elements else "?",
                                               attr=m.group(1), value=m.group(2)))


def _read_utf8(path: Path) -> str:
    """The file's text; a non-UTF-8 byte is one SceneError naming the line."""
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SceneError(MSG_NOT_UTF8.format(path=path, line=raw.count(b"\n", 0, e.start) + 1)
                         ) from None


def _check_finite(path: Path, model, data) -> None:
    """Every body and geom placed at finite coordinates with finite sizes (a NaN in the XML
    compiles, then poisons every distance)."""

    checks = (("geom", mujoco.mjtObj.mjOBJ_GEOM, model.ngeom,
               (("pos", data.geom_xpos), ("size", model.geom_size), ("quat", model.geom_quat))),
              ("body", mujoco.mjtObj.mjOBJ_BODY, model.nbody,
               (("pos", data.xpos), ("quat", model.body_quat))),
              ("site", mujoco.mjtObj.mjOBJ_SITE, model.nsite, (("pos", data.site_xpos),)))
    for kind, obj, n, fields in checks:
        for fname, arr in fields:
            bad = np.flatnonzero(~np.isfinite(np.asarray(arr)[:n]).all(axis=1))
            if len(bad):
                i = int(bad[0])
                name = mujoco.mj_id2name(model, obj, i) or f"#{i}"
                raise SceneError(MSG_NOT_FINITE.format(path=path, kind=kind, name=name,
                                                       field=fname,
                                                       value=np.asarray(arr)[i].tolist()))


def load_scene(xml: str | Path) -> Scene:
    """Compile an MJCF room and return its Scene (objects, room, floor, control points)."""
    path = Path(xml)
    if path.is_dir():
        raise SceneError(f"{path}: is a folder, expected an MJCF scene file")
    if not path.is_file():
        raise SceneError(f"{path}: scene file not found")
    text = _read_utf8(path)
    _check_numbers(path, text)
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:
        raise SceneError(f"{path}: MuJoCo rejects the XML: {_one_line(e)}") from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    _check_finite(path, model, data)

    def name_of(obj: int, i: int) -> str:
        return mujoco.mj_id2name(model, obj, i) or ""

    # floor
    gnames = [name_of(mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    if "floor" not in gnames or model.geom_type[gnames.index("floor")] != 0:
        raise SceneError(f"{path}: no floor: expected a plane geom named 'floor'")
    fi = gnames.index("floor")
    floor_z = float(data.geom_xpos[fi, 2])

    # kind hints from <custom><text name="kind.NAME" data="chair"/>
    hints: dict[str, str] = {}
    for t in range(model.ntext):
        tname = name_of(mujoco.mjtObj.mjOBJ_TEXT, t)
        if tname.startswith("kind."):
            adr, size = model.text_adr[t], model.text_size[t]
            hints[tname[5:]] = bytes(model.text_data[adr:adr + size]).split(b"\0")[0].decode()

    # furniture: top-level bodies with all geoms of their subtree
    objects: dict[str, SceneObject] = {}
    for b in range(1, model.nbody):
        if model.body_parentid[b] != 0:
            continue
        bname = name_of(mujoco.mjtObj.mjOBJ_BODY, b)
        if not bname:
            raise SceneError(f"{path}: top-level body {b} has no name (furniture needs a name)")
        geoms, roles = [], []
        for g in np.flatnonzero(model.body_rootid[model.geom_bodyid] == b):
            gtype = int(model.geom_type[g])
            label = gnames[g] or f"#{g}"
            if gtype not in _GEOM_KIND:
                raise SceneError(f"{path}: body '{bname}' geom '{label}': unsupported type "
                                 f"'{_MJ_TYPE_NAME.get(gtype, gtype)}' (box, sphere, capsule, "
                                 "cylinder or mesh)")
            pos = data.geom_xpos[g].copy()
            rot = data.geom_xmat[g].reshape(3, 3).copy()
            verts = faces = None
            if gtype == 7:
                m = model.geom_dataid[g]
                va, vn = model.mesh_vertadr[m], model.mesh_vertnum[m]
                fa, fn = model.mesh_faceadr[m], model.mesh_facenum[m]
                verts = pos + model.mesh_vert[va:va + vn].astype(float) @ rot.T
                faces = model.mesh_face[fa:fa + fn].astype(int).copy()
            geoms.append(Geom(_GEOM_KIND[gtype], pos, rot, model.geom_size[g].astype(float).copy(),
                              verts, faces, gnames[g]))
            role = gnames[g][len(bname) + 1:] if gnames[g].startswith(bname + ".") else ""
            roles.append(role if role in ("seat", "top", "back") else "")
        if not geoms:
            raise SceneError(f"{path}: body '{bname}' has no geoms")
        objects[bname] = SceneObject(bname, data.xpos[b].copy(), data.xmat[b].reshape(3, 3).copy(),
                                     tuple(geoms), _kind_from_name(bname, hints.get(bname)),
                                     floor_z, tuple(roles))
    for h in hints:
        if h not in objects:
            raise SceneError(f"{path}: custom text 'kind.{h}' names no top-level body")

    # sites: room.K polygon and cp.NAME.K control points
    room_sites: dict[int, np.ndarray] = {}
    cps: dict[str, dict[int, tuple[str, np.ndarray]]] = {}
    for s in range(model.nsite):
        sname = name_of(mujoco.mjtObj.mjOBJ_SITE, s)
        if sname.startswith("room."):
            _, k = _site_index(path, sname, "room")
            room_sites[k] = data.site_xpos[s, :2].copy()
        elif sname.startswith("cp."):
            key, k = _site_index(path, sname, "cp")
            if key != "floor" and key not in objects:
                raise SceneError(f"{path}: site '{sname}' names no top-level body '{key}'")
            cps.setdefault(key, {})[k] = (sname, data.site_xpos[s].copy())

    if room_sites:
        if len(room_sites) < 3:
            raise SceneError(f"{path}: room polygon needs at least 3 'room.K' sites, "
                             f"got {len(room_sites)}")
        room = np.stack([room_sites[k] for k in sorted(room_sites)])
    else:
        hx, hy = model.geom_size[fi, :2]
        if hx <= 0 or hy <= 0:
            raise SceneError(f"{path}: floor plane is infinite and there are no 'room.K' sites")
        fr = data.geom_xmat[fi].reshape(3, 3)
        corners = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]])
        room = (data.geom_xpos[fi] + corners @ fr.T)[:, :2]
    gaps = np.linalg.norm(room - np.roll(room, -1, axis=0), axis=1)
    if gaps.min() < DUPLICATE_TOL:
        k = int(np.argmin(gaps))
        raise SceneError(f"{path}: room corners {k} and {(k + 1) % len(room)} coincide at "
                         f"{np.round(room[k], 4).tolist()}")
    if abs(polygon_area(room)) < 1e-6:
        raise SceneError(f"{path}: room polygon has zero area")
    if polygon_area(room) < 0:  # make CCW, keeping corner 0 first
        room = np.concatenate([room[:1], room[1:][::-1]])

    control_points: dict[str, ControlPoints] = {}
    source: dict[str, str] = {}
    for key, group in cps.items():
        names = tuple(group[k][0] for k in sorted(group))
        pts = np.stack([group[k][1] for k in sorted(group)])
        inside = points_in_polygon(pts[:, :2], room, tol=ROOM_TOL)
        if not inside.all():
            i = int(np.flatnonzero(~inside)[0])
            raise SceneError(f"{path}: site '{names[i]}' at {np.round(pts[i, :2], 3).tolist()} "
                             "is outside the room polygon")
        check_control_points(str(path), key, names, pts)
        control_points[key], source[key] = (names, pts), "sites"
    for name, obj in objects.items():
        if name not in control_points:
            control_points[name], source[name] = object_control_points(obj), "auto"
            check_control_points(f"{path} (automatic)", name, *control_points[name])
    if "floor" not in control_points:
        control_points["floor"] = floor_control_points(room, objects.values(), floor_z)
        source["floor"] = "auto"
        check_control_points(f"{path} (automatic)", "floor", *control_points["floor"])
    ordered = {k: control_points[k] for k in (*objects, "floor")}

    model_name = bytes(model.names).split(b"\0")[0].decode() or path.stem
    return Scene(path, model_name, room, floor_z, objects, ordered, text, source)


def _check_pair_key(d: Path, key: str, local: Scene, remote: Scene) -> None:
    ls, rs = local.cp_source[key], remote.cp_source[key]
    what = "cp.floor.K" if key == "floor" else f"cp.{key}.K"
    if ls != rs:
        has, lacks = ("local", "remote") if ls == "sites" else ("remote", "local")
        raise SceneError(f"{d}: '{key}' has {what} sites in {has}.xml but none in {lacks}.xml "
                         "(automatic control points need both sides without sites)")
    ln, lp = local.control_points[key]
    rn, rp = remote.control_points[key]
    if ls == "sites" and set(ln) != set(rn):
        lo, ro = sorted(set(ln) - set(rn)), sorted(set(rn) - set(ln))
        raise SceneError(f"{d}: control point names of '{key}' differ: local-only {lo}, "
                         f"remote-only {ro}")
    if ls == "auto":
        if key == "floor" and len(local.room) != len(remote.room):
            raise SceneError(f"{d}: automatic floor control points need rooms with the same number "
                             f"of corners (local {len(local.room)}, remote {len(remote.room)}); "
                             "add cp.floor.K sites")
        common = [n for n in ln if n in set(rn)]
        ridx = {n: i for i, n in enumerate(rn)}
        check_control_points(f"{d} (automatic, paired)", key, tuple(common),
                             rp[[ridx[n] for n in common]])


def load_pair(directory: str | Path) -> SpacePair:
    """Load a pair folder (local.xml + remote.xml), or a shipped pair by name, and validate it."""
    d = Path(directory)
    if not d.is_dir() and str(directory) in shipped_pairs():
        d = pair_dir(str(directory))
    for f in ("local.xml", "remote.xml"):
        if not (d / f).is_file():
            raise SceneError(f"{d}: a scene pair folder needs {f}")
    return check_pair(d, load_scene(d / "local.xml"), load_scene(d / "remote.xml"))


def check_pair(d: Path, local: Scene, remote: Scene) -> SpacePair:
    """The pair folder ``d`` of two loaded scenes, validated as :func:`load_pair` does (the same
    objects on both sides, control points that pair up); sweeps load the local scene once."""
    for a, b, an, bn in ((local, remote, "local", "remote"), (remote, local, "remote", "local")):
        for name in a.objects:
            if name not in b.objects:
                raise SceneError(f"{d}: object '{name}' is in {an}.xml but not in {bn}.xml")
    for key in (*local.objects, "floor"):
        _check_pair_key(d, key, local, remote)
    return SpacePair(d.name, d, local, remote)


def pair_dir(name: str) -> Path:
    """Folder of a shipped pair ('office', 'lounge', 'corridor')."""
    d = PAIRS_DIR / name
    if not (d / "local.xml").is_file():
        raise SceneError(f"{PAIRS_DIR}: no shipped pair '{name}' (shipped: "
                         f"{', '.join(shipped_pairs()) or 'none'})")
    return d


def shipped_pairs() -> tuple[str, ...]:
    """Names of the pairs shipped in mjcf_scenes/pairs/, sorted."""
    if not PAIRS_DIR.is_dir():
        return ()
    return tuple(sorted(p.name for p in PAIRS_DIR.iterdir() if (p / "local.xml").is_file()))
